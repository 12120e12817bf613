"""DeLaNRegressor against independent truths: a numpy re-implementation of
its networks, finite differences of its kinetic energy, and a robot arm."""

import numpy as np
import pytest

pytest.importorskip("jax")

from sklearn_kbm.baselines import DeLaNRegressor  # noqa: E402
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics  # noqa: E402


def _nmse(p, y):
    return float(np.mean(np.mean((p - y) ** 2, 0) / np.var(y, 0)))


@pytest.fixture(scope="module")
def arm():
    robot = load_robot("puma560", n_joints=2, friction=True)
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    return robot, X, y


@pytest.fixture(scope="module")
def model(arm):
    _, X, y = arm
    return DeLaNRegressor(
        n_units=12, max_epochs=5, friction=True, batch_size=100, random_state=0
    ).fit(X, y)  # the tuning test's network and batch: compiled once


# --- an independent numpy model of the fitted networks ---------------------
def _mlp(p, net, x, n_layers):
    for i in range(n_layers):
        x = np.logaddexp(0.0, x @ p[f"{net}{i}_W"] + p[f"{net}{i}_b"])  # softplus
    return x @ p[f"{net}{n_layers}_W"] + p[f"{net}{n_layers}_b"]


def _np_mass(model, q):
    p, s, n = model.params_, model.scales_, model.n_joints_
    out = _mlp(p, "L", (q - s["q_mean"]) / s["q_scale"], model.n_layers)
    L = np.diag(np.logaddexp(0.0, out[:n]) + 1e-3)
    L[np.tril_indices(n, -1)] = out[n:]
    L *= np.sqrt(s["m"])[:, None]
    return L @ L.T


def _np_potential(model, q):
    p, s = model.params_, model.scales_
    return float(
        s["v"] * _mlp(p, "V", (q - s["q_mean"]) / s["q_scale"], model.n_layers)[0]
    )


def _central(f, q, h=1e-5):
    """Central differences of ``f`` at ``q`` along each coordinate."""
    out = []
    for k in range(q.size):
        e = np.zeros_like(q)
        e[k] = h
        out.append((f(q + e) - f(q - e)) / (2 * h))
    return np.array(out)


def test_inertia_matrix_is_symmetric_positive_definite(model):
    Q = np.random.default_rng(1).uniform(-4, 4, size=(50, 2))  # beyond the data
    M = model.inertia_matrix(Q)
    assert M.shape == (50, 2, 2)
    np.testing.assert_array_equal(M, np.swapaxes(M, 1, 2))
    assert np.linalg.eigvalsh(M).min() > 0
    assert model.inertia_matrix(Q[0]).shape == (2, 2)


