"""The Bayesian and sparse estimation modes, against closed forms, scikit-learn's
own estimators and the robots' true dynamics."""

import warnings

import numpy as np
import pytest
from sklearn.linear_model import BayesianRidge, Ridge

from sklearn_kbm import BezierFeatures, KBMForwardKinematics, KBMInverseDynamics
from sklearn_kbm._estimation.evidence import evidence_maximisation
from sklearn_kbm._estimation.matching_pursuit import omp_information_criterion
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions


def _nmse(pred, y):
    return float(np.mean(np.mean((pred - y) ** 2, axis=0) / np.var(y, axis=0)))


def _rel(pred, y):
    return float(np.abs(pred - y).max() / np.abs(y).max())


# ------------------------------------------------------------ Bayesian, closed forms
def test_posterior_mean_is_ridge_at_fixed_precisions(rng):
    X = rng.normal(size=(80, 12))
    y = X @ rng.normal(size=12) + 0.1 * rng.normal(size=80)
    beta, lam = 2.0, 6.0  # ridge penalty lam / beta = 3
    res = evidence_maximisation(
        X.T @ X,
        X.T @ y,
        y @ y,
        80,
        np.zeros(12, int),
        max_iter=1,
        beta_init=beta,
        lambda_init=lam,
    )
    ref = Ridge(alpha=lam / beta, fit_intercept=False).fit(X, y).coef_
    assert np.abs(res.coef - ref).max() < 1e-12


@pytest.mark.parametrize("n_rows", [20, 200])  # dual (Woodbury) and primal forms
def test_posterior_covariance_is_the_inverse_precision(rng, n_rows):
    X = rng.normal(size=(n_rows, 60))
    y = X @ rng.normal(size=60) + 0.1 * rng.normal(size=n_rows)
    groups = np.arange(60) % 3
    res = evidence_maximisation(
        X.T @ X, X.T @ y, y @ y, n_rows, groups, max_iter=5, design=(X, y)
    )
    post = res.posterior
    lam = res.group_precision[groups]
    expected = np.linalg.inv(res.noise_precision * X.T @ X + np.diag(lam))
    assert post.active.size == 60
    np.testing.assert_allclose(
        post.covariance(), expected, rtol=0, atol=1e-9 * np.abs(expected).max()
    )
    phi = rng.normal(size=(5, 60))
    np.testing.assert_allclose(
        post.parameter_variance(phi),
        np.einsum("mi,ij,mj->m", phi, expected, phi),
        rtol=1e-8,
    )


def test_one_group_matches_bayesian_ridge():
    rng = np.random.default_rng(3)
    Q = rng.uniform(-np.pi, np.pi, size=(150, 2))
    y = np.cos(Q[:, 0]) + 0.5 * np.sin(Q[:, 0] + Q[:, 1]) + 0.05 * rng.normal(size=150)
    model = KBMForwardKinematics(
        basis="fourier", estimation="bayesian", prior_groups="single", tol=1e-14
    )
    model.fit(Q, y)
    Phi = BezierFeatures(basis="fourier").fit_transform(Q)
    br = BayesianRidge(
        fit_intercept=False,
        alpha_1=0,
        alpha_2=0,
        lambda_1=0,
        lambda_2=0,
        tol=1e-14,
        max_iter=5000,
    ).fit(Phi, y)
    assert abs(model.alpha_ - br.alpha_) < 1e-6 * br.alpha_
    assert abs(model.lambda_[0] - br.lambda_) < 1e-6 * br.lambda_
    Qt = rng.uniform(-np.pi, np.pi, size=(50, 2))
    mean, std = model.predict(Qt, return_std=True)
    ref_mean, ref_std = br.predict(
        BezierFeatures(basis="fourier").fit_transform(Qt), return_std=True
    )
    assert np.abs(mean - ref_mean).max() < 1e-6 * np.abs(ref_mean).max()
    assert np.abs(std - ref_std).max() < 1e-6 * ref_std.max()


