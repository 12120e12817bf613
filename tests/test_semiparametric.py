"""The semi-parametric model: a physics model plus a KBM model of its residual,
against Pinocchio's torques and the robot's own friction."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sklearn_kbm import KBMInverseDynamics, SemiParametricRegressor
from sklearn_kbm.baselines import RigidBodyRegressor
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics


@pytest.fixture(scope="module")
def puma3():
    return load_robot("puma560", n_joints=3, friction=True)


def test_the_residual_model_learns_the_friction_the_physics_lacks(puma3):
    """Rigid-body identification without friction on torques with the PUMA's
    viscous and Coulomb friction: the sum is exact, and the residual model's
    friction is the robot's (the rigid-body part cannot absorb it)."""
    X, y = make_inverse_dynamics(puma3, 400, random_state=0)
    Xt, yt = make_inverse_dynamics(puma3, 200, random_state=1)
    physics_only = RigidBodyRegressor(robot=puma3).fit(X, y)
    err_physics = np.abs(physics_only.predict(Xt) - yt).max()
    model = SemiParametricRegressor(RigidBodyRegressor(robot=puma3)).fit(X, y)
    assert np.abs(model.predict(Xt) - yt).max() < 1e-8 * np.abs(yt).max()
    assert err_physics > 1e-2 * np.abs(yt).max()  # the friction it misses
    qd = Xt[:, 3:6]
    assert_allclose(
        model.residual_.friction_torque(qd),
        puma3.friction_torque(qd),
        atol=1e-8 * np.abs(yt).max(),
    )


def test_standard_deviations_are_the_residual_models(puma3):
    X, y = make_inverse_dynamics(puma3, 300, noise=0.05, random_state=2)
    Xt, _ = make_inverse_dynamics(puma3, 50, random_state=3)
    model = SemiParametricRegressor(RigidBodyRegressor(robot=puma3), gate=None).fit(
        X, y
    )
    p, s = model.predict(Xt, return_std=True)
    r, sr = model.residual_.predict(Xt, return_std=True)
    assert_allclose(p, model.physics_.predict(Xt) + r, rtol=1e-12)
    assert np.array_equal(s, sr) and s.shape == p.shape and np.all(s > 0)


def test_partial_fit_adapts_the_residual_to_a_payload(puma3):
    """After a payload is attached, NLMS steps on the new arm's torques move
    the predictions towards Pinocchio's torques of that arm; the physics
    model is not refitted."""
    X, y = make_inverse_dynamics(puma3, 400, random_state=4)
    residual = KBMInverseDynamics(
        structure="lagrangian", friction=True, incremental="nlms"
    )
    model = SemiParametricRegressor(RigidBodyRegressor(robot=puma3), residual=residual)
    model.fit(X, y)
    heavy = load_robot(
        "puma560",
        n_joints=3,
        friction=True,
        payload={"mass": 2.0, "com": [0.0, 0.0, 0.1]},
    )
    Xn, yn = make_inverse_dynamics(heavy, 600, random_state=5)
    Xt, yt = make_inverse_dynamics(heavy, 200, random_state=6)
    before = np.mean((model.predict(Xt) - yt) ** 2)
    coef = model.physics_.coef_.copy()
    for _ in range(3):
        model.partial_fit(Xn, yn)
    after = np.mean((model.predict(Xt) - yt) ** 2)
    assert after < 0.5 * before
    assert np.array_equal(model.physics_.coef_, coef)


def test_the_gate_keeps_a_residual_that_is_exact(puma3):
    """Noise-free torques with friction the physics lacks: the residual model
    is exact on the held-out rows, so each gate is 1 (the least-squares
    factor of a vector on itself) and the prediction is the ungated one."""
    X, y = make_inverse_dynamics(puma3, 400, random_state=7)
    Xt, yt = make_inverse_dynamics(puma3, 100, random_state=8)
    model = SemiParametricRegressor(
        RigidBodyRegressor(robot=puma3), gate="validation"
    ).fit(X, y)
    assert_allclose(model.gate_, 1.0, atol=1e-8)
    assert np.abs(model.predict(Xt) - yt).max() < 1e-8 * np.abs(yt).max()
    mse = model.validation_mse_
    assert np.all(mse["sum"] < 1e-12 * mse["physics"])


