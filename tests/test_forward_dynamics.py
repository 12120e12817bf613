"""Forward dynamics, energy and rollouts of learned models, against Pinocchio
(noise-free models: exact to rounding)."""

import numpy as np
import pinocchio as pin
import pytest

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics


@pytest.fixture(scope="module")
def robot():
    return load_robot("puma560", n_joints=3)


@pytest.fixture(scope="module", params=["lagrangian", "paper"])
def model(request, robot):
    m = 300 if request.param == "lagrangian" else 1200
    X, y = make_inverse_dynamics(robot, m, random_state=0)
    return KBMInverseDynamics(structure=request.param).fit(X, y)


def _states(n, m, seed):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(-3, 3, (m, n)),
        rng.uniform(-2, 2, (m, n)),
        rng.uniform(-20, 20, (m, n)),
    )


def _true_qdd(robot, q, qd, tau):
    """Pinocchio: M(q)^-1 (tau - RNEA(q, qd, 0)), armature included."""
    bias = robot.inverse_dynamics(np.hstack([q, qd, np.zeros_like(q)]))
    return np.linalg.solve(robot.inertia_matrix(q), (tau - bias)[..., None])[..., 0]


def test_forward_dynamics_equals_pinocchio(robot, model):
    q, qd, tau = _states(3, 40, 1)
    ref = _true_qdd(robot, q, qd, tau)
    qdd = model.forward_dynamics(q, qd, tau)
    np.testing.assert_allclose(qdd, ref, rtol=0, atol=1e-8 * np.abs(ref).max())
    one = model.forward_dynamics(q[0], qd[0], tau[0])  # one sample, 1-D
    assert one.shape == (3,)
    np.testing.assert_allclose(one, qdd[0], rtol=1e-12, atol=1e-12)
    # and back: the inverse dynamics of the result gives the torques
    back = model.predict(np.hstack([q, qd, qdd]))
    np.testing.assert_allclose(back, tau, rtol=0, atol=1e-8 * np.abs(tau).max())


def test_aba_without_armature():
    """On an arm without armature, Pinocchio's ABA itself is the truth."""
    ur5 = load_robot("ur5", n_joints=3)
    assert not np.any(ur5.model.armature)
    X, y = make_inverse_dynamics(ur5, 300, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian").fit(X, y)
    data = ur5.model.createData()
    q, qd, tau = _states(3, 20, 2)
    ref = np.array(
        [pin.aba(ur5.model, data, ur5.config(a), b, c) for a, b, c in zip(q, qd, tau)]
    )
    np.testing.assert_allclose(
        model.forward_dynamics(q, qd, tau), ref, rtol=0, atol=1e-8 * np.abs(ref).max()
    )


def test_energies_equal_pinocchio(robot):
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian").fit(X, y)
    q, qd, _ = _states(3, 30, 3)
    T_ref = 0.5 * np.einsum("mi,mij,mj->m", qd, robot.inertia_matrix(q), qd)
    np.testing.assert_allclose(model.kinetic_energy(q, qd), T_ref, rtol=1e-9)
    data = robot.model.createData()
    V_ref = np.array(
        [pin.computePotentialEnergy(robot.model, data, robot.config(a)) for a in q]
    )
    V = model.potential_energy(q)
    # up to a constant: the differences are the physical ones
    np.testing.assert_allclose(V - V[0], V_ref - V_ref[0], rtol=0, atol=1e-8)
    paper = KBMInverseDynamics().fit(
        *make_inverse_dynamics(robot, 1200, random_state=0)
    )
    with pytest.raises(ValueError, match="structure='lagrangian'"):
        paper.potential_energy(q)


@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_rollout_equals_pinocchio_rollout(robot, method):
    """An unforced rollout of the learned model and the same integrator on
    Pinocchio's dynamics: the same trajectory to rounding; RK4 conserves the
    true energy of the learned trajectory."""
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian").fit(X, y)
    q0, qd0 = np.array([0.3, -0.5, 1.0]), np.array([0.5, 0.0, -1.0])
    tau_fn = (
        (lambda t, q, qd: 2.0 * np.sin(3 * t) * np.ones(3))
        if method == "euler"
        else None
    )
    t, Q, Qd = model.simulate(q0, qd0, tau_fn, 1e-3, 300, method=method)
    assert Q.shape == Qd.shape == (301, 3) and t[-1] == pytest.approx(0.3)
    q, qd = q0.copy(), qd0.copy()
    Q_ref = [q]
    for k in range(300):  # the same integrators on the truth
        tau = np.zeros(3) if tau_fn is None else tau_fn(t[k], q, qd)

        def f(q, qd, tau=tau):
            return _true_qdd(robot, q[None], qd[None], tau[None])[0]

        if method == "euler":
            qd = qd + 1e-3 * f(q, qd)
            q = q + 1e-3 * qd
        else:
            h = 1e-3
            a1 = f(q, qd)
            a2 = f(q + h / 2 * qd, qd + h / 2 * a1)
            a3 = f(q + h / 2 * (qd + h / 2 * a1), qd + h / 2 * a2)
            a4 = f(q + h * (qd + h / 2 * a2), qd + h * a3)
            q = q + h / 6 * (
                qd + 2 * (qd + h / 2 * a1) + 2 * (qd + h / 2 * a2) + qd + h * a3
            )
            qd = qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        Q_ref.append(q)
    np.testing.assert_allclose(Q, np.array(Q_ref), rtol=0, atol=1e-8)
    if method == "rk4":
        data = robot.model.createData()
        E = [
            0.5 * v @ robot.inertia_matrix(a[None])[0] @ v
            + pin.computePotentialEnergy(robot.model, data, robot.config(a))
            for a, v in zip(Q, Qd)
        ]
        assert np.ptp(E) <= 1e-8 * max(1.0, abs(E[0]))
