"""The physical components with one signature on every torque model: the
datasets' robots (Pinocchio's ABA and energies as the truth), the rigid-body
identification, the semi-parametric sum and the chain's standard deviations."""

import inspect
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sklearn_kbm import KBMChainDynamics, KBMInverseDynamics, SemiParametricRegressor
from sklearn_kbm.baselines import RigidBodyRegressor
from sklearn_kbm.datasets import (
    Robot,
    add_paper_noise,
    load_robot,
    make_inverse_dynamics,
)

COMPONENTS = {
    "inertia_matrix": ["q"],
    "gravity": ["q", "return_std"],
    "coriolis": ["q", "qd", "return_std"],
    "friction_torque": ["qd", "return_std"],
    "forward_dynamics": ["q", "qd", "tau"],
    "kinetic_energy": ["q", "qd"],
    "potential_energy": ["q"],
    "simulate": ["q0", "qd0", "tau_fn", "dt", "steps", "method"],
}


@pytest.mark.parametrize(
    "cls",
    [
        KBMInverseDynamics,
        KBMChainDynamics,
        SemiParametricRegressor,
        RigidBodyRegressor,
        Robot,
    ],
)
def test_one_signature_for_every_torque_model(cls):
    """The same argument names on every model that gives torques."""
    _assert_signatures(cls)


def _assert_signatures(cls):
    for name, args in COMPONENTS.items():
        params = list(inspect.signature(getattr(cls, name)).parameters)[1:]
        assert params == args, (cls.__name__, name, params)


def test_one_signature_on_delan():
    """The DeLaN baseline too (where JAX is installed)."""
    pytest.importorskip("jax")
    from sklearn_kbm.baselines import DeLaNRegressor

    _assert_signatures(DeLaNRegressor)


def _states(n, m=6, seed=3):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, (m, n)), rng.normal(size=(m, n)), rng.normal(size=(m, n))


@pytest.mark.parametrize(
    "name, kw", [("puma560", {"n_joints": 4, "friction": True}), ("ur5", {})]
)
def test_robot_forward_dynamics_and_energies(name, kw):
    """The robot's ABA inverts its RNEA (friction included); its potential's
    gradient (central differences) is its gravity torque; its kinetic energy
    is Pinocchio's."""
    import pinocchio as pin

    robot = load_robot(name, **kw)
    n = robot.n_joints
    q, qd, qdd = _states(n)
    tau = robot.inverse_dynamics(np.hstack([q, qd, qdd]))
    assert_allclose(robot.forward_dynamics(q, qd, tau), qdd, atol=1e-9)
    assert robot.forward_dynamics(q[0], qd[0], tau[0]).shape == (n,)
    e = 1e-6
    grad = np.array(
        [
            (
                robot.potential_energy(q[0] + e * np.eye(n)[i])
                - robot.potential_energy(q[0] - e * np.eye(n)[i])
            )
            / (2 * e)
            for i in range(n)
        ]
    )
    g = robot.gravity(q[:1])[0]
    assert_allclose(grad, g, atol=1e-7 * np.abs(g).max())
    ke = [
        pin.computeKineticEnergy(robot.model, robot.data, robot.config(a), b)
        for a, b in zip(q, qd)
    ]
    assert_allclose(robot.kinetic_energy(q, qd), ke, rtol=1e-12)
    _, std = robot.gravity(q, return_std=True)
    assert np.all(std == 0.0)


def test_robot_rollout_conserves_energy():
    """Unforced and frictionless, the robot's RK4 rollout keeps its total
    energy to the integrator's error (1 ms steps, 0.3 s)."""
    robot = load_robot("puma560", n_joints=3)
    q0, qd0 = np.array([0.3, -0.5, 0.8]), np.array([0.5, 0.2, -0.4])
    _, Q, Qd = robot.simulate(q0, qd0, None, 1e-3, 300)
    E = robot.kinetic_energy(Q, Qd) + robot.potential_energy(Q)
    assert np.ptp(E) < 1e-8 * np.abs(E).max()


@pytest.mark.parametrize(
    "name, kw, friction",
    [("puma560", {"n_joints": 4, "friction": True}, True), ("panda", {}, False)],
)
def test_rigid_body_components_equal_the_robot(name, kw, friction):
    """Noise-free identification: its M, gravity, Coriolis, friction and
    forward dynamics are Pinocchio's, its potential up to a constant."""
    robot = load_robot(name, **kw)
    X, y = make_inverse_dynamics(robot, 400, random_state=0)
    model = RigidBodyRegressor(robot=robot, friction=friction).fit(X, y)
    n = robot.n_joints
    q, qd, tau = _states(n)
    assert_allclose(model.inertia_matrix(q), robot.inertia_matrix(q), atol=1e-10)
    assert_allclose(model.gravity(q), robot.gravity(q), atol=1e-9)
    assert_allclose(model.coriolis(q, qd), robot.coriolis(q, qd), atol=1e-9)
    fd = robot.forward_dynamics(q, qd, tau)
    assert_allclose(
        model.forward_dynamics(q, qd, tau), fd, rtol=1e-7, atol=1e-9 * np.abs(fd).max()
    )
    dv = model.potential_energy(q) - robot.potential_energy(q)
    assert np.ptp(dv) < 1e-9
    if friction:
        assert_allclose(model.friction_torque(qd), robot.friction_torque(qd), atol=1e-9)
    else:
        with pytest.raises(ValueError, match="friction=False"):
            model.friction_torque(qd)
    with pytest.raises(ValueError, match="no uncertainty|has none"):
        model.gravity(q, return_std=True)


