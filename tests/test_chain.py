"""KBMChainDynamics: the factored chain against Pinocchio and finite differences."""

import pickle

import numpy as np
import pytest

from sklearn_kbm import KBMChainDynamics
from sklearn_kbm._chain import chain_torques, geometry_size
from sklearn_kbm._chain.fit import ChainProblem
from sklearn_kbm.baselines import RigidBodyRegressor
from sklearn_kbm.datasets import add_paper_noise, load_robot, make_inverse_dynamics
from sklearn_kbm.metrics import normalized_mean_squared_error

pin = pytest.importorskip("pinocchio")


def _random_chain(n, rng):
    """A Pinocchio chain of ``n`` z-joints placed by a random geometry."""
    theta = np.concatenate([[0.3, 0.7], rng.normal(size=4 * (n - 1))])
    return _chain_of(theta, rng)


def _chain_of(theta, rng):
    """A Pinocchio chain of z-joints placed by ``theta`` (the chain's
    geometry), with random bodies."""
    n = (len(theta) - 2) // 4 + 1
    model = pin.Model()
    b, c = theta[0], theta[1]
    g = 9.81 * np.array([np.sin(b) * np.cos(c), np.sin(b) * np.sin(c), -np.cos(b)])
    model.gravity = pin.Motion(g, np.zeros(3))
    dh = theta[2:].reshape(n - 1, 4)
    parent, params = 0, []
    for k in range(n):
        place = pin.SE3.Identity()
        if k:
            alpha, a, th, d = dh[k - 1]
            rot = pin.utils.rpyToMatrix(alpha, 0, 0) @ pin.utils.rpyToMatrix(0, 0, th)
            place = pin.SE3(rot, np.array([a, -np.sin(alpha) * d, np.cos(alpha) * d]))
        joint = model.addJoint(parent, pin.JointModelRZ(), place, f"j{k}")
        inertia = pin.Inertia.Random()
        model.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
        params.append(inertia.toDynamicParameters())
        parent = joint
    return theta, model, np.concatenate(params)


@pytest.mark.parametrize("n", [1, 3, 7])
def test_torques_and_regressor_match_pinocchio(n):
    rng = np.random.default_rng(n)
    theta, model, inertial = _random_chain(n, rng)
    data = model.createData()
    q, qd, qdd = rng.normal(size=(3, 40, n))
    tau = np.array([pin.rnea(model, data, *x) for x in zip(q, qd, qdd)])
    scale = np.abs(tau).max()
    Y = chain_torques(theta, q, qd, qdd)
    assert Y.shape == (40, n, 10 * n)
    np.testing.assert_allclose(Y @ inertial, tau, rtol=0, atol=1e-13 * scale)
    direct = chain_torques(theta, q, qd, qdd, inertial=inertial)
    np.testing.assert_allclose(direct, tau, rtol=0, atol=1e-13 * scale)


def test_complex_step_jacobian_matches_finite_differences():
    rng = np.random.default_rng(0)
    n = 4
    theta, _, inertial = _random_chain(n, rng)
    q, qd, qdd = rng.normal(size=(3, 30, n))
    problem = ChainProblem(
        q,
        qd,
        qdd,
        np.zeros((30, n)),
        np.ones(n),
        np.zeros((30, n, 0)),
        g=9.81,
        rcond=1e-10,
    )
    J = problem.torque_jacobian(theta, inertial)
    assert J.shape == (30 * n, geometry_size(n))
    h = 1e-6
    # the last joint's offset and shift are not searched (its inertia absorbs them)
    assert not problem.free[-2:].any() and problem.free[:-2].all()
    np.testing.assert_array_equal(J[:, -2:], 0.0)
    for i in range(len(theta) - 2):
        e = np.zeros_like(theta)
        e[i] = h
        fd = (
            chain_torques(theta + e, q, qd, qdd, inertial=inertial)
            - chain_torques(theta - e, q, qd, qdd, inertial=inertial)
        ) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd.ravel(), rtol=0, atol=1e-7)


