"""Control-rate evaluators: equal to predict on random inputs, every setting."""

import numpy as np
import pytest

from sklearn_kbm import (
    KBMForwardKinematics,
    KBMInverseDynamics,
    PositionEvaluator,
    TorqueEvaluator,
)
from sklearn_kbm.datasets import (
    load_robot,
    make_forward_kinematics,
    make_inverse_dynamics,
)


@pytest.fixture(scope="module")
def data():
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 800, random_state=0)
    rng = np.random.default_rng(5)
    # random inputs, also outside the training ranges, and qd = 0 (Coulomb sign)
    Xt = np.hstack([rng.uniform(-4, 4, (60, 3)), rng.uniform(-3, 3, (60, 6))])
    Xt[:5, 3:6] = 0.0
    return X, y, Xt


def _assert_equals(ev, X, ref, n):
    """The evaluator, one sample at a time and by predict_rows, equals ``ref``
    to 1e-12 of its largest torque."""
    atol = 1e-12 * np.abs(ref).max()
    one = np.array([ev(x[:n], x[n : 2 * n], x[2 * n :]) for x in X])
    np.testing.assert_allclose(one, ref, rtol=0, atol=atol)
    np.testing.assert_allclose(ev.predict_rows(X), ref, rtol=0, atol=atol)


SETTINGS = [
    dict(structure=s, basis=b, friction=f)
    for s in ("paper", "lagrangian")
    for b in ("bezier", "fourier")
    for f in (False, True, "viscous")
]


@pytest.mark.parametrize("kw", SETTINGS, ids=lambda kw: "-".join(map(str, kw.values())))
def test_torque_evaluator_equals_predict(data, kw):
    X, y, Xt = data
    model = KBMInverseDynamics(gamma=0.6, center=0.2, **kw).fit(X, y)
    ev = model.fast_predictor()
    assert isinstance(ev, TorqueEvaluator)
    _assert_equals(ev, Xt, model.predict(Xt), 3)


