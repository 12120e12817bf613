"""The planned precision of a payload estimate (``payload_precision``):
against Pinocchio's regressor where the arm is exact, and against a Fisher
information built from finite differences of the model's own torques where
the arm is learned from noisy data."""

import copy

import numpy as np
import pytest

from sklearn_kbm import KBMChainDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

LOAD = dict(mass=1.2, com=[0.03, -0.02, 0.05], inertia=np.diag([2e-3, 2e-3, 1e-3]))


def _wide(n, m, seed):
    """Rows of a motion: angles +-1.5 rad, velocities and accelerations."""
    rng = np.random.default_rng(seed)
    return np.hstack(
        [
            rng.uniform(-1.5, 1.5, (m, n)),
            rng.uniform(-2, 2, (m, n)),
            rng.uniform(-4, 4, (m, n)),
        ]
    )


def _classical(robot, X, sigma):
    """The information of the last link's ten parameters from Pinocchio's
    joint torque regressor of the true arm, rows whitened by ``sigma``."""
    import pinocchio as pin

    n = robot.model.nq
    data = robot.model.createData()
    R = np.concatenate(
        [
            pin.computeJointTorqueRegressor(
                robot.model, data, x[:n], x[n : 2 * n], x[2 * n :]
            )[:, -10:]
            / sigma[:, None]
            for x in X
        ]
    )
    return R.T @ R


def _exact(n_joints, sigma):
    """The Panda's first joints learned noise-free (exact), told the loaded
    data's noise ``sigma``."""
    robot = load_robot("panda", n_joints=n_joints)
    model = KBMChainDynamics(random_state=0).fit(
        *make_inverse_dynamics(robot, 200, random_state=0)
    )
    model.noise_std_ = sigma  # the loaded data's noise; the arm stays exact
    return robot, model


def test_given_arm_precision_is_pinocchios_on_the_exact_arm():
    """An arm learned noise-free is exact: the planned mass std were the arm
    exact is the classical one from Pinocchio's joint torque regressor of
    the true arm (the last link's ten columns) with the same noise, and the
    marginal one equals it (no uncertainty of the arm to add)."""
    sigma = np.array([0.5, 0.4, 0.3, 0.2])
    robot, model = _exact(4, sigma)
    X = _wide(4, 300, 1)
    plan = model.payload_precision(X, **LOAD)
    F = _classical(robot, X, sigma)
    w, U = np.linalg.eigh(F)
    keep = w > 1e-12 * w.max()
    c = U[:, keep].T @ np.eye(10)[0]
    assert np.linalg.norm(c) == pytest.approx(1.0, abs=1e-9)  # the mass is estimable
    classical = np.sqrt((c**2 / w[keep]).sum())
    assert plan["mass_std_given_arm"] == pytest.approx(classical, rel=1e-6)
    assert plan["mass_std"] == pytest.approx(classical, rel=1e-6)


def test_a_mass_on_three_axes_meeting_at_a_point_is_undetermined():
    """The Panda's first three axes meet at the shoulder: a load's mass
    there moves no joint, and its first moment and inertia determine the
    torques. Pinocchio's regressor of the true arm leaves the mass outside
    its row space; the plan says its std is infinite."""
    import pinocchio as pin

    sigma = np.array([0.4, 0.3, 0.2])
    robot, model = _exact(3, sigma)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, np.zeros(3))
    # each axis's distance from the shoulder point (the joint 2 frame's origin)
    o = data.oMi[2].translation
    for j in (1, 2, 3):
        p, u = data.oMi[j].translation, data.oMi[j].rotation[:, 2]
        assert np.linalg.norm(np.cross(o - p, u)) < 1e-12
    X = _wide(3, 300, 1)
    F = _classical(robot, X, sigma)
    w, U = np.linalg.eigh(F)
    assert np.linalg.norm(U[:, w < 1e-9 * w.max()].T @ np.eye(10)[0]) > 0.1
    plan = model.payload_precision(X, **LOAD)
    assert plan["mass_std"] == np.inf and plan["mass_std_given_arm"] == np.inf
    assert np.all(np.isfinite(plan["covariance"]))


@pytest.fixture(scope="module")
def learned3():
    """A 4-joint Panda learned at 5 % noise from 150 samples."""
    robot = load_robot("panda", n_joints=4)
    X, y0 = make_inverse_dynamics(robot, 150, random_state=3)
    rng = np.random.default_rng(4)
    y = y0 + rng.normal(size=y0.shape) * 0.05 * (y0.max(0) - y0.min(0))
    return KBMChainDynamics(random_state=0).fit(X, y), X, y