@pytest.mark.parametrize(
    "name, n_joints, n_train, physical, snap",
    # the PUMA 560's published links 1 and 3 are no rigid bodies (pseudo-
    # inertia eigenvalues -0.175 and -0.0037): only the unconstrained chain
    # reproduces it exactly (the consistent one: test_physical.py)
    # (and with the geometry snapped where the data allow it: still exact)
    [
        ("puma560", 4, 120, False, False),
        ("ur5", 4, 120, True, False),
        ("ur5", 4, 120, True, True),
        ("z1", 5, 200, True, False),
    ],
)
def test_noise_free_fit_is_exact(name, n_joints, n_train, physical, snap):
    robot = load_robot(name, n_joints=n_joints)
    X, y = make_inverse_dynamics(robot, n_train, random_state=0)
    model = KBMChainDynamics(physical=physical, snap_geometry=snap, random_state=0).fit(
        X, y
    )
    assert model.cost_ < 1e-20
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=1)
    nmse = normalized_mean_squared_error(
        yt, model.predict(Xt), multioutput="raw_values"
    )
    assert nmse.max() < 1e-16
    n = robot.n_joints
    Q, Qd = Xt[:20, :n], Xt[:20, n : 2 * n]
    M = robot.inertia_matrix(Q)
    np.testing.assert_allclose(model.inertia_matrix(Q), M, atol=1e-9 * np.abs(M).max())
    g = robot.gravity(Q)
    np.testing.assert_allclose(model.gravity(Q), g, atol=1e-9 * np.abs(g).max())
    c = robot.coriolis(Q, Qd)
    np.testing.assert_allclose(model.coriolis(Q, Qd), c, atol=1e-9 * np.abs(c).max())
    np.testing.assert_allclose(
        model.inertia_matrix(Q[0]), M[0], atol=1e-9 * np.abs(M).max()
    )


def test_armature_and_friction_are_learned():
    robot = load_robot("puma560", n_joints=3, armature=True, friction=True)
    X, y = make_inverse_dynamics(robot, 150, random_state=0)
    model = KBMChainDynamics(friction=True, random_state=0).fit(X, y)
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=1)
    nmse = normalized_mean_squared_error(
        yt, model.predict(Xt), multioutput="raw_values"
    )
    assert nmse.max() < 1e-16
    # without friction columns the same data cannot be fitted
    plain = KBMChainDynamics(n_starts=4, random_state=0).fit(X, y)
    assert plain.cost_ > 1e-6


def test_noisy_fit_matches_the_oracle_and_its_intervals_cover():
    robot = load_robot("puma560", n_joints=3)
    X, y0 = make_inverse_dynamics(robot, 1000, random_state=0)
    rng = np.random.default_rng(1)
    y = add_paper_noise(y0, 0.05, rng)
    Xt, yt0 = make_inverse_dynamics(robot, 2000, random_state=2)
    yt = add_paper_noise(yt0, 0.05, np.random.default_rng(3))
    model = KBMChainDynamics(n_starts=12, random_state=0).fit(X, y)
    oracle = RigidBodyRegressor(robot=robot, armature=True).fit(X, y)
    err = normalized_mean_squared_error(yt0, model.predict(Xt))
    err_oracle = normalized_mean_squared_error(yt0, oracle.predict(Xt))
    # the geometry costs degrees of freedom the oracle does not have: 2.05x here
    assert err < 3 * err_oracle
    mean, std = model.predict(Xt, return_std=True)
    coverage = (np.abs(yt - mean) < 1.96 * std).mean(axis=0)
    assert np.all((coverage > 0.93) & (coverage < 0.97)), coverage
    sigma = 0.05 * (y0.max(0) - y0.min(0))
    np.testing.assert_allclose(model.noise_std_, sigma, rtol=0.1)


def test_pickle_and_one_dimensional_target():
    robot = load_robot("ur5", n_joints=1)
    X, y = make_inverse_dynamics(robot, 50, random_state=0)
    model = KBMChainDynamics(random_state=0).fit(X, y[:, 0])
    Xt, yt = make_inverse_dynamics(robot, 50, random_state=1)
    pred = model.predict(Xt)
    assert pred.shape == (50,)
    np.testing.assert_allclose(pred, yt[:, 0], atol=1e-9 * np.abs(yt).max())
    again = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(again.predict(Xt), pred)
    mean, std = again.predict(Xt, return_std=True)
    assert std.shape == (50,) and np.all(std > 0)