@pytest.mark.parametrize("structure", ["paper", "lagrangian"])
def test_torque_evaluator_of_a_sparse_and_a_partial_model(data, structure):
    X, y, Xt = data
    model = KBMInverseDynamics(
        structure=structure, terms=("inertia", "gravity"), estimation="sparse"
    ).fit(X[:300], y[:300])
    ev = model.fast_predictor()
    ref = model.predict(Xt)
    one = np.array([ev(x[:3], x[3:6], x[6:]) for x in Xt])
    np.testing.assert_allclose(one, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_torque_evaluator_is_a_snapshot_and_rejects_wrong_coefficients(data):
    X, y, Xt = data
    model = KBMInverseDynamics(basis="fourier").fit(X, y)
    ev = model.fast_predictor()
    before = ev(Xt[0, :3], Xt[0, 3:6], Xt[0, 6:]).copy()
    model.partial_fit(X[:5], y[:5] + 1.0)
    np.testing.assert_array_equal(ev(Xt[0, :3], Xt[0, 3:6], Xt[0, 6:]), before)
    with pytest.raises(ValueError, match="columns"):
        TorqueEvaluator._from_arrays(
            np.zeros((3, 10)), n_joints=3, terms=("gravity",), center=0.0
        )


def test_torque_evaluator_against_the_robot():
    robot = load_robot("ur5", n_joints=4)
    X, y = make_inverse_dynamics(robot, 400, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 50, q_range=np.pi, random_state=1)
    ev = KBMInverseDynamics(structure="lagrangian").fit(X, y).fast_predictor()
    one = np.array([ev(x[:4], x[4:8], x[8:]) for x in Xt])
    np.testing.assert_allclose(one, yt, atol=1e-8 * np.abs(yt).max())


@pytest.mark.parametrize("basis", ["bezier", "fourier"])
def test_position_evaluator_equals_predict_and_jacobian(basis):
    robot = load_robot("ur5", n_joints=4)
    Q, P = make_forward_kinematics(robot, 200, random_state=0)
    model = KBMForwardKinematics(basis=basis, gamma=0.7, center=-0.3).fit(Q, P)
    ev = model.fast_predictor()
    assert isinstance(ev, PositionEvaluator)
    Qt = np.random.default_rng(1).uniform(-4, 4, (40, 4))
    np.testing.assert_allclose(
        np.array([ev(q) for q in Qt]), model.predict(Qt), atol=1e-12
    )
    np.testing.assert_allclose(
        np.array([ev.jacobian(q) for q in Qt]), model.jacobian(Qt), atol=1e-11
    )
    # and against Pinocchio's frame Jacobian
    np.testing.assert_allclose(
        ev.jacobian(Qt[0]), robot.frame_jacobian(Qt[:1])[0, :3], atol=1e-8
    )


@pytest.mark.parametrize("degree", [2, 4])
@pytest.mark.parametrize("n_joints", [1, 2, 3, 5, 6])
def test_position_evaluator_every_joint_count(n_joints, degree):
    """Random coefficients of the tensor-product Fourier basis: the
    evaluator (frequency basis) and its Jacobian against the definition."""
    if degree == 4 and n_joints == 6:
        pytest.skip("5**6 columns: covered by 5 joints")
    rng = np.random.default_rng(n_joints + degree)
    center = rng.uniform(-1, 1, n_joints)
    coef = rng.normal(size=(3, (degree + 1) ** n_joints))
    ev = PositionEvaluator._from_arrays(coef, center=center)
    assert ev.degree == degree
    Q = rng.uniform(-4, 4, (20, n_joints))

    def factors(t):  # [1, cos, sin(, cos 2, sin 2)] and their derivatives
        f = [1.0, np.cos(t), np.sin(t), np.cos(2 * t), np.sin(2 * t)]
        df = [0.0, -np.sin(t), np.cos(t), -2 * np.sin(2 * t), 2 * np.cos(2 * t)]
        return np.array(f[: degree + 1]), np.array(df[: degree + 1])

    for q in Q:
        fs = [factors(t) for t in q - center]
        b = np.ones(1)
        for f, _ in fs:
            b = np.kron(b, f)
        J = np.empty((3, n_joints))
        for j in range(n_joints):
            db = np.ones(1)
            for i, (f, df) in enumerate(fs):
                db = np.kron(db, df if i == j else f)
            J[:, j] = coef @ db
        np.testing.assert_allclose(ev(q), coef @ b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ev.jacobian(q), J, rtol=0, atol=1e-11)
    rows = np.array([ev(q) for q in Q])
    np.testing.assert_allclose(ev.predict_rows(Q), rows, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="columns"):
        PositionEvaluator._from_arrays(np.zeros((3, 10)), center=np.zeros(2))


def test_position_evaluator_of_a_degree_4_model():
    robot = load_robot("ur5", n_joints=3)
    Q, P = make_forward_kinematics(robot, 300, random_state=0)
    model = KBMForwardKinematics(degree=4, gamma=0.6).fit(Q, P)
    ev = model.fast_predictor()
    Qt = np.random.default_rng(2).uniform(-4, 4, (30, 3))
    np.testing.assert_allclose(
        np.array([ev(q) for q in Qt]), model.predict(Qt), rtol=0, atol=1e-11
    )
    np.testing.assert_allclose(
        np.array([ev.jacobian(q) for q in Qt]), model.jacobian(Qt), atol=1e-10
    )


def _feature_kernel(x, X, n, terms):
    """``phi(x) . phi(X_r)`` of the evaluator's features in closed form.

    Over the frequency basis (every ``cos(k . theta)``, ``sin(k . theta)``,
    one per pair ``+-k``), ``sum_k cos(k . d)`` is ``(prod_j D(d_j) + 1) / 2``
    with ``D`` the Dirichlet kernel ``1 + 2 cos d + 2 cos 2d`` (degree 4) or
    ``1 + 2 cos d`` (degree 2): the angles enter only as differences."""
    q, qd, qdd = x[:n], x[n : 2 * n], x[2 * n :]
    Q, QD, QDD = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
    d = Q - q
    k4 = (np.prod(1 + 2 * np.cos(d[:, 1:]) + 2 * np.cos(2 * d[:, 1:]), 1) + 1) / 2
    k2 = (np.prod(1 + 2 * np.cos(d[:, 1:]), 1) + 1) / 2
    out = np.zeros(len(X))
    if "inertia" in terms:
        out += (QDD @ qdd) * k4
    if "coriolis" in terms:
        j, k = np.triu_indices(n)
        out += (QD[:, j] * QD[:, k]) @ (qd[j] * qd[k]) * k4
    if "gravity" in terms:
        out += (1 + np.cos(d[:, 0])) * k2
    if "viscous" in terms:
        out += QD @ qd
    if "coulomb" in terms:
        # the Coulomb features [qd > 0], [qd < 0] as sign(qd), sign(qd)**2
        out += np.sign(QD) @ np.sign(qd) + np.sign(QD) ** 2 @ np.sign(qd) ** 2
    return out


@pytest.mark.parametrize("friction", [False, True])
def test_nlms_step_is_nlms_on_the_frequency_features(data, friction):
    """Each step adds ``mu e k(x, .) / (eps + k(x, x))`` to the torque
    function (``k``: the features' kernel, in closed form): NLMS on the
    evaluator's frequency features, prediction and update."""
    X, y, Xt = data
    model = KBMInverseDynamics(friction=friction, center=0.3).fit(X, y)
    ev = model.fast_predictor()
    n, terms, mu, eps = 3, model.terms_, 0.7, 1e-8
    rng = np.random.default_rng(0)
    f0 = model.predict(Xt)
    steps, alphas = Xt[:12], []
    for s, x in enumerate(steps):
        tau = y[s] + rng.normal(size=3)
        now = model.predict(x[None])[0] + sum(
            a * _feature_kernel(steps[t], x[None], n, terms)[0]
            for t, a in enumerate(alphas)
        )
        pred = ev.nlms_step(x[:3], x[3:6], x[6:], tau, learning_rate=mu)
        np.testing.assert_allclose(pred, now, rtol=0, atol=1e-10 * np.abs(now).max())
        alphas.append(mu * (tau - now) / (eps + _feature_kernel(x, x[None], n, terms)))
    expected = f0 + sum(
        np.outer(_feature_kernel(steps[t], Xt, n, terms), a)
        for t, a in enumerate(alphas)
    )
    np.testing.assert_allclose(
        ev.predict_rows(Xt), expected, rtol=0, atol=1e-9 * np.abs(expected).max()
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


@pytest.mark.parametrize("n", [2, 4, 6])
def test_lagrangian_to_paper_equals_the_regressor(n):
    """The exact index-arithmetic map of the Lagrangian parameters onto the
    paper's columns, against the Lagrangian regressor itself (random
    parameters with friction, random inputs); and the evaluator, which skips
    the structural zeros, against the dense product."""
    from sklearn_kbm import InverseDynamicsFeatures
    from sklearn_kbm._lagrangian import LagrangianLayout, lagrangian_regressor
    from sklearn_kbm._paper_map import lagrangian_to_paper

    rng = np.random.default_rng(n)
    terms = ("inertia", "coriolis", "gravity", "viscous", "coulomb")
    layout = LagrangianLayout(n, friction=("viscous", "coulomb"))
    theta = rng.standard_normal(layout.n_params)
    X = np.hstack([rng.uniform(-4, 4, (40, n)), rng.uniform(-2, 2, (40, 2 * n))])
    X[:4, n : 2 * n] = 0.0
    q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
    center = rng.uniform(-1, 1, n)
    Y = lagrangian_regressor(
        q, qd, qdd, layout, basis="fourier", gamma=0.5, center=center, terms=terms
    )
    ref = Y @ theta
    W = lagrangian_to_paper(theta, layout, terms)
    B = InverseDynamicsFeatures(basis="fourier", terms=terms, center=center).fit(X)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(B.transform(X) @ W.T, ref, rtol=0, atol=1e-12 * scale)
    ev = TorqueEvaluator._from_arrays(W, n_joints=n, terms=terms, center=center)
    assert (ev._groups is not None) == (n == 6)  # 6 joints: zeros worth skipping
    _assert_equals(ev, X, ref, n)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6])
