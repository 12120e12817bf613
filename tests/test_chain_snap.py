"""The chain's geometry snapped to right angles and zero lengths where the
data allow it (``snap_geometry=True``), against Pinocchio's arms."""

import numpy as np
import pytest

from sklearn_kbm import KBMChainDynamics
from sklearn_kbm._chain.fit import free_geometry
from sklearn_kbm._chain.snap import SNAP_ANGLE
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
from sklearn_kbm.metrics import normalized_mean_squared_error

pin = pytest.importorskip("pinocchio")
from test_chain import _chain_of  # noqa: E402


def _noisy(X, y0, seed, share=0.05):
    rng = np.random.default_rng(seed)
    return y0 + rng.normal(size=y0.shape) * share * (y0.max(0) - y0.min(0))


def test_a_right_angled_arm_is_snapped_and_predicts_better():
    """The Panda's axes are parallel or at right angles: at 5 % noise every
    learned twist lands on +-pi/2 exactly, and the torques against
    Pinocchio's improve (the snapped parameters no longer carry noise)."""
    robot = load_robot("panda", n_joints=4)
    X, y0 = make_inverse_dynamics(robot, 1000, q_range=np.pi / 2, random_state=0)
    y = _noisy(X, y0, 1)
    Xt, yt = make_inverse_dynamics(robot, 1000, q_range=np.pi / 2, random_state=2)
    plain = KBMChainDynamics(random_state=0).fit(X, y)
    snap = KBMChainDynamics(snap_geometry=True, random_state=0).fit(X, y)
    assert not plain.snapped_.any()
    twists = snap.dh_[:, 0]
    np.testing.assert_array_equal(np.abs(twists), np.pi / 2)
    assert np.all(snap.snapped_[2::4])
    assert np.all(np.abs(plain.dh_[:, 0] - twists) < 0.1)
    err_plain = normalized_mean_squared_error(yt, plain.predict(Xt))
    err_snap = normalized_mean_squared_error(yt, snap.predict(Xt))
    assert err_snap < 0.97 * err_plain
    # the accepted change is within the criterion: k log(N) noise variances
    N = y.size
    s2 = plain.cost_ / N
    k = snap.snapped_.sum()
    assert snap.cost_ - plain.cost_ <= k * np.log(N) * s2 * (1 + 1e-9)
    # the snapped values are fixed: no uncertainty in the Laplace
    # covariance's rows of the geometry, where every free unsnapped value has
    # some
    # (rounding: 7e-17 at most, where the free ones have 6.5e-3 and more)
    geo = np.sqrt((snap._cov_root[: snap.geometry_.size] ** 2).sum(axis=1))
    free = free_geometry(4) & ~snap.snapped_
    free[1] &= not snap.snapped_[0]  # a vertical gravity's azimuth is moot
    assert free.any() and np.all(geo[free] > 0)
    assert geo[snap.snapped_].max() < 1e-10 * geo[free].min()


def test_an_oblique_arm_keeps_its_angles():
    """A chain whose first twist is 0.06 rad off a right angle and whose
    first length is 8 mm: both inside the windows, both determined by the
    data; the criterion keeps them as learned, and the torques are as
    good."""
    rng = np.random.default_rng(4)
    truth = np.array([0.3, 0.7, np.pi / 2 + 0.06, 0.008, 0.4, 0.12, 0.9, 0.25, 0, 0])
    _, model, _ = _chain_of(truth, rng)
    data = model.createData()

    def torques(X):
        return np.array([pin.rnea(model, data, x[:3], x[3:6], x[6:]) for x in X])

    X = rng.uniform(-np.pi, np.pi, (600, 9))
    Xt = rng.uniform(-np.pi, np.pi, (600, 9))
    y = _noisy(X, torques(X), 5)
    yt = torques(Xt)
    plain = KBMChainDynamics(random_state=0).fit(X, y)
    snap = KBMChainDynamics(snap_geometry=True, random_state=0).fit(X, y)
    # the learned twist is a candidate (inside the window), and rejected
    gap = abs(abs(plain.geometry_[2]) - np.pi / 2)
    assert 0.03 < gap < SNAP_ANGLE
    assert not snap.snapped_[2]
    assert snap.geometry_[2] == pytest.approx(plain.geometry_[2], abs=1e-3)
    err_plain = normalized_mean_squared_error(yt, plain.predict(Xt))
    err_snap = normalized_mean_squared_error(yt, snap.predict(Xt))
    assert err_snap < 1.05 * err_plain


def test_the_candidates_and_their_values():
    """Each free angle within 0.1 rad of a right angle (the short way round:
    -pi + 0.02 is next to pi) and each free length within 1 cm of zero."""
    from sklearn_kbm._chain.snap import _targets

    # gravity (tilt, azimuth), then (alpha, a, theta, d) for joints 1, 2
    theta = np.array([0.02, 1.0, -np.pi + 0.02, 0.004, 1.65, 0.3, 0.9, 0.02, 1.57, 0])
    value, dist = _targets(theta, free_geometry(3))
    expected = [0.0, np.nan, np.pi, 0.0, np.pi / 2, np.nan, np.nan, np.nan, np.nan]
    np.testing.assert_array_equal(value[:9], expected)
    # the signed distances from the values: -pi + 0.02 is 0.02 past pi
    ok = np.isfinite(value)
    np.testing.assert_allclose(dist[ok], [0.02, 0.02, 0.004, 1.65 - np.pi / 2])
    # the last joint's offset and shift are not free: never candidates
    assert np.isnan(value[8]) and np.isnan(value[9])