def test_an_all_zero_torque_log_is_refused():
    X, _ = make_inverse_dynamics(load_robot("puma560", n_joints=3), 50, random_state=0)
    with pytest.raises(ValueError, match="zero everywhere"):
        KBMChainDynamics().fit(X, np.zeros((50, 3)))


def test_errors_say_what_is_expected():
    X = np.zeros((10, 10))
    with pytest.raises(ValueError, match="needs 3\\*n_joints = 9 columns"):
        KBMChainDynamics().fit(X, np.ones((10, 3)))
    model = KBMChainDynamics(n_starts=1).fit(
        *make_inverse_dynamics(load_robot("ur5", n_joints=2), 30, random_state=0)
    )
    with pytest.raises(ValueError, match="the model has 2 joints"):
        model.inertia_matrix(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="qd has shape \\(3, 3\\)"):
        model.coriolis(np.zeros((3, 2)), np.zeros((3, 3)))


@pytest.mark.parametrize(
    "name",
    [
        "puma560",
        "xarm7",
        pytest.param("panda", marks=pytest.mark.slow),  # 22 s here
        pytest.param("kinova", marks=pytest.mark.slow),
    ],
)
def test_six_and_seven_joints_exact_from_150_samples(name):
    """The whole arm (PUMA 560 on the full circle, the 7-joint xArm7 and
    Panda over their joint ranges) from 150 noise-free samples: the geometry search finds the
    chain and the predictions on new samples are exact to rounding."""
    robot = load_robot(name)
    X, y = make_inverse_dynamics(robot, 150, random_state=0)
    model = KBMChainDynamics(random_state=0).fit(X, y)
    Xt, yt = make_inverse_dynamics(robot, 500, random_state=1)
    nmse = normalized_mean_squared_error(
        yt, model.predict(Xt), multioutput="raw_values"
    )
    assert nmse.max() < 1e-18, nmse
    n = robot.n_joints
    M = robot.inertia_matrix(Xt[:10, :n])
    np.testing.assert_allclose(
        model.inertia_matrix(Xt[:10, :n]), M, atol=1e-9 * np.abs(M).max()
    )


def test_in_a_grid_search_with_groups():
    """A pipeline member like any regressor: GridSearchCV over n_screen with
    GroupKFold, scored by R^2 on held-out samples (exact data: 1.0)."""
    from sklearn.model_selection import GridSearchCV, GroupKFold

    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 120, random_state=0)
    groups = np.repeat(np.arange(4), 30)
    search = GridSearchCV(
        KBMChainDynamics(n_starts=6, random_state=0),
        {"n_screen": [40, 80]},
        cv=GroupKFold(n_splits=2),
    ).fit(X, y, groups=groups)
    assert search.best_score_ > 1 - 1e-12
    Xt, yt = make_inverse_dynamics(robot, 100, random_state=1)
    assert search.score(Xt, yt) > 1 - 1e-12


def test_warnings_for_few_samples_and_a_lonely_minimum():
    robot = load_robot("puma560", n_joints=3)
    # 3 joints: 8 searched geometric + 30 inertial + 3 armature = 41 parameters
    X, y = make_inverse_dynamics(robot, 10, random_state=0)
    # (physical=False: the warnings are the subject, and the consistent
    # descent on 10 samples takes seconds)
    with pytest.warns(UserWarning, match="41 parameters and is determined from 14"):
        KBMChainDynamics(n_starts=1, physical=False, random_state=0).fit(X, y)
    X, y0 = make_inverse_dynamics(robot, 200, random_state=0)
    y = add_paper_noise(y0, 0.05, np.random.default_rng(0))
    from sklearn.exceptions import ConvergenceWarning

    with pytest.warns(ConvergenceWarning, match="one of 1 starts only"):
        KBMChainDynamics(n_starts=1, physical=False, random_state=0).fit(X, y)


def test_parallel_starts_find_the_same_chain():
    robot = load_robot("ur5", n_joints=3)
    X, y = make_inverse_dynamics(robot, 80, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 100, random_state=1)
    model = KBMChainDynamics(n_jobs=2, random_state=0).fit(X, y)
    assert model.cost_ < 1e-20
    np.testing.assert_allclose(model.predict(Xt), yt, atol=1e-9 * np.abs(yt).max())