@pytest.mark.parametrize("terms", [("inertia", "gravity"), "all"])
def test_dense_torque_evaluator_equals_the_features(n, terms):
    """Random paper-structure coefficients: the evaluator's one-sample path
    and predict_rows against the feature map InverseDynamicsFeatures (the
    definition)."""
    from sklearn_kbm import InverseDynamicsFeatures

    if terms == "all":
        terms = ("inertia", "coriolis", "gravity", "viscous", "coulomb")
    rng = np.random.default_rng(10 + n)
    X = np.hstack([rng.uniform(-4, 4, (15, n)), rng.uniform(-2, 2, (15, 2 * n))])
    X[:3, n : 2 * n] = 0.0  # Coulomb: qd = 0 gives neither sign
    center = rng.uniform(-1, 1, n)
    B = InverseDynamicsFeatures(basis="fourier", terms=terms, center=center).fit(X)
    W = rng.standard_normal((n, B.n_output_features_))
    ref = B.transform(X) @ W.T
    ev = TorqueEvaluator._from_arrays(W, n_joints=n, terms=terms, center=center)
    _assert_equals(ev, X, ref, n)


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


LAGRANGIAN_TERMS = [
    ("inertia", "coriolis", "gravity", "viscous", "coulomb"),
    ("inertia", "gravity"),
    ("coriolis",),
    ("gravity", "viscous"),
]