def _weighted_jacobian(model, X, load=None, h=1e-6):
    """Central differences of the weighted torques in (free geometry, linear
    parameters[, the load added to the last link])."""
    n = model.n_joints_
    w = model.output_weights_
    free = np.flatnonzero(model._problem(X[:1], np.zeros((1, n))).free)
    base = np.r_[model.geometry_, model.coef_]
    ng = model.geometry_.size
    loadp = np.zeros(10) if load is None else load
    idx = list(free) + list(range(ng, base.size))
    cols = []
    trial = copy.deepcopy(model)

    def tau(phi, p):
        trial.geometry_, trial.coef_ = phi[:ng], phi[ng:].copy()
        trial.coef_[10 * (n - 1) : 10 * n] += p
        return (trial.predict(X) * w).ravel()

    for i in idx:
        step = h * max(1.0, abs(base[i]))
        up, down = base.copy(), base.copy()
        up[i] += step
        down[i] -= step
        cols.append((tau(up, loadp) - tau(down, loadp)) / (2 * step))
    if load is not None:
        for i in range(10):
            e = np.zeros(10)
            e[i] = h
            cols.append((tau(base, loadp + e) - tau(base, loadp - e)) / (2 * h))
    return np.column_stack(cols)


def test_learned_arm_precision_is_the_finite_difference_fisher(learned3):
    """A 4-joint arm learned from noisy data: the planned mass and centre-of-mass
    stds are those of the Fisher information of all parameters from finite
    differences of the model's predictions -- the training rows (with the
    fit's residual variance) as the arm's prior, the loaded rows and a tare
    with the model's noise -- and a tare narrows them."""
    from sklearn_kbm._chain.physical import body_parameters

    model, X, y = learned3
    n = model.n_joints_
    Xl = _wide(n, 200, 5)
    p = body_parameters(LOAD["mass"], LOAD["com"], LOAD["inertia"])[0]
    G = _weighted_jacobian(model, X)
    s = np.linalg.svd(G, compute_uv=False)
    dof = int((s > 1e-8 * s[0]).sum())
    r = ((y - model.predict(X)) * model.output_weights_).ravel()
    s2 = float(r @ r) / (r.size - dof)
    # the loaded and tare rows whitened by the model's noise per joint
    s = np.tile(model.noise_std_ * model.output_weights_, len(Xl))[:, None]
    Gl = _weighted_jacobian(model, Xl, load=p) / s
    Gb = _weighted_jacobian(model, Xl) / s
    k = G.shape[1]
    F = np.zeros((k + 10, k + 10))
    F[:k, :k] = G.T @ G / s2
    with_tare = F + Gl.T @ Gl
    with_tare[:k, :k] += Gb.T @ Gb
    without = F + Gl.T @ Gl
    for F_, tare in ((with_tare, Xl), (without, None)):
        cov = np.linalg.pinv(F_, rcond=1e-12, hermitian=True)[k:, k:]
        J = np.zeros((3, 10))
        J[:, 0] = -p[1:4] / p[0] ** 2
        J[:, 1:4] = np.eye(3) / p[0]
        plan = model.payload_precision(Xl, **LOAD, tare=tare)
        assert plan["mass_std"] == pytest.approx(np.sqrt(cov[0, 0]), rel=1e-6)
        assert plan["com_std"] == pytest.approx(
            np.sqrt(np.diag(J @ cov @ J.T)), rel=1e-6
        )
    tared = model.payload_precision(Xl, **LOAD, tare=Xl)["mass_std"]
    plain = model.payload_precision(Xl, **LOAD)["mass_std"]
    assert tared < plain
    # the arm's uncertainty widens the classical precision
    assert tared > model.payload_precision(Xl, **LOAD)["mass_std_given_arm"]


def test_payload_precision_errors(learned3):
    model, X, _ = learned3
    with pytest.raises(ValueError, match="positive"):
        model.payload_precision(X, mass=0.0)
    with pytest.raises(ValueError, match="com must have 3"):
        model.payload_precision(X, mass=1.0, com=[0.0, 0.1])
    with pytest.raises(ValueError, match="features"):
        model.payload_precision(X[:, :6], mass=1.0)
    with pytest.raises(ValueError, match="features"):
        model.payload_precision(X, mass=1.0, tare=X[:, :6])