def test_intervals_are_calibrated_on_linear_data():
    """Data in the model's span with known noise: 95 % intervals cover 93-97 %."""
    rng = np.random.default_rng(0)
    G = rng.normal(size=27) * 0.5 ** rng.integers(0, 4, size=27)
    sigma = 0.2

    def sample(m):
        Q = rng.uniform(-np.pi, np.pi, size=(m, 3))
        f = BezierFeatures(basis="fourier").fit_transform(Q) @ G
        return Q, f + sigma * rng.normal(size=m)

    model = KBMForwardKinematics(estimation="bayesian").fit(*sample(300))
    Qt, yt = sample(6000)
    mean, std = model.predict(Qt, return_std=True)
    coverage = np.mean(np.abs(yt - mean) <= 1.959964 * std)
    assert 0.93 <= coverage <= 0.97
    assert abs(1 / np.sqrt(model.alpha_) - sigma) < 0.1 * sigma


# ------------------------------------------------------- Bayesian, on robot data
@pytest.fixture(scope="module")
def noisy_puma():
    robot = load_robot("puma560", n_joints=4)
    train, test = paper_regions(4)
    X, y = make_inverse_dynamics(robot, 1000, q_range=train, noise=0.05, random_state=0)
    Xi, yi = make_inverse_dynamics(robot, 1000, q_range=train, random_state=1)
    Xe, ye = make_inverse_dynamics(robot, 1000, q_range=test, random_state=2)
    sigma = 0.05 * (y.max(axis=0) - y.min(axis=0))
    return robot, X, y, (Xi, yi), (Xe, ye), sigma


def test_group_priors_beat_ridge_under_noise(noisy_puma):
    _, X, y, (Xi, yi), (Xe, ye), sigma = noisy_puma
    bayes = KBMInverseDynamics(structure="lagrangian", estimation="bayesian").fit(X, y)
    ridge = KBMInverseDynamics(structure="lagrangian", basis="fourier", alpha="auto")
    ridge.fit(X, y)
    assert _nmse(bayes.predict(Xe), ye) < 0.1 * _nmse(ridge.predict(Xe), ye)
    assert _nmse(bayes.predict(Xi), yi) < _nmse(ridge.predict(Xi), yi)
    # every joint below the noise in extrapolation
    rmse = np.sqrt(np.mean((bayes.predict(Xe) - ye) ** 2, axis=0))
    assert np.all(rmse < sigma)
    # the physics groups carry it: one precision per block only is far worse
    block = KBMInverseDynamics(
        structure="lagrangian", estimation="bayesian", prior_groups="block"
    ).fit(X, y)
    assert _nmse(bayes.predict(Xe), ye) < 0.2 * _nmse(block.predict(Xe), ye)


def test_std_covers_noisy_torques_and_grows_outside(noisy_puma):
    robot, X, y, (Xi, _), (Xe, _), sigma = noisy_puma
    model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian").fit(X, y)
    rng = np.random.default_rng(5)
    yi = robot.inverse_dynamics(Xi) + rng.normal(size=(len(Xi), 4)) * sigma
    mean, std = model.predict(Xi, return_std=True)
    coverage = np.mean(np.abs(yi - mean) <= 1.96 * std, axis=0)
    assert np.all((coverage >= 0.88) & (coverage <= 0.99))
    _, std_e = model.predict(Xe, return_std=True)
    assert np.all(np.mean(std_e, axis=0) > np.mean(std, axis=0))
    # components: gravity's std is the parameter part only, below the torque std
    g, g_std = model.gravity(Xi[:, :4], return_std=True)
    assert np.all(g_std < std)
    assert np.allclose(g, model.gravity(Xi[:, :4]))


# the paper structure's case takes 16 s: with -m slow
@pytest.mark.parametrize(
    "structure, n_samples",
    [("lagrangian", 300), pytest.param("paper", 2500, marks=pytest.mark.slow)],
)
def test_bayesian_is_exact_without_noise(structure, n_samples):
    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(robot, n_samples, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=1)
    model = KBMInverseDynamics(structure=structure, estimation="bayesian").fit(X, y)
    assert _nmse(model.predict(Xt), yt) < 1e-20


def test_bases_agree_and_fit_batches_equals_fit(noisy_puma):
    _, X, y, (Xi, _), _, _ = noisy_puma
    kw = dict(structure="lagrangian", estimation="bayesian", friction=True)
    a = KBMInverseDynamics(basis="bezier", gamma=0.7, **kw).fit(X, y)
    b = KBMInverseDynamics(basis="fourier", **kw).fit(X, y)
    c = KBMInverseDynamics(basis="bezier", output_weights=b.output_weights_, **kw)
    c.fit_batches((X[i : i + 300], y[i : i + 300]) for i in range(0, 1000, 300))
    ref = b.predict(Xi)
    scale = np.abs(ref).max()
    assert np.abs(a.predict(Xi) - ref).max() < 1e-9 * scale
    assert np.abs(c.predict(Xi) - ref).max() < 1e-9 * scale
    assert np.allclose(a.predict(Xi, return_std=True)[1], b.predict(Xi, True)[1])


