"""``serial_chain_columns=True``: the inertia matrix of a serial chain of revolute
joints has at most the first harmonic of the joints between the two it
couples. The support against the exact parameters of Pinocchio arms (real
and with random axes), the fits against Pinocchio with fewer samples than the
full model needs, and the parts of
the estimator (evaluators, pickles, projection, errors) on the smaller
solve. The two-stage fit against the dense one is in ``test_wide.py``."""

import pickle

import numpy as np
import pytest
from _evaluator_checks import assert_evaluator_equals
from numpy.testing import assert_allclose

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm._lagrangian import LagrangianLayout
from sklearn_kbm.datasets import (
    add_paper_noise,
    lagrangian_parameters,
    load_robot,
    make_inverse_dynamics,
    paper_regions,
)
from sklearn_kbm.datasets._robot import Robot

KW = dict(structure="lagrangian", basis="fourier")


def _random_chain(n, seed):
    """A serial chain with random joint axes, placements and inertias (no
    axis parallel or orthogonal to another)."""
    import pinocchio as pin

    rng = np.random.default_rng(seed)
    model, parent = pin.Model(), 0
    for k in range(n):
        axis = rng.normal(size=3)
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), 0.3 * rng.normal(size=3))
        joint = pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis))
        parent = model.addJoint(parent, joint, placement, f"j{k}")
        A = rng.normal(size=(3, 3))
        inertia = pin.Inertia(
            rng.uniform(0.5, 3.0), 0.2 * rng.normal(size=3), A @ A.T + 0.1 * np.eye(3)
        )
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    model.addFrame(
        pin.Frame("tip", parent, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME)
    )
    return Robot(model, name=f"random{n}", end_frame="tip")


def test_support_sizes():
    sizes = {
        n: (LagrangianLayout(n).n_params, LagrangianLayout(n, serial_chain=True))
        for n in (4, 6, 7)
    }
    assert {n: (p, lay.support.size) for n, (p, lay) in sizes.items()} == {
        4: (666, 410),
        6: (23189, 9947),
        7: (134022, 49374),
    }
    # the count sum_{a <= b} 3^(b - a) 5^(n - 1 - b) of M plus 3^n - 1 of V
    for n in range(1, 8):
        count = sum(
            3 ** (b - a) * 5 ** (n - 1 - b) for a in range(n) for b in range(a, n)
        )
        assert LagrangianLayout(n, serial_chain=True).support.size == count + 3**n - 1


@pytest.mark.parametrize(
    "robot",
    [
        load_robot("puma560", n_joints=6),
        load_robot("ur5", n_joints=6),
        load_robot("panda"),
        load_robot("xarm7"),
        _random_chain(4, 1),
        _random_chain(5, 2),
    ],
    ids=lambda r: r.name,
)
def test_every_exact_parameter_is_in_the_support(robot):
    """Pinocchio's inertia matrix and potential, in the Fourier basis: every
    coefficient off the serial chain's support is rounding."""
    theta = lagrangian_parameters(robot)
    layout = LagrangianLayout(robot.n_joints, serial_chain=True)
    off = np.ones(theta.size, dtype=bool)
    off[layout.support] = False
    assert np.abs(theta[off]).max() <= 1e-13 * np.abs(theta).max()
    assert np.abs(theta[layout.support]).max() == np.abs(theta).max()


@pytest.mark.parametrize("n", [4, 5])
def test_the_support_is_tight_on_a_generic_chain(n):
    """On random axes every column of M in the support is used: no smaller
    set of Fourier columns holds every serial chain's inertia."""
    robot = _random_chain(n, n)
    theta = lagrangian_parameters(robot)
    layout = LagrangianLayout(n, serial_chain=True)
    inertia = layout.support[layout.support < layout.inertia_params]
    assert np.all(np.abs(theta[inertia]) > 1e-12 * np.abs(theta).max())


def _data(robot, m, seed, q_range=np.pi):
    return make_inverse_dynamics(robot, m, q_range=q_range, random_state=seed)


def test_exact_from_fewer_samples_than_the_full_model_needs():
    """PUMA 560, 4 joints, 120 samples: 480 torques for 410 parameters of the
    serial chain (the full model has 666). Least squares, Bayesian and
    sparse fits are exact against Pinocchio: torques on other samples and the
    inertia matrix; the full model's least squares is not."""
    robot = load_robot("puma560", n_joints=4)
    X, y = _data(robot, 120, 0)
    Xt, yt = _data(robot, 500, 1)
    scale = np.abs(yt).max()
    for estimation in ("ridge", "bayesian", "sparse"):
        model = KBMInverseDynamics(
            **KW, estimation=estimation, serial_chain_columns=True
        )
        model.fit(X, y)
        assert model.n_params_ == 410 and model.coef_.shape == (666,)
        assert_allclose(model.predict(Xt), yt, atol=1e-9 * scale)
        q = Xt[:20, :4]
        assert_allclose(
            model.inertia_matrix(q), robot.inertia_matrix(q), atol=1e-9 * scale
        )
        off = np.setdiff1d(np.arange(666), model.layout_.support)
        assert np.all(model.coef_[off] == 0)
    with pytest.warns(UserWarning, match="666 parameters"):
        full = KBMInverseDynamics(**KW).fit(X, y)
    assert np.abs(full.predict(Xt) - yt).max() > 1e-3 * scale


