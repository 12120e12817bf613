"""The learned chain as a robot model: Pinocchio, URDF, MuJoCo, forward dynamics."""

import pickle

import numpy as np
import pytest

from sklearn_kbm import KBMChainDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

pin = pytest.importorskip("pinocchio")


@pytest.fixture(scope="module")
def panda4():
    robot = load_robot("panda", n_joints=4)
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    # the Panda has no rotor inertia: add a known armature to learn and export
    armature = np.array([0.3, 0.2, 0.1, 0.05])
    y = y + X[:, 8:] * armature
    model = KBMChainDynamics(random_state=0).fit(X, y)
    Xt, yt = make_inverse_dynamics(robot, 40, random_state=1)
    return model, Xt, yt + Xt[:, 8:] * armature, armature


def _split(X, n):
    return X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]


def test_pinocchio_model_equals_the_chain(panda4):
    model, Xt, yt, _ = panda4
    q, qd, qdd = _split(Xt, 4)
    pm = model.to_pinocchio()
    # the armature trades with the links' inertias about the joint axes
    # (joint 0's is one column with link 0's): the model's own is exported
    np.testing.assert_allclose(pm.armature, model.coef_[40:44], rtol=1e-12)
    data = pm.createData()
    tau = model.predict(Xt)
    scale = np.abs(tau).max()
    rnea = np.array([pin.rnea(pm, data, *s) for s in zip(q, qd, qdd)])
    np.testing.assert_allclose(rnea, tau, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(rnea, yt, rtol=0, atol=1e-8 * scale)  # the truth
    M = np.array([pin.crba(pm, data, s) for s in q])
    M = np.triu(M) + np.swapaxes(np.triu(M, 1), 1, 2)
    np.testing.assert_allclose(model.inertia_matrix(q), M, atol=1e-10 * np.abs(M).max())
    aba = np.array([pin.aba(pm, data, *s) for s in zip(q, qd, tau)])
    fd = model.forward_dynamics(q, qd, tau)
    np.testing.assert_allclose(fd, aba, atol=1e-9 * np.abs(aba).max())
    np.testing.assert_allclose(fd, qdd, atol=1e-7 * np.abs(qdd).max())
    V = np.array([pin.computePotentialEnergy(pm, data, s) for s in q])
    np.testing.assert_allclose(model.potential_energy(q), V, atol=1e-10 * np.ptp(V))
    T = 0.5 * np.einsum("ni,nij,nj->n", qd, M, qd)
    np.testing.assert_allclose(model.kinetic_energy(q, qd), T, rtol=1e-10)
    assert model.forward_dynamics(q[0], qd[0], tau[0]).shape == (4,)


def test_urdf_loads_in_pinocchio_and_mujoco(panda4, tmp_path):
    mujoco = pytest.importorskip("mujoco")
    model, Xt, _, _ = panda4
    q, qd, qdd = _split(Xt, 4)
    path = tmp_path / "arm.urdf"
    text = model.to_urdf(path)
    assert path.read_text() == text
    tau = model.predict(Xt)
    scale = np.abs(tau).max()
    pu = pin.buildModelFromUrdf(str(path))
    assert pu.nq == 4
    pu.armature = model.to_pinocchio().armature
    du = pu.createData()
    rnea = np.array([pin.rnea(pu, du, *s) for s in zip(q, qd, qdd)])
    np.testing.assert_allclose(rnea, tau, rtol=0, atol=1e-8 * scale)
    mj = mujoco.MjModel.from_xml_path(str(path))
    mj.dof_armature[:] = model.to_pinocchio().armature
    mj.dof_damping[:] = 0.0
    mj.dof_frictionloss[:] = 0.0
    data = mujoco.MjData(mj)
    inverse = []
    for s in zip(q, qd, qdd):
        data.qpos[:], data.qvel[:], data.qacc[:] = s
        mujoco.mj_inverse(mj, data)
        inverse.append(data.qfrc_inverse.copy())
    np.testing.assert_allclose(np.array(inverse), tau, rtol=0, atol=1e-8 * scale)


def test_simulate_matches_a_pinocchio_rollout(panda4):
    model, Xt, _, _ = panda4
    pm = model.to_pinocchio()
    data = pm.createData()
    q0, qd0 = Xt[0, :4], Xt[0, 4:8]
    dt, steps = 2e-3, 100

    def tau_fn(t, q, qd):
        return np.array([2.0, -1.0, 0.5, 0.2]) * np.sin(5 * t)

    t, Q, Qd = model.simulate(q0, qd0, tau_fn, dt, steps)
    # the same Runge-Kutta steps on Pinocchio's ABA of the exported model
    q, v = q0.copy(), qd0.copy()

    def acc(t, q, v):
        return pin.aba(pm, data, q, v, tau_fn(t, q, v))

    for k in range(steps):
        tk = k * dt
        a1 = acc(tk, q, v)
        a2 = acc(tk + dt / 2, q + dt / 2 * v, v + dt / 2 * a1)
        a3 = acc(tk + dt / 2, q + dt / 2 * (v + dt / 2 * a1), v + dt / 2 * a2)
        a4 = acc(tk + dt, q + dt * (v + dt / 2 * a2), v + dt * a3)
        q, v = (
            q
            + dt
            / 6
            * (v + 2 * (v + dt / 2 * a1) + 2 * (v + dt / 2 * a2) + v + dt * a3),
            v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4),
        )
    np.testing.assert_allclose(Q[-1], q, atol=1e-9)
    np.testing.assert_allclose(Qd[-1], v, atol=1e-8)


