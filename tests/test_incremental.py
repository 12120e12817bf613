"""Incremental estimation (partial_fit): RLS against its closed form, NLMS
independent of the basis, streams that converge."""

import numpy as np

from sklearn_kbm import (
    KBMForwardKinematics,
    KBMInverseDynamics,
)
from sklearn_kbm.datasets import (
    load_robot,
    make_forward_kinematics,
    make_inverse_dynamics,
)


def test_rls_equals_the_ridge_closed_form():
    # RLS from P0 = c I over all samples is ridge with alpha = 1 / c (no forgetting)
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 200, noise=0.01, random_state=0)
    c = 1e3
    model = KBMInverseDynamics(
        structure="lagrangian",
        basis="fourier",
        incremental="rls",
        rls_init=c,
        output_weights=None,
    )
    for a in range(0, 200, 7):  # batches of 7, then one at a time
        model.partial_fit(X[a : a + 7], y[a : a + 7])
    Phi = model._design(X, basis="fourier")
    T = y.reshape(-1)
    w = np.linalg.solve(Phi.T @ Phi + np.eye(Phi.shape[1]) / c, Phi.T @ T)
    np.testing.assert_allclose(model.coef_, w, atol=1e-8 * np.abs(w).max())
    assert model._P.flags.f_contiguous  # updated in its own memory


def test_rls_without_symmetric_kernels_is_the_same_update(monkeypatch):
    # beyond EIGH_MAX columns RLS avoids OpenBLAS's symmetric kernels
    from sklearn_kbm._estimation import _linalg, incremental

    rng = np.random.default_rng(0)
    Phi, Y = rng.normal(size=(300, 200)), rng.normal(size=(300, 2))
    out = []
    for limit in (_linalg.EIGH_MAX, 10):
        monkeypatch.setattr(_linalg, "EIGH_MAX", limit)
        P = incremental.rls_init_matrix(200, 5.0)
        W, P2 = incremental.rls_update(
            np.zeros((200, 2)), P, Phi, Y, forgetting_factor=0.99, rows_per_step=3
        )
        assert np.shares_memory(P, P2)
        out.append((W, np.triu(P2)))
    np.testing.assert_allclose(out[0][0], out[1][0], atol=1e-12)
    np.testing.assert_allclose(out[0][1], out[1][1], atol=1e-12)


def test_default_stream_converges_on_ur5_fk():
    # a newcomer's stream: partial_fit from scratch in batches of 100
    robot = load_robot("ur5", n_joints=4)
    Q, P = make_forward_kinematics(robot, 5000, random_state=0)
    Qt, Pt = make_forward_kinematics(robot, 500, random_state=1)
    model = KBMForwardKinematics()
    for a in range(0, 5000, 100):
        model.partial_fit(Q[a : a + 100], P[a : a + 100])
    assert np.abs(model.predict(Qt) - Pt).max() < 1e-6


def test_nlms_steps_do_not_depend_on_the_basis():
    # NLMS runs in Fourier coordinates for every basis: same predictions
    robot = load_robot("ur5", n_joints=3)
    Q, P = make_forward_kinematics(robot, 300, random_state=0)
    Qt, _ = make_forward_kinematics(robot, 100, random_state=1)
    preds = []
    for basis in ("bezier", "fourier"):
        m = KBMForwardKinematics(basis=basis, incremental="nlms", learning_rate=0.8)
        for a in range(0, 300, 50):
            m.partial_fit(Q[a : a + 50], P[a : a + 50])
        preds.append(m.predict(Qt))
    np.testing.assert_allclose(preds[0], preds[1], atol=1e-12)