@pytest.mark.parametrize("transmission", [None, "coupled"])
@pytest.mark.parametrize(
    "coulomb_velocity, stribeck_velocity", [(0.0, None), (0.05, None), (0.05, 0.3)]
)
def test_fast_predictor_equals_predict(
    transmission, coulomb_velocity, stribeck_velocity
):
    robot = load_robot("ur5", n_joints=4)
    X, y = make_inverse_dynamics(robot, 60, random_state=0)
    R = None
    if transmission:
        R = np.eye(4)
        R[3, 2] = 1.0  # motor 3 turns with joints 2 and 3 (a coupled wrist)
    model = KBMChainDynamics(
        n_starts=2,
        friction=True,
        coulomb_velocity=coulomb_velocity,
        stribeck_velocity=stribeck_velocity,
        transmission=R,
        random_state=0,
    ).fit(X, y)
    assert model.coef_.size == 10 * 4 + 4 * (4 if stribeck_velocity is None else 6)
    tau = model.fast_predictor()
    Xt, _ = make_inverse_dynamics(robot, 20, random_state=1)
    ref = model.predict(Xt)
    got = np.array([tau(x[:4], x[4:8], x[8:]) for x in Xt])
    # the UR5's three parallel axes let the fitted lengths slide (to ~100 m)
    # and the inertial parameters with them; the two evaluation orders then
    # agree to 1e-10 of the torques, not 1e-15
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    again = pickle.loads(pickle.dumps(tau))
    np.testing.assert_array_equal(again(Xt[0, :4], Xt[0, 4:8], Xt[0, 8:]), got[0])


def test_coupled_wrist_friction_is_learned_at_the_motors():
    """Friction at a motor that turns two joints (R[3, 2] = 1): the model with
    the transmission fits it exactly, joint-side friction cannot."""
    from sklearn_kbm.baselines import RigidBodyRegressor  # noqa: F401 (same model)

    robot = load_robot("puma560", n_joints=4)
    R = np.eye(4)
    R[3, 2] = 1.0
    X, y = make_inverse_dynamics(robot, 200, random_state=0)
    n = 4
    u = X[:, n : 2 * n] @ R.T
    motor = 0.3 * u + 0.2 * np.sign(u)  # viscous and Coulomb at the motors
    y = y + motor @ R
    model = KBMChainDynamics(friction=True, transmission=R, random_state=0).fit(X, y)
    assert model.cost_ < 1e-20
    joint_side = KBMChainDynamics(friction=True, n_starts=4, random_state=0).fit(X, y)
    assert joint_side.cost_ > 1e-8
    Xt, yt = make_inverse_dynamics(robot, 100, random_state=1)
    ut = Xt[:, n : 2 * n] @ R.T
    yt = yt + (0.3 * ut + 0.2 * np.sign(ut)) @ R
    nmse = normalized_mean_squared_error(
        yt, model.predict(Xt), multioutput="raw_values"
    )
    assert nmse.max() < 1e-16