# ------------------------------------------------------------------------ sparse
@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_sparse_lagrangian_exact_from_100_samples(name):
    robot = load_robot(name, n_joints=4)
    X, y = make_inverse_dynamics(robot, 100, random_state=0)  # dense needs 167
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=1)
    model = KBMInverseDynamics(structure="lagrangian", estimation="sparse").fit(X, y)
    assert _rel(model.predict(Xt), yt) < 1e-9
    assert model.n_nonzero_coefs_ < 100


def test_sparse_paper_structure_exact_from_1000_samples():
    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(robot, 1000, random_state=0)  # dense needs 1831
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=1)
    model = KBMInverseDynamics(estimation="sparse").fit(X, y)
    assert _rel(model.predict(Xt), yt) < 1e-9
    assert model.support_.shape == (4, 1831)
    assert np.all(model.n_nonzero_coefs_ == model.support_.sum(axis=1))


def test_omp_recovers_a_sparse_vector_and_bic_stops(rng):
    X = rng.normal(size=(60, 200))
    w = np.zeros(200)
    w[[3, 50, 120, 199]] = [2.0, -1.0, 0.5, 3.0]
    y = X @ w
    res = omp_information_criterion(X.T @ X, X.T @ y, y @ y, 60)
    assert set(np.flatnonzero(res.support)) == {3, 50, 120, 199}
    assert np.abs(res.coef - w).max() < 1e-12
    assert np.argmin(res.scores) == 4


def test_sparse_beats_ridge_under_noise(noisy_puma):
    _, X, y, (Xi, yi), (Xe, ye), _ = noisy_puma
    sparse = KBMInverseDynamics(structure="lagrangian", estimation="sparse").fit(X, y)
    ridge = KBMInverseDynamics(structure="lagrangian", basis="fourier", alpha="auto")
    ridge.fit(X, y)
    assert _nmse(sparse.predict(Xe), ye) < 0.1 * _nmse(ridge.predict(Xe), ye)


# --------------------------------------------------------------------- bad input
def test_bad_input_to_the_modes():
    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 40, random_state=0)
    ridge = KBMInverseDynamics().fit(X, y)
    with pytest.raises(ValueError, match="estimation='bayesian'"):
        ridge.predict(X, return_std=True)
    with pytest.raises(ValueError, match="estimation='bayesian'"):
        ridge.gravity(X[:, :2], return_std=True)
    bayes = KBMInverseDynamics(estimation="bayesian").fit(X, y)
    bayes.partial_fit(X[:5], y[:5])
    with pytest.raises(ValueError, match="partial_fit"):
        bayes.predict(X, return_std=True)
    with pytest.raises(ValueError, match="one non-negative integer label"):
        KBMInverseDynamics(estimation="bayesian", prior_groups=[0, 1, 2]).fit(X, y)
    with pytest.raises(ValueError, match="prior_groups"):
        KBMInverseDynamics(estimation="bayesian", prior_groups="colour").fit(X, y)
    with pytest.raises(ValueError, match="max_terms=41 exceeds the 40 equations"):
        KBMInverseDynamics(estimation="sparse", max_terms=41).fit(X, y)
    with pytest.raises(ValueError, match="max_terms=81 exceeds the 80 equations"):
        KBMInverseDynamics(
            structure="lagrangian", estimation="sparse", max_terms=81
        ).fit(X, y)


def test_unexcited_joint_is_named():
    robot = load_robot("puma560", n_joints=3)
    X, _ = make_inverse_dynamics(robot, 200, random_state=0)
    X[:, 2] = 0.4  # joint 2 never moves
    y = robot.inverse_dynamics(X)
    for estimation in ("ridge", "bayesian", "sparse"):
        with pytest.warns(UserWarning, match="joint 2 never moves") as rec:
            KBMInverseDynamics(structure="lagrangian", estimation=estimation).fit(X, y)
        assert rec[0].filename == __file__
    X[:, 3:6] = 0.0
    with pytest.warns(UserWarning, match="qd0, qd1, qd2 always 0"):
        KBMInverseDynamics(structure="lagrangian").fit(X, robot.inverse_dynamics(X))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        X, y = make_inverse_dynamics(robot, 200, random_state=0)
        KBMInverseDynamics(structure="lagrangian").fit(X, y)