def test_least_squares_on_a_narrow_range_in_the_orthonormal_basis():
    """Normal equations on +-45 deg (solved in the per-joint orthonormal
    bases, mapped onto the support): exact in extrapolation."""
    robot = load_robot("ur5", n_joints=4)
    train, test = paper_regions(4)
    X, y = _data(robot, 400, 2, q_range=train)
    Xt, yt = _data(robot, 300, 3, q_range=test)
    model = KBMInverseDynamics(**KW, solver="normal", serial_chain_columns=True).fit(
        X, y
    )
    assert_allclose(model.predict(Xt), yt, atol=1e-8 * np.abs(yt).max())


def test_evaluators_pickles_and_partial_fit():
    """The evaluators equal predict; a pickle predicts the same; partial_fit
    (RLS) on the serial chain is exact against Pinocchio."""
    robot = load_robot("puma560", n_joints=4)
    X, y0 = _data(robot, 300, 6)
    y = y0 + 0.01 * np.random.default_rng(7).normal(size=y0.shape)
    Xt, _ = _data(robot, 50, 8)
    model = KBMInverseDynamics(
        **KW, estimation="bayesian", friction=True, serial_chain_columns=True
    ).fit(X, y)
    ref = model.predict(Xt)
    for form in ("paper", "lagrangian"):
        assert_evaluator_equals(model.fast_predictor(form=form), Xt, ref, 4)
    mean, std = pickle.loads(pickle.dumps(model)).predict(Xt, return_std=True)
    assert np.array_equal(mean, ref) and np.all(std > 0)
    # RLS from a wide start (P0 = 1e8 I): least squares on the support
    online = KBMInverseDynamics(
        **KW, serial_chain_columns=True, incremental="rls", rls_init=1e8
    )
    for a in range(0, 300, 100):
        online.partial_fit(X[a : a + 100], y0[a : a + 100])
    assert online.n_params_ == 410 and np.count_nonzero(online.coef_) == 410
    Xt, yt = _data(robot, 50, 8)
    assert_allclose(online.predict(Xt), yt, atol=1e-9 * np.abs(yt).max())
    with pytest.raises(ValueError, match="serial_chain_columns model keeps a subset"):
        model.adaptive_predictor()


def test_positive_inertia_projection_keeps_the_support():
    """At 5 % noise on +-45 deg the enforced model is positive definite and
    still zero off the support."""
    robot = load_robot("puma560", n_joints=3)
    train, _ = paper_regions(3)
    X, y0 = _data(robot, 60, 9, q_range=train)
    y = add_paper_noise(y0, 0.05, np.random.default_rng(10))
    model = KBMInverseDynamics(
        **KW,
        estimation="bayesian",
        serial_chain_columns=True,
        positive_inertia="enforce",
    ).fit(X, y)
    assert model.inertia_certificate_.status != "not positive definite"
    off = np.setdiff1d(np.arange(112), model.layout_.support)
    assert np.all(model.coef_[off] == 0)
    q = np.random.default_rng(11).uniform(-np.pi, np.pi, (500, 3))
    assert np.linalg.eigvalsh(model.inertia_matrix(q)).min() > 0


@pytest.mark.parametrize(
    "params, match",
    [
        (dict(structure="paper", basis="fourier"), "structure='paper'"),
        (dict(structure="lagrangian"), "basis='bezier'"),
    ],
)
def test_serial_chain_says_what_it_needs(params, match):
    X, y = _data(load_robot("puma560", n_joints=2), 50, 0)
    with pytest.raises(ValueError, match=match):
        KBMInverseDynamics(serial_chain_columns=True, **params).fit(X, y)


def test_the_old_name_serial_chain_still_works_with_a_future_warning():
    """``serial_chain=True`` (the name before 0.3) fits the same model as
    ``serial_chain_columns=True``, with a FutureWarning naming the new one."""
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 80, random_state=0)
    new = KBMInverseDynamics(**KW, serial_chain_columns=True).fit(X, y)
    with pytest.warns(FutureWarning, match="renamed serial_chain_columns"):
        old = KBMInverseDynamics(**KW, serial_chain=True).fit(X, y)
    np.testing.assert_array_equal(old.coef_, new.coef_)
    assert old.n_params_ == new.n_params_ < KBMInverseDynamics(**KW).fit(X, y).n_params_
