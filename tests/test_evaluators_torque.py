"""TorqueEvaluator: equal to predict on random inputs, every setting; NLMS on its
frequency features; against the feature map (the definition)."""

import numpy as np
import pytest
from _evaluator_checks import assert_evaluator_equals as _assert_equals

from sklearn_kbm import (
    KBMInverseDynamics,
    TorqueEvaluator,
)
from sklearn_kbm.datasets import (
    load_robot,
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