def test_semiparametric_components_are_the_sum():
    """A frictionless identification plus a KBM residual on a PUMA with
    friction: the sum's components are the robot's (the residual learned the
    friction), its forward dynamics Pinocchio's ABA with friction."""
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 500, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = SemiParametricRegressor(RigidBodyRegressor(robot=robot), gate=None).fit(
            X, y
        )
    q, qd, tau = _states(3)
    assert_allclose(model.inertia_matrix(q), robot.inertia_matrix(q), atol=1e-9)
    assert_allclose(model.gravity(q), robot.gravity(q), atol=1e-9)
    assert_allclose(model.coriolis(q, qd), robot.coriolis(q, qd), atol=1e-9)
    assert_allclose(model.friction_torque(qd), robot.friction_torque(qd), atol=1e-9)
    fd = robot.forward_dynamics(q, qd, tau)
    assert_allclose(
        model.forward_dynamics(q, qd, tau), fd, atol=1e-9 * np.abs(fd).max()
    )
    assert np.ptp(model.potential_energy(q) - robot.potential_energy(q)) < 1e-9
    g, std = model.gravity(q, return_std=True)
    assert std.shape == g.shape and np.all(std >= 0)


def test_semiparametric_components_need_both_models():
    """A residual without components (a plain scikit-learn regressor) is
    refused with the model's name."""
    from sklearn.linear_model import Ridge

    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 100, random_state=0)
    model = SemiParametricRegressor(
        RigidBodyRegressor(robot=robot), residual=Ridge(), gate=None
    ).fit(X, y)
    with pytest.raises(ValueError, match="Ridge has none"):
        model.gravity(X[:2, :2])


@pytest.fixture(scope="module")
def noisy_chain():
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    y = add_paper_noise(y, 0.05, np.random.default_rng(1))
    return KBMChainDynamics(friction=True, physical=False, random_state=0).fit(X, y)


def test_chain_gravity_std_is_the_predictive_std_at_rest(noisy_chain):
    """At ``qd = qdd = 0`` the chain's torque is its gravity (friction and
    armature vanish), so the gravity's variance is the predictive variance
    less the noise's."""
    model = noisy_chain
    q = np.random.default_rng(5).uniform(-1, 1, (4, 3))
    z = np.zeros_like(q)
    g, g_std = model.gravity(q, return_std=True)
    tau, tau_std = model.predict(np.hstack([q, z, z]), return_std=True)
    assert_allclose(g, tau, atol=1e-12)
    assert_allclose(g_std**2, tau_std**2 - model.noise_std_**2, rtol=1e-8, atol=1e-14)


def test_chain_coriolis_std_scales_with_the_velocity_squared(noisy_chain):
    """``C(q, s qd) s qd = s^2 C(q, qd) qd`` for every parameter value, so its
    standard deviation scales by ``s^2``."""
    model = noisy_chain
    rng = np.random.default_rng(6)
    q, qd = rng.uniform(-1, 1, (2, 4, 3))
    c, c_std = model.coriolis(q, qd, return_std=True)
    c3, c3_std = model.coriolis(q, 3.0 * qd, return_std=True)
    assert_allclose(c3, 9.0 * c, rtol=1e-10, atol=1e-12)
    assert_allclose(c3_std, 9.0 * c_std, rtol=1e-10)
    assert np.all(c_std > 0)


def test_one_rule_for_row_weights():
    """The factored chain, the rigid-body identification and the Lagrangian
    KBM model weigh each joint's rows by ``max span / span`` (closed form);
    a joint whose torque never changes keeps weight 1."""
    from sklearn_kbm._joint_arrays import range_weights

    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 120, random_state=0)
    span = y.max(0) - y.min(0)
    models = [
        KBMChainDynamics(physical=False, n_starts=2, random_state=0),
        RigidBodyRegressor(robot=robot),
        KBMInverseDynamics(structure="lagrangian"),
    ]
    for model in models:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model.fit(X, y)
        assert_allclose(model.output_weights_, span.max() / span, rtol=1e-15)
    assert_allclose(range_weights([0.0, 1.0, 2.0], [4.0, 1.0, 3.0]), [1.0, 1.0, 4.0])


def test_chain_forward_dynamics_is_pinocchios_aba_noise_free():
    """Fitted noise-free, the factored chain's forward dynamics is the true
    arm's (Pinocchio's ABA) to rounding (measured 1e-13 relative on the
    PUMA's first 4 joints, 1e-14 on the UR5)."""
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    model = KBMChainDynamics(random_state=0).fit(X, y)
    q, qd, _ = _states(3, m=20, seed=4)
    tau = np.random.default_rng(5).normal(size=q.shape) * np.abs(y).max(0)
    truth = robot.forward_dynamics(q, qd, tau)
    assert_allclose(
        model.forward_dynamics(q, qd, tau), truth, atol=1e-10 * np.abs(truth).max()
    )