@pytest.mark.parametrize("n", [3, 4, 5, 6])
@pytest.mark.parametrize("terms", LAGRANGIAN_TERMS, ids=lambda t: "+".join(t))
def test_lagrangian_evaluator_equals_the_regressor(n, terms):
    """The direct evaluator (M and its gradient from the two halves of the
    basis) against the Lagrangian regressor, the definition: random
    parameters with friction, random inputs (qd = 0 included)."""
    from sklearn_kbm import LagrangianTorqueEvaluator
    from sklearn_kbm._lagrangian import LagrangianLayout, lagrangian_regressor

    rng = np.random.default_rng(20 + n)
    layout = LagrangianLayout(n, friction=("viscous", "coulomb"))
    theta = rng.standard_normal(layout.n_params)
    X = np.hstack([rng.uniform(-4, 4, (25, n)), rng.uniform(-2, 2, (25, 2 * n))])
    X[:3, n : 2 * n] = 0.0
    center = rng.uniform(-1, 1, n)
    q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
    Y = lagrangian_regressor(
        q, qd, qdd, layout, basis="fourier", gamma=0.5, center=center, terms=terms
    )
    ref = Y @ theta
    ev = LagrangianTorqueEvaluator._from_arrays(
        theta, layout=layout, terms=terms, center=center
    )
    _assert_equals(ev, X, ref, n)