def test_predict_is_the_euler_lagrange_equation(model):
    """predict = M qdd + C qd + g + friction, each term computed here in numpy:
    the Coriolis term from finite differences of the kinetic energy."""
    rng = np.random.default_rng(2)
    s = model.scales_
    for _ in range(5):
        q, qd, qdd = rng.uniform(-2, 2, size=(3, 2))
        M = _np_mass(model, q)
        dM = _central(lambda x: _np_mass(model, x), q)  # dM[k] = dM/dq_k
        dT = _central(lambda x, v=qd: 0.5 * v @ _np_mass(model, x) @ v, q)
        c = np.einsum("kij,k,j->i", dM, qd, qd) - dT
        g = _central(lambda x: _np_potential(model, x), q)
        coef = np.logaddexp(0.0, model.params_["friction"]) * s["f"]
        f = coef[:, 0] * qd + coef[:, 1] * np.sign(qd)
        want = M @ qdd + c + g + f
        got = model.predict(np.r_[q, qd, qdd][None])[0]
        np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-8 * abs(want).max())
        np.testing.assert_allclose(model.inertia_matrix(q), M, rtol=1e-12)
        np.testing.assert_allclose(model.coriolis(q, qd), c, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(model.gravity(q), g, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(model.friction_torque(qd), f, rtol=1e-12)
        T = model.kinetic_energy(q, qd)
        assert T == pytest.approx(0.5 * qd @ M @ qd, rel=1e-12)
        dV = model.potential_energy(q + 0.1) - model.potential_energy(q)
        assert dV == pytest.approx(
            _np_potential(model, q + 0.1) - _np_potential(model, q), rel=1e-9
        )


def test_forward_dynamics_inverts_predict(model):
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(-2, 2, size=(3, 50, 2))
    tau = model.predict(np.hstack([q, qd, qdd]))
    np.testing.assert_allclose(model.forward_dynamics(q, qd, tau), qdd, atol=1e-8)
    one = model.forward_dynamics(q[0], qd[0], tau[0])
    np.testing.assert_allclose(one, qdd[0], atol=1e-8)


def test_friction_coefficients_are_nonnegative(model):
    assert model.friction_coef_.shape == (2, 2)
    assert (model.friction_coef_ >= 0).all()
    qd = np.array([[0.5, -0.3]])
    f = model.friction_torque(qd)
    assert np.all(f * np.sign(qd) >= 0)  # friction opposes the motion
    with pytest.raises(ValueError, match="no uncertainty"):
        model.friction_torque(qd, return_std=True)


@pytest.fixture(scope="module")
def trained():
    """A short training on the 2-joint PUMA (no friction in the data)."""
    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 500, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 500, random_state=1)
    # the network and batch of the fixture ``model``: compiled once
    model = DeLaNRegressor(
        n_units=12,
        friction=True,
        batch_size=100,
        max_epochs=300,
        learning_rate=1e-2,
        random_state=0,
    ).fit(X, y)
    model.test_data = (Xt, yt)
    return model


def test_short_training_beats_a_constant_predictor(trained):
    Xt, yt = trained.test_data
    constant = _nmse(np.broadcast_to(yt.mean(0), yt.shape), yt)
    assert constant > 0.99  # 1 with the test set's own mean
    assert _nmse(trained.predict(Xt), yt) < 0.05 * constant
    assert trained.loss_curve_[-1] < 0.1 * trained.loss_curve_[0]


def test_tuning_chooses_from_the_grid_on_training_data_only(arm):
    _, X, y = arm
    # learning rate and weight decay change no compiled shape: one compilation
    grid = {"learning_rate": [1e-3, 1e-2], "weight_decay": [0.0, 1e-3]}
    kw = dict(n_units=12, friction=True, max_epochs=50, random_state=0, batch_size=100)
    tuned = DeLaNRegressor(tune=True, param_grid=grid, **kw).fit(X, y)
    assert len(tuned.cv_results_) == 4
    for key, values in grid.items():
        assert tuned.best_params_[key] in values
    best = min(tuned.cv_results_, key=lambda r: r["best_nmse"])
    assert best["params"] == tuned.best_params_
    # the final model is the plain fit of the chosen parameters on the same
    # training rows: nothing else (no test row) entered it
    plain = DeLaNRegressor(**(kw | tuned.best_params_)).fit(X, y)
    for k, v in plain.params_.items():
        np.testing.assert_array_equal(tuned.params_[k], v)
    val = tuned.validation_indices_
    assert val.size == 60 and np.unique(val).size == 60 and val.max() < len(X)
    last = DeLaNRegressor(
        tune=True, param_grid={"learning_rate": [1e-2]}, validation_split="last", **kw
    ).fit(X, y)
    np.testing.assert_array_equal(last.validation_indices_, np.arange(240, 300))
    with pytest.raises(ValueError, match="may vary only"):
        DeLaNRegressor(tune=True, param_grid={"friction": [True]}).fit(X, y)


def test_wrong_column_count_is_a_clear_error(model):
    with pytest.raises(ValueError, match=r"X has 10 columns; inverse dynamics needs"):
        DeLaNRegressor(max_epochs=1).fit(np.zeros((5, 10)), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="has shape"):
        model.inertia_matrix(np.zeros(3))