def test_stribeck_friction_is_learned():
    """Break-away friction ``(d+ s+ + d- s-) exp(-(qd / v_s)^2)`` on top of
    viscous and smooth Coulomb friction, added to Pinocchio's torques: the
    chain with the Stribeck levels fits it to rounding and recovers the
    levels; without them it cannot."""
    robot = load_robot("puma560", n_joints=3)
    # slow rows (|qd| <= 0.5 rad/s), where the Stribeck term acts
    X, y = make_inverse_dynamics(robot, 200, qd_range=0.5, random_state=0)
    n, vc, vs = 3, 0.05, 0.4
    visc, cp, cn = np.array([0.3, 0.2, 0.1]), np.array([0.5, 0.4, 0.3]), -0.6
    dp, dn = np.array([0.8, 0.6, 0.4]), np.array([-0.7, -0.5, -0.2])

    def friction(qd):
        t = np.tanh(qd / vc)
        sp, sn = (1 + t) / 2, (1 - t) / 2
        g = np.exp(-((qd / vs) ** 2))
        return visc * qd + cp * sp + cn * sn + (dp * sp + dn * sn) * g

    y = y + friction(X[:, n : 2 * n])
    model = KBMChainDynamics(
        friction=True, coulomb_velocity=vc, stribeck_velocity=vs, random_state=0
    ).fit(X, y)
    assert model.cost_ < 1e-20
    # coef_: inertial (10 n), armature, viscous, Coulomb +, -, Stribeck +, -
    levels = model.coef_[10 * n :].reshape(6, n)
    np.testing.assert_allclose(levels[4], dp, rtol=1e-8)
    np.testing.assert_allclose(levels[5], dn, rtol=1e-8)
    Xt, yt = make_inverse_dynamics(robot, 100, qd_range=0.5, random_state=1)
    yt = yt + friction(Xt[:, n : 2 * n])
    nmse = normalized_mean_squared_error(
        yt, model.predict(Xt), multioutput="raw_values"
    )
    assert nmse.max() < 1e-16
    # the learned friction alone, against the friction added
    V = np.linspace(-0.5, 0.5, 41)[:, None] * np.ones(n)
    np.testing.assert_allclose(model.friction_torque(V), friction(V), rtol=0, atol=1e-8)
    np.testing.assert_allclose(
        model.friction_torque(V[3]), friction(V[3:4])[0], atol=1e-8
    )
    without = KBMChainDynamics(
        friction=True, coulomb_velocity=vc, n_starts=4, random_state=0
    ).fit(X, y)
    assert without.cost_ > 1e-8
    with pytest.raises(ValueError, match="needs friction=True"):
        KBMChainDynamics(stribeck_velocity=vs).fit(X, y)


def test_friction_torque_and_its_std_under_noise():
    """The friction learned from noisy torques, against the robot's own
    (Robotics Toolbox viscous and Coulomb values of the PUMA 560, armature
    included): pooled over three noise draws, its errors in units of its
    standard deviation have an RMS near 1 (1.02 over ten draws, coverage
    0.949); a model without friction refuses."""
    robot = load_robot("puma560", n_joints=3, armature=True, friction=True)
    X, y0 = make_inverse_dynamics(robot, 1500, random_state=0)
    V = np.random.default_rng(0).uniform(-1, 1, size=(400, 3))
    ref = robot.friction_torque(V)
    zs = []
    for seed in range(1, 4):
        y = add_paper_noise(y0, 0.05, np.random.default_rng(seed))
        # the Laplace intervals are those of the least squares: checked on
        # the unconstrained fit (the consistent one's descent costs 6 s a fit)
        model = KBMChainDynamics(
            friction=True, n_starts=6, physical=False, random_state=0
        ).fit(X, y)
        f, f_std = model.friction_torque(V, return_std=True)
        assert f_std.shape == f.shape and np.all(f_std > 0)
        assert np.abs(f - ref).max() < 0.05 * np.abs(ref).max()
        zs.append((f - ref) / f_std)
    z = np.concatenate(zs)
    rms = np.sqrt(np.mean(z**2))
    assert 0.7 < rms < 1.4, rms
    assert 0.85 < np.mean(np.abs(z) < 1.96), np.mean(np.abs(z) < 1.96)
    f1, s1 = model.friction_torque(V[0], return_std=True)
    np.testing.assert_array_equal(f1, f[0])
    np.testing.assert_array_equal(s1, f_std[0])
    plain = KBMChainDynamics(n_starts=1).fit(X[:50], y0[:50])
    with pytest.raises(ValueError, match="friction=False"):
        plain.friction_torque(V)


def test_fit_memory_does_not_grow_with_the_square_of_the_rows():
    """The geometry's null space comes from the right singular vectors only:
    a left basis of (rows x rows) would be 288 MB for these 3000 samples of
    2 joints (36 GiB at 10,000 samples of 7 joints, where it crashed)."""
    import tracemalloc

    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 3000, random_state=0)
    tracemalloc.start()
    try:
        model = KBMChainDynamics(random_state=0).fit(X, y)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 100e6, peak / 1e6
    Xt, yt = make_inverse_dynamics(robot, 200, random_state=1)
    assert np.abs(model.predict(Xt) - yt).max() < 1e-8 * np.abs(yt).max()