def test_fast_predictor_forms():
    """5 joints: "auto" gives the direct Lagrangian evaluator, equal to
    predict and to the folded paper-structure evaluator; the forms that do
    not apply are refused."""
    from sklearn_kbm import LagrangianTorqueEvaluator

    robot = load_robot("ur5", n_joints=5)
    X, y = make_inverse_dynamics(robot, 800, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian", basis="fourier", center=0.2)
    model.fit(X, y)
    rng = np.random.default_rng(1)
    Xt = np.hstack([rng.uniform(-4, 4, (30, 5)), rng.uniform(-3, 3, (30, 10))])
    ev, folded = model.fast_predictor(), model.fast_predictor(form="paper")
    assert isinstance(ev, LagrangianTorqueEvaluator)
    assert isinstance(folded, TorqueEvaluator)
    for e in (ev, folded):
        _assert_equals(e, Xt, model.predict(Xt), 5)
    with pytest.raises(ValueError, match="form must be"):
        model.fast_predictor(form="dense")
    paper = KBMInverseDynamics().fit(X[:, [0, 1, 5, 6, 10, 11]][:200], y[:200, :2])
    with pytest.raises(ValueError, match="structure='lagrangian'"):
        paper.fast_predictor(form="lagrangian")


def test_evaluators_survive_pickle_and_deepcopy():
    """Their buffers are views of one another: a pickled or deep-copied
    evaluator is rebuilt from its arguments and what it adapted, so it
    predicts, and goes on adapting, exactly as the original."""
    import copy
    import pickle

    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 400, random_state=0)
    Xt = X[:6]

    def torques(ev):
        return np.array([ev(x[:3], x[3:6], x[6:]) for x in Xt])

    paper = KBMInverseDynamics(friction=True).fit(X, y)
    lag = KBMInverseDynamics(structure="lagrangian", friction=True).fit(X, y)
    evaluators = [
        (paper.fast_predictor(), "nlms_step"),
        (lag.fast_predictor(), "nlms_step"),
        (lag.fast_predictor(form="lagrangian"), None),
        (lag.adaptive_predictor(), "rls_step"),
        (lag.adaptive_predictor(drift=0.05), "rls_step"),
    ]
    for ev, step in evaluators:
        if step is not None:  # adapt first: the copies must carry it
            for i in range(3):
                getattr(ev, step)(X[i, :3], X[i, 3:6], X[i, 6:], y[i] + 1.0)
        clones = [pickle.loads(pickle.dumps(ev)), copy.deepcopy(ev)]
        for clone in clones:
            np.testing.assert_array_equal(torques(clone), torques(ev))
        if step is not None:  # one more step on the original and on each copy
            x, tau = X[10], y[10] - 2.0
            expected = getattr(ev, step)(x[:3], x[3:6], x[6:], tau)
            for clone in clones:
                got = getattr(clone, step)(x[:3], x[3:6], x[6:], tau)
                np.testing.assert_array_equal(got, expected)
                np.testing.assert_array_equal(torques(clone), torques(ev))
    Q, P = make_forward_kinematics(load_robot("ur5", n_joints=3), 100, random_state=0)
    fk = KBMForwardKinematics().fit(Q, P).fast_predictor()
    clone = pickle.loads(pickle.dumps(fk))
    np.testing.assert_array_equal(clone(Q[1]), fk(Q[1]))
    np.testing.assert_array_equal(clone.jacobian(Q[1]), fk.jacobian(Q[1]))


@pytest.mark.parametrize("method", ["cos", "complex"])
@pytest.mark.parametrize(
    "n, max_freq, first", [(1, 2, 1), (3, 1, 0), (4, 2, 1), (5, 1, 0), (4, 1, 1)]
)
def test_frequency_basis_by_definition(monkeypatch, method, n, max_freq, first):
    """The evaluators' basis against its definition, ``cos(k . theta)`` and
    ``sin(k . theta)`` of the listed frequencies, by both ways of computing it;
    the map from tensor-product coefficients against the tensor product; and
    the prefix property (the functions of the last t joints come first)."""
    import sklearn_kbm.evaluators._frequency as frequency
    from sklearn_kbm._basis import joint_factors, tensor_from_factors

    monkeypatch.setattr(frequency, "_COMPLEX_FROM", 0 if method == "complex" else 10**9)
    rng = np.random.default_rng(n + 10 * max_freq + first)
    center = rng.uniform(-1, 1, n)
    fb = frequency.FrequencyBasis(center, max_freq=max_freq, first=first)
    assert fb._complex == (method == "complex" and n - first > 0)
    m = n - first
    assert fb.size == (2 * max_freq + 1) ** m + 1
    C = rng.standard_normal((2, (2 * max_freq + 1) ** m))
    Cf = fb.from_product(C)
    for q in rng.uniform(-4, 4, (6, n)):
        th = (q - center)[first:]
        pairs = [[np.cos(k @ th), np.sin(k @ th)] for k in fb.reps]
        np.testing.assert_allclose(fb(q), np.ravel(pairs), rtol=0, atol=1e-14)
        if first:
            t0 = q[0] - center[0]
            np.testing.assert_allclose(fb.head, [np.cos(t0), np.sin(t0)], atol=1e-15)
        V, _ = joint_factors(th[None], degree=2 * max_freq, gamma=0.5, basis="fourier")
        b = tensor_from_factors(V)[0] if m else np.ones(1)
        np.testing.assert_allclose(Cf @ fb(q), C @ b, rtol=0, atol=1e-12)
    for t in range(m + 1):  # the prefix of the last t joints
        reps = fb.reps[: fb.prefix(t) // 2]
        assert np.all(reps[:, : m - t] == 0)
        assert len(reps) == ((2 * max_freq + 1) ** t + 1) // 2