# ------------------------------------------------------- wide designs (6 joints)
def test_gcv_without_eigendecomposition_matches_eigh(noisy_puma, monkeypatch):
    """Beyond EIGH_MAX parameters GCV runs on Cholesky factors (Hutchinson
    traces); forced on a 666-parameter model it picks the alpha of the exact
    eigendecomposition GCV to within one grid step, and predicts alike."""
    import sklearn_kbm._estimation._linalg as solvers

    _, X, y, _, (Xe, ye), _ = noisy_puma
    kw = dict(structure="lagrangian", basis="fourier", alpha="auto", solver="normal")
    ref = KBMInverseDynamics(**kw).fit(X, y)
    monkeypatch.setattr(solvers, "EIGH_MAX", 100)
    wide = KBMInverseDynamics(**kw).fit(X, y)
    assert 0.5 < wide.alpha_ / ref.alpha_ < 2.0
    assert 0.7 < _nmse(wide.predict(Xe), ye) / _nmse(ref.predict(Xe), ye) < 1.4


def test_upper_matmul_is_the_symmetric_product(rng):
    from sklearn_kbm._estimation._linalg import upper_matmul

    S = rng.normal(size=(53, 53))
    S = S + S.T
    W = rng.normal(size=(53, 4))
    assert np.abs(upper_matmul(np.triu(S), W, block=7) - S @ W).max() < 1e-12


def test_bayesian_on_sparse_candidates(noisy_puma, monkeypatch):
    """Beyond BAYES_DENSE_MAX columns the Bayesian mode estimates the columns
    of the sparse path only; forced on the 4-joint model it stays exact
    noise-free and below the noise in extrapolation."""
    import sklearn_kbm._estimation.per_output as per_output

    monkeypatch.setattr(per_output, "BAYES_DENSE_MAX", 100)
    robot, X, y, _, (Xe, ye), sigma = noisy_puma
    model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian").fit(X, y)
    assert len(model._posterior[0].active) < model.n_params_
    rmse = np.sqrt(np.mean((model.predict(Xe) - ye) ** 2, axis=0))
    assert np.all(rmse < sigma)
    _, std = model.predict(Xe[:10], return_std=True)
    assert np.all(np.isfinite(std) & (std > 0))
    X0, y0 = make_inverse_dynamics(robot, 150, random_state=0)
    exact = KBMInverseDynamics(structure="lagrangian", estimation="bayesian")
    exact.fit(X0, y0)
    assert _nmse(exact.predict(Xe), ye) < 1e-20


def test_warnings_point_at_the_callers_line():
    from sklearn.model_selection import GridSearchCV
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import FunctionTransformer

    rng = np.random.default_rng(0)
    Q = rng.uniform(-1, 1, size=(20, 4))  # 81 parameters, 20 samples
    y = np.cos(Q).sum(axis=1)
    calls = {
        "fit": lambda: KBMForwardKinematics().fit(Q, y),
        "fit_batches": lambda: KBMForwardKinematics().fit_batches([(Q, y)]),
        "pipeline": lambda: make_pipeline(
            FunctionTransformer(), KBMForwardKinematics()
        ).fit(Q, y),
        "grid search": lambda: GridSearchCV(
            KBMForwardKinematics(), {"alpha": [0.0]}, cv=2
        ).fit(Q, y),
    }
    for name, call in calls.items():
        with pytest.warns(UserWarning, match="at least 81 samples") as rec:
            call()
        assert rec[0].filename == __file__, name


def test_float32_input_gives_float64_predictions():
    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 100, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian").fit(X.astype(np.float32), y)
    pred = model.predict(X.astype(np.float32))
    assert pred.dtype == np.float64
    # float32 inputs carry about 1e-7 relative error; the fit is exact on them
    ref = robot.inverse_dynamics(X.astype(np.float32).astype(np.float64))
    assert _rel(pred, ref) < 1e-5
