"""RLSTorqueEvaluator: the RLS steps against closed forms (ridge, the Bayesian
posterior, the Kalman filter), its sparse map, its refusals."""

import numpy as np
import pytest

from sklearn_kbm import (
    KBMInverseDynamics,
)
from sklearn_kbm.datasets import (
    load_robot,
    make_inverse_dynamics,
)


def test_rls_evaluator_learns_the_tool_exactly():
    """RLS inside the evaluator (Lagrangian parameters behind the exact map):
    from the tool-free model, 150 noise-free samples of the arm holding a
    2.5 kg tool make it predict the tool arm's torques (Pinocchio) exactly,
    as the batch least-squares solution would."""
    robot = load_robot("puma560", n_joints=3)
    tool = load_robot("puma560", n_joints=3, payload=dict(mass=2.5, com=[0.2, 0, 0]))
    X, y = make_inverse_dynamics(robot, 400, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian").fit(X, y)
    ev = model.adaptive_predictor(rls_init=1e8)
    Xs, ys = make_inverse_dynamics(tool, 150, random_state=1)
    Xt, yt = make_inverse_dynamics(tool, 100, random_state=2)
    before = np.abs(ev.predict_rows(Xt) - yt).max() / np.abs(yt).max()
    for x, t in zip(Xs, ys):
        ev.rls_step(x[:3], x[3:6], x[6:], t)
    after = np.abs(ev.predict_rows(Xt) - yt).max() / np.abs(yt).max()
    one = np.array([ev(x[:3], x[3:6], x[6:]) for x in Xt])
    assert before > 1e-2 and after < 1e-7, (before, after)
    np.testing.assert_allclose(one, ev.predict_rows(Xt), rtol=0, atol=1e-12)


def test_rls_from_the_posterior_continues_the_bayesian_fit_exactly():
    """With P0 = beta * Sigma (inflation 1, no forgetting), RLS steps on new
    samples give the Bayesian posterior mean of all the samples at the fitted
    precisions, ``(beta Phi^T Phi + Lambda)^-1 beta Phi^T t`` (closed form)."""
    robot = load_robot("puma560", n_joints=2)
    X1, y1 = make_inverse_dynamics(robot, 150, noise=0.02, random_state=0)
    X2, y2 = make_inverse_dynamics(robot, 40, noise=0.02, random_state=1)
    model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian")
    model.fit(X1, y1)
    (post,) = model._posterior
    assert post.active.size == model.n_params_
    ev = model.adaptive_predictor(rls_init="posterior", inflation=1.0)
    for x, t in zip(X2, y2):
        ev.rls_step(x[:2], x[2:4], x[4:], t)
    X, y = np.vstack([X1, X2]), np.vstack([y1, y2])
    Phi, T = model._weighted_rows(X, y, basis="fourier")
    beta = post.noise_precision
    lam = np.asarray(model.lambda_)[model.groups_]
    expected = np.linalg.solve(
        beta * Phi.T @ Phi + np.diag(lam), beta * Phi.T @ T[:, 0]
    )
    scale = np.abs(expected).max()
    np.testing.assert_allclose(ev.theta, expected, rtol=0, atol=1e-8 * scale)
    # the evaluator's coefficients follow theta
    np.testing.assert_allclose(
        ev.predict_rows(X2),
        np.einsum("mnp,p->mn", _rows(ev, X2), expected),
        rtol=0,
        atol=1e-8 * np.abs(y2).max(),
    )


def _rows(ev, X):
    n = ev.n_joints
    return np.stack([ev.regressor(x[:n], x[n : 2 * n], x[2 * n :]).copy() for x in X])


def test_adaptive_predictor_rejects_bad_settings(monkeypatch):
    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 120, random_state=0)
    ridge = KBMInverseDynamics(structure="lagrangian").fit(X, y)
    with pytest.raises(ValueError, match="estimation='bayesian'"):
        ridge.adaptive_predictor(rls_init="posterior")
    with pytest.raises(ValueError, match="rls_init must be"):
        ridge.adaptive_predictor(rls_init="big")
    with pytest.raises(ValueError, match="rls_init must be > 0"):
        ridge.adaptive_predictor(rls_init=0.0)
    with pytest.raises(ValueError, match="forgetting_factor"):
        ridge.adaptive_predictor(forgetting_factor=1.5)
    # "auto" on a model without a posterior: P = I
    assert np.array_equal(
        np.diag(ridge.adaptive_predictor().P), np.ones(ridge.n_params_)
    )
    # a model too large for RLS's dense P is refused, saying why
    from sklearn_kbm._estimation import incremental

    monkeypatch.setattr(incremental, "RLS_MAX_PARAMS", ridge.n_params_ - 1)
    with pytest.raises(ValueError, match="matrix P .*nlms_step"):
        ridge.adaptive_predictor()


def test_rls_map_built_in_chunks(monkeypatch):
    """The sparse map from the Lagrangian parameters to the folded
    coefficients is built a chunk of columns at a time: any chunk size gives
    the same map, and the map gives the Lagrangian regressor (the
    definition) at random samples."""
    import sklearn_kbm.evaluators._rls as adaptive
    from sklearn_kbm._lagrangian import lagrangian_regressor

    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian", friction=True).fit(X, y)
    one = model.adaptive_predictor()
    monkeypatch.setattr(adaptive, "_CHUNK_ENTRIES", 1000)  # a few columns each
    many = model.adaptive_predictor()
    assert (one._S != many._S).nnz == 0
    n, center = 3, model.center_
    for x in np.random.default_rng(3).uniform(-3, 3, (5, 9)):
        Y = lagrangian_regressor(
            x[None, :n],
            x[None, n : 2 * n],
            x[None, 2 * n :],
            model.layout_,
            basis="fourier",
            gamma=0.5,
            center=center,
            terms=model.terms_,
        )[0]
        np.testing.assert_allclose(
            many.regressor(x[:n], x[n : 2 * n], x[2 * n :]), Y, rtol=0, atol=1e-12
        )


def test_rls_with_drift_is_the_kalman_filter():
    """``drift=q``: the textbook Kalman filter of a random-walk parameter
    (process covariance q P0, unit measurement noise on the weighted rows),
    written out here with dense numpy, gives the same parameters and P."""
    robot = load_robot("puma560", n_joints=2)
    X1, y1 = make_inverse_dynamics(robot, 150, noise=0.02, random_state=0)
    X2, y2 = make_inverse_dynamics(robot, 25, noise=0.02, random_state=1)
    model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian")
    model.fit(X1, y1)
    ev = model.adaptive_predictor(rls_init="posterior", drift=0.05)
    theta, P = ev.theta.copy(), ev.P.copy()
    P0, w = P.copy(), model.output_weights_
    for x, t in zip(X2, y2):
        H = _rows(ev, x[None])[0] * w[:, None]
        ev.rls_step(x[:2], x[2:4], x[4:], t)
        S = H @ P @ H.T + np.eye(2)
        K = P @ H.T @ np.linalg.inv(S)
        theta = theta + K @ (t * w - H @ theta)
        P = P - K @ H @ P + 0.05 * P0
    np.testing.assert_allclose(ev.theta, theta, rtol=0, atol=1e-9 * np.abs(theta).max())
    np.testing.assert_allclose(
        np.triu(ev.P), np.triu(P), rtol=0, atol=1e-9 * np.abs(P).max()
    )
    with pytest.raises(ValueError, match="drift"):
        model.adaptive_predictor(drift=-1.0)