@pytest.mark.parametrize(
    "fraction, groups, cut",
    [
        (0.25, None, 300),  # the last quarter of the rows
        (0.2, np.repeat(np.arange(4), 100), 300),  # the last of 4 trajectories
        (0.2, np.repeat([5, 2], [250, 150]), 250),  # a whole trajectory, 37.5 %
    ],
)
def test_the_gate_and_the_interval_scale_are_the_validation_least_squares(
    puma3, fraction, groups, cut
):
    """On noisy torques the gate and the interval scale equal what the split
    gives by hand: models fitted on the rows before ``cut`` (the last rows, or
    the last trajectory whole), the least-squares factor of the held-out
    residual on the predicted one (clipped to [0, 1]), and the root mean
    square standardised error."""
    X, y = make_inverse_dynamics(puma3, 400, noise=0.05, random_state=9)
    physics = RigidBodyRegressor(robot=puma3, friction=True)
    residual = KBMInverseDynamics(
        structure="lagrangian", estimation="bayesian", positive_inertia="off"
    )
    model = SemiParametricRegressor(
        physics, residual=residual, gate="validation", validation_fraction=fraction
    ).fit(X, y, groups=groups)
    a, b = slice(0, cut), slice(cut, 400)
    ph = RigidBodyRegressor(robot=puma3, friction=True).fit(X[a], y[a])
    res = KBMInverseDynamics(
        structure="lagrangian", estimation="bayesian", positive_inertia="off"
    ).fit(X[a], y[a] - ph.predict(X[a]))
    r = y[b] - ph.predict(X[b])
    p, s = res.predict(X[b], return_std=True)
    c = np.array(
        [np.linalg.lstsq(p[:, [j]], r[:, j], rcond=None)[0][0] for j in range(3)]
    )
    assert_allclose(model.gate_, np.clip(c, 0, 1), rtol=1e-8, atol=1e-12)
    e = r - model.gate_ * p
    assert_allclose(model.interval_scale_, np.sqrt(np.mean((e / s) ** 2, 0)), rtol=1e-8)
    assert_allclose(model.validation_mse_["physics"], np.mean(r**2, 0), rtol=1e-12)
    Xt, _ = make_inverse_dynamics(puma3, 50, random_state=10)
    mean, std = model.predict(Xt, return_std=True)
    rt, st = model.residual_.predict(Xt, return_std=True)
    assert_allclose(mean, model.physics_.predict(Xt) + model.gate_ * rt, rtol=1e-12)
    assert_allclose(std, model.interval_scale_ * st, rtol=1e-12)


def test_the_gate_closes_on_a_residual_that_fits_only_noise(puma3):
    """An exact physics model and a 1-nearest-neighbour residual that
    memorises the noise: its held-out predictions are noise independent of
    the held-out noise, so the gates close (near 0) and the gated model is
    closer to the noise-free torques than the ungated one."""
    from sklearn.neighbors import KNeighborsRegressor

    arm = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(arm, 600, noise=0.05, random_state=11)
    Xt, yt = make_inverse_dynamics(arm, 300, random_state=12)
    kw = dict(residual=KNeighborsRegressor(n_neighbors=1))
    gated = SemiParametricRegressor(
        RigidBodyRegressor(robot=arm), gate="validation", **kw
    ).fit(X, y)
    plain = SemiParametricRegressor(RigidBodyRegressor(robot=arm), gate=None, **kw).fit(
        X, y
    )
    assert np.all(gated.gate_ < 0.3)
    err = np.mean((gated.predict(Xt) - yt) ** 2, 0)
    assert np.all(err < 0.5 * np.mean((plain.predict(Xt) - yt) ** 2, 0))
    assert gated.interval_scale_ is None
    with pytest.raises(ValueError, match="needs a residual model with standard"):
        gated.predict(Xt, return_std=True)


def test_the_gate_needs_rows_on_both_sides(puma3):
    X, y = make_inverse_dynamics(puma3, 30, random_state=13)
    model = SemiParametricRegressor(
        RigidBodyRegressor(robot=puma3), gate="validation", validation_fraction=0.2
    )
    with pytest.raises(ValueError, match="holds out 6 of 30 rows"):
        model.fit(X, y)


def test_the_gate_needs_a_trajectory_to_fit_and_one_id_per_row(puma3):
    X, y = make_inverse_dynamics(puma3, 60, random_state=14)
    model = SemiParametricRegressor(RigidBodyRegressor(robot=puma3), gate="validation")
    with pytest.raises(ValueError, match="in 1 of 1 trajectories .* leaves none"):
        model.fit(X, y, groups=np.zeros(60))
    with pytest.raises(ValueError, match=r"one trajectory id per row, shape \(60,\)"):
        model.fit(X, y, groups=np.zeros(59))


def test_the_default_gates_where_the_rows_allow(puma3):
    """gate="auto" (the default): a residual model that hurts on held-out
    rows is gated as with gate="validation"; too few rows to validate: the
    ungated sum, with a warning."""
    arm = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(arm, 600, noise=0.05, random_state=11)
    from sklearn.neighbors import KNeighborsRegressor

    kw = dict(residual=KNeighborsRegressor(n_neighbors=1))
    auto = SemiParametricRegressor(RigidBodyRegressor(robot=arm), **kw).fit(X, y)
    explicit = SemiParametricRegressor(
        RigidBodyRegressor(robot=arm), gate="validation", **kw
    ).fit(X, y)
    np.testing.assert_array_equal(auto.gate_, explicit.gate_)
    assert np.all(auto.gate_ < 0.3)
    X, y = make_inverse_dynamics(puma3, 30, random_state=13)
    with pytest.warns(UserWarning, match="not gated"):
        few = SemiParametricRegressor(RigidBodyRegressor(robot=puma3)).fit(X, y)
    assert few.validation_mse_ is None and np.all(few.gate_ == 1)
