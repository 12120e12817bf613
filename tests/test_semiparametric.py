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
    model = SemiParametricRegressor(RigidBodyRegressor(robot=puma3)).fit(X, y)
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
