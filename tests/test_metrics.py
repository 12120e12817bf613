"""Scale-free per-joint errors."""

import numpy as np
import pytest
from scipy.signal import lfilter
from sklearn.model_selection import GridSearchCV

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
from sklearn_kbm.metrics import (
    autocorrelation_time,
    nmse_scorer,
    normalized_mean_squared_error,
    worst_joint_nmse_scorer,
)


def test_closed_form_and_scale_invariance(rng):
    y = rng.normal(size=(50, 3)) * [1.0, 1e-3, 1e3]
    e = rng.normal(size=(50, 3)) * [0.1, 1e-4, 1e2]
    raw = normalized_mean_squared_error(y, y + e, multioutput="raw_values")
    assert np.allclose(raw, np.mean(e**2, 0) / np.var(y, 0))
    # scaling one output changes nothing
    s = np.array([1.0, 1e6, 1e-6])
    assert np.allclose(
        normalized_mean_squared_error(y * s, (y + e) * s, multioutput="raw_values"), raw
    )
    assert normalized_mean_squared_error(y, y + e) == pytest.approx(raw.mean())
    assert normalized_mean_squared_error(y, y + e, multioutput="max") == raw.max()


def test_bad_input():
    with pytest.raises(ValueError, match="shape"):
        normalized_mean_squared_error(np.zeros((3, 2)), np.zeros((3, 1)))
    with pytest.raises(ValueError, match="constant"):
        normalized_mean_squared_error(np.ones(4), np.zeros(4))
    with pytest.raises(ValueError, match="multioutput"):
        normalized_mean_squared_error(np.arange(3.0), np.arange(3.0), multioutput="x")


def test_scorers_in_grid_search():
    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 120, noise=0.02, random_state=0)
    for scorer in (nmse_scorer, worst_joint_nmse_scorer):
        gs = GridSearchCV(
            KBMInverseDynamics(structure="lagrangian", basis="fourier"),
            {"alpha": [1e-8, 1e3]},
            scoring=scorer,
            cv=3,
        ).fit(X, y)
        assert gs.best_params_["alpha"] == 1e-8  # a huge ridge is worse
        assert gs.best_score_ < 0


@pytest.mark.parametrize("a", [0.0, 0.5, 0.9])
def test_autocorrelation_time_of_ar1_is_its_closed_form(a):
    """An AR(1) process ``e_t = a e_(t-1) + w_t`` has the integrated
    autocorrelation time ``(1 + a) / (1 - a)`` (1, 3, 19): to 10 % from
    200,000 samples in four columns of independent draws."""
    w = np.random.default_rng(int(10 * a)).normal(size=(200000, 4))
    tau = autocorrelation_time(lfilter([1.0], [1.0, -a], w, axis=0))
    assert np.allclose(tau, (1 + a) / (1 - a), rtol=0.1), tau


def test_autocorrelation_time_stays_within_trajectories():
    """White noise around a different offset on each of 20 trajectories:
    taken as one series the offsets look like a slow correlation (tau in the
    hundreds); with the trajectories as groups, each is centred on its own
    and tau is 1 (to 10 %)."""
    rng = np.random.default_rng(3)
    groups = np.repeat(np.arange(20), 1000)
    e = rng.normal(size=(20000, 2)) + 3.0 * rng.normal(size=(20, 2))[groups]
    assert np.all(autocorrelation_time(e) > 100)
    assert np.allclose(autocorrelation_time(e, groups=groups), 1.0, rtol=0.1)
    with pytest.raises(ValueError, match="one trajectory label per row"):
        autocorrelation_time(e, groups=groups[:-1])
    with pytest.raises(ValueError, match="at least 2"):
        autocorrelation_time(e[:1])