def test_fast_paths_equal_predict_and_pickle():
    robot = load_robot("puma560", n_joints=3, armature=True, friction=True)
    X, y = make_inverse_dynamics(robot, 150, random_state=0)
    model = KBMChainDynamics(friction=True, random_state=0).fit(X, y)
    Xt, _ = make_inverse_dynamics(robot, 20, random_state=1)
    tau = model.predict(Xt)
    for backend in ("pinocchio", "python", "auto"):
        fast = pickle.loads(pickle.dumps(model.fast_predictor(backend=backend)))
        got = np.array([fast(x[:3], x[3:6], x[6:]) for x in Xt])
        np.testing.assert_allclose(got, tau, rtol=0, atol=1e-10 * np.abs(tau).max())
    with pytest.raises(ValueError, match="backend must be"):
        model.fast_predictor(backend="jax")


def test_coupled_transmission_fast_path_and_export():
    rng = np.random.default_rng(0)
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 200, random_state=0)
    R = np.array([[2.0, 0, 0], [0, 3.0, 0], [0, 1.0, 1.5]])
    J = np.array([0.05, 0.02, 0.03])
    y = y + (X[:, 6:] @ R.T * J) @ R
    model = KBMChainDynamics(transmission=R, random_state=0).fit(X, y)
    Xt = X[rng.choice(len(X), 10)]
    tau = model.predict(Xt)
    fast = model.fast_predictor()
    got = np.array([fast(x[:3], x[3:6], x[6:]) for x in Xt])
    np.testing.assert_allclose(got, tau, rtol=0, atol=1e-9 * np.abs(tau).max())
    # Pinocchio's armature is per joint: the diagonal of R^T J R
    learned = model.coef_[30:33]
    np.testing.assert_allclose(
        model.to_pinocchio().armature, np.diag(R.T @ np.diag(learned) @ R), rtol=1e-12
    )


def test_gravity_of_the_export_points_down():
    robot = load_robot("ur5", n_joints=3)
    X, y = make_inverse_dynamics(robot, 150, random_state=0)
    model = KBMChainDynamics(random_state=0).fit(X, y)
    pm = model.to_pinocchio()
    R0 = pm.jointPlacements[1].rotation
    np.testing.assert_allclose(
        R0 @ model.gravity_vector_, [0, 0, -model.gravity_magnitude], atol=1e-12
    )


def test_an_unconstrained_link_without_rigid_body_form_is_not_exported():
    """physical=False can leave a link of near-zero mass with a first moment
    (no centre of mass): Pinocchio's Inertia would turn it into garbage
    (torques of 1e33 measured); the export refuses, the fast path falls back
    to the float Newton-Euler, which equals predict."""
    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(
        robot, 300, noise=0.05, q_range=np.pi / 4, random_state=0
    )
    model = KBMChainDynamics(physical=False, random_state=0).fit(X, y)
    p = model.coef_[:40].reshape(4, 10)
    assert np.any((np.abs(p[:, 0]) < 1e-6) & (np.abs(p[:, 1:4]).max(1) > 1e-3))
    with pytest.raises(ValueError, match="no rigid-body form"):
        model.to_pinocchio()
    with pytest.raises(ValueError, match="no rigid-body form"):
        model.to_urdf()
    fast = model.fast_predictor()
    n = 4
    q, qd, qdd = X[0, :n], X[0, n : 2 * n], X[0, 2 * n :]
    np.testing.assert_allclose(fast(q, qd, qdd), model.predict(X[:1])[0], rtol=1e-10)
