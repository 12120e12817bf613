"""KBMInverseDynamics(structure="paper") and InverseDynamicsFeatures against Pinocchio."""

import pickle

import numpy as np
import pytest
from scipy import linalg
from sklearn.base import clone
from sklearn.linear_model import LinearRegression
from sklearn.model_selection import (
    GridSearchCV,
    KFold,
    cross_val_predict,
    cross_val_score,
)
from sklearn.pipeline import make_pipeline

from sklearn_kbm import InverseDynamicsFeatures, KBMInverseDynamics
from sklearn_kbm.datasets import (
    figure_eight,
    load_robot,
    make_inverse_dynamics,
    paper_regions,
)

P4 = 1831  # n(n+3)/2 * 5^(n-1) + 3^n for n = 4


def _rel(pred, y):
    return np.abs(pred - y).max() / np.abs(y).max()


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_feature_count(n):
    f = InverseDynamicsFeatures().fit(np.zeros((1, 3 * n)))
    assert f.n_output_features_ == n * (n + 3) // 2 * 5 ** (n - 1) + 3**n
    assert len(f.get_feature_names_out()) == f.n_output_features_


def test_features_closed_form_two_joints(rng):
    """B_(M,C,h) of 2 joints written out by hand in the Fourier basis."""
    X = rng.uniform(-2, 2, (7, 6))
    q, qd, qdd = X[:, :2], X[:, 2:4], X[:, 4:]
    c, s = np.cos, np.sin
    B4 = np.c_[np.ones(7), c(q[:, 1]), s(q[:, 1]), c(2 * q[:, 1]), s(2 * q[:, 1])]
    B2 = np.einsum(
        "mi,mj->mij",
        np.c_[np.ones(7), c(q[:, 0]), s(q[:, 0])],
        np.c_[np.ones(7), c(q[:, 1]), s(q[:, 1])],
    ).reshape(7, 9)
    expected = np.hstack(
        [
            qdd[:, [0]] * B4,
            qdd[:, [1]] * B4,
            (qd[:, 0] ** 2)[:, None] * B4,
            (qd[:, 0] * qd[:, 1])[:, None] * B4,
            (qd[:, 1] ** 2)[:, None] * B4,
            B2,
        ]
    )
    got = InverseDynamicsFeatures(basis="fourier").fit_transform(X)
    assert np.abs(got - expected).max() < 1e-14
    names = InverseDynamicsFeatures(basis="fourier").fit(X).get_feature_names_out()
    assert names[6] == "qdd1*cos(q1)" and names[16] == "qd0*qd1*cos(q1)"
    assert names[-1] == "sin(q0) sin(q1)"


@pytest.fixture(scope="module", params=["puma560", "ur5"])
def arm4(request):
    robot = load_robot(request.param, n_joints=4)
    X, y = make_inverse_dynamics(robot, int(1.3 * P4), random_state=0)
    return robot, X, y


def test_full_column_rank(arm4):
    _, X, _ = arm4
    B = InverseDynamicsFeatures().fit_transform(X)
    assert B.shape == (len(X), P4)
    s = linalg.svdvals(B)
    assert s[-1] / s[0] > 1e-10  # numerically full rank, far from the rounding floor


def test_exact_and_extrapolates_in_velocity(arm4):
    robot, X, y = arm4
    model = KBMInverseDynamics().fit(X, y)
    assert model.coef_.shape == (4, P4)
    Xt, yt = make_inverse_dynamics(robot, 500, random_state=1)
    Xv, yv = make_inverse_dynamics(
        robot, 500, qd_range=5.0, qdd_range=10.0, random_state=2
    )
    for A, b in ((Xt, yt), (Xv, yv)):
        pred = model.predict(A)
        assert np.abs(pred - b).max() < 1e-6
        assert _rel(pred, b) < 1e-9
    # the components read off G equal Pinocchio's
    q, qd = Xt[:50, :4], Xt[:50, 4:8]
    assert np.abs(model.inertia_matrix(q) - robot.inertia_matrix(q)).max() < 1e-9
    assert np.abs(model.gravity(q) - robot.gravity(q)).max() < 1e-9
    assert np.abs(model.coriolis(q, qd) - robot.coriolis(q, qd)).max() < 1e-9


# the PUMA 560's case takes 20 s: with -m slow (the UR5's runs by default)
@pytest.mark.parametrize(
    "name", [pytest.param("puma560", marks=pytest.mark.slow), "ur5"]
)
def test_extrapolates_to_16x_region(name):
    robot = load_robot(name, n_joints=4)
    train, test = paper_regions(4)
    X, y = make_inverse_dynamics(robot, int(1.3 * P4), q_range=train, random_state=0)
    Xe, ye = make_inverse_dynamics(robot, 500, q_range=test, random_state=1)
    pred = KBMInverseDynamics().fit(X, y).predict(Xe)
    assert np.abs(pred - ye).max() < 1e-6
    assert _rel(pred, ye) < 1e-9


def test_components_alone():
    robot = load_robot("panda", n_joints=3)
    n = 3
    rng = np.random.default_rng(0)
    Q = rng.uniform(-np.pi, np.pi, (200, n))
    Qd = rng.uniform(-1, 1, (200, n))
    Qdd = rng.uniform(-2, 2, (200, n))
    Qt = rng.uniform(-np.pi, np.pi, (100, n))
    Qdt = rng.uniform(-2, 2, (100, n))
    z = np.zeros_like(Q)
    # gravity: 3^n = 27 unknowns per joint, ~1.2 x 27 samples at rest
    m = 33
    g = KBMInverseDynamics(terms=("gravity",)).fit(
        np.hstack([Q[:m], z[:m], z[:m]]), robot.gravity(Q[:m])
    )
    assert g.n_params_ == 27
    assert np.abs(g.gravity(Qt) - robot.gravity(Qt)).max() < 1e-10
    # inertia: n * 5^(n-1) = 75 unknowns per joint, data tau = M(q) qdd
    m = 90
    tau_M = np.einsum("mij,mj->mi", robot.inertia_matrix(Q[:m]), Qdd[:m])
    M = KBMInverseDynamics(terms=("inertia",)).fit(
        np.hstack([Q[:m], z[:m], Qdd[:m]]), tau_M
    )
    assert np.abs(M.inertia_matrix(Qt) - robot.inertia_matrix(Qt)).max() < 1e-10
    # Coriolis: n(n+1)/2 * 5^(n-1) = 150 unknowns per joint, data tau = C(q, qd) qd
    m = 180
    C = KBMInverseDynamics(terms=("coriolis",)).fit(
        np.hstack([Q[:m], Qd[:m], z[:m]]), robot.coriolis(Q[:m], Qd[:m])
    )
    assert np.abs(C.coriolis(Qt, Qdt) - robot.coriolis(Qt, Qdt)).max() < 1e-10
    with pytest.raises(ValueError, match="without the 'gravity' term"):
        C.gravity(Qt)


# the Fourier basis' case takes 20 s: with -m slow (the Bezier one by default)
@pytest.mark.parametrize(
    "basis", ["bezier", pytest.param("fourier", marks=pytest.mark.slow)]
)
def test_noise_is_averaged_out_below_the_sensor(basis):
    """The paper's Fig. 3 claim: with 5 % noise and 3p samples the error of every
    joint is below the noise standard deviation."""
    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(robot, 3 * P4, noise=0.05, random_state=0)
    _, y0 = make_inverse_dynamics(robot, 3 * P4, random_state=0)
    sigma = 0.05 * (y0.max(0) - y0.min(0))
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=1)
    model = KBMInverseDynamics(basis=basis).fit(X, y)
    rmse = np.sqrt(np.mean((model.predict(Xt) - yt) ** 2, axis=0))
    assert np.all(rmse < sigma)


@pytest.mark.slow  # about 90 s: the default run stays near 10 minutes
def test_auto_alpha_close_to_best_on_restricted_range():
    """Restricted training range, 5 % noise, 3p samples: GCV's alpha (from the
    training data only) against the best of a grid searched on the test sets."""
    robot = load_robot("puma560", n_joints=4)
    train, test = paper_regions(4)
    X, y = make_inverse_dynamics(
        robot, 3 * P4, q_range=train, noise=0.05, random_state=0
    )
    Xi, yi = make_inverse_dynamics(robot, 1000, q_range=train, random_state=1)
    Xe, ye = make_inverse_dynamics(robot, 1000, q_range=test, random_state=2)

    def nmse(pred, y):
        return np.mean(np.mean((pred - y) ** 2, 0) / np.var(y, 0))

    for basis, check_extrapolation in (("fourier", True), ("bezier", False)):
        f = InverseDynamicsFeatures(basis=basis).fit(X)
        B, Bi, Be = f.transform(X), f.transform(Xi), f.transform(Xe)
        U, s, Vt = linalg.svd(B, full_matrices=False)
        c = U.T @ y
        grid = np.logspace(-4, 3, 29)
        errs = []
        for a in grid:  # ridge closed form from the SVD, independent of the estimator
            W = Vt.T @ ((s / (s**2 + a))[:, None] * c)
            errs.append((nmse(Bi @ W, yi), nmse(Be @ W, ye)))
        best_i, best_e = np.min(errs, axis=0)
        auto = KBMInverseDynamics(basis=basis, alpha="auto").fit(X, y)
        assert auto.alpha_ > 0
        assert nmse(auto.predict(Xi), yi) < 2 * best_i
        if check_extrapolation:
            assert nmse(auto.predict(Xe), ye) < 2 * best_e
        # and ridge is what makes extrapolation usable at all
        ols = KBMInverseDynamics(basis=basis, alpha=0.0).fit(X, y)
        assert nmse(ols.predict(Xe), ye) > 100 * nmse(auto.predict(Xe), ye)


def test_nlms_adapts_to_the_tool():
    """The paper's Sec. IV.B: a model without tool, the figure-eight with the
    2.5 kg tool, alternate samples for training and test, three NLMS passes."""
    robot = load_robot("puma560", n_joints=4)
    tool = load_robot("puma560", n_joints=4, payload=dict(mass=2.5, com=[0.2, 0, 0]))
    X, y = make_inverse_dynamics(robot, int(1.3 * P4), random_state=0)
    model = KBMInverseDynamics().fit(X, y)
    _, Xf, yf = figure_eight(tool)
    Xtr, ytr, Xte, yte = Xf[::2], yf[::2], Xf[1::2], yf[1::2]

    def rmse():
        return np.sqrt(np.mean((model.predict(Xte) - yte) ** 2))

    start = rmse()
    model.set_params(learning_rate=0.5)
    errors = []
    for _ in range(3):
        model.partial_fit(Xtr, ytr)
        errors.append(rmse())
    assert errors[0] < start and errors[-1] < 0.3 * start
    assert np.all(np.diff(errors) < 0)


def test_pipeline_equivalence_and_sklearn_tools():
    robot = load_robot("ur5", n_joints=2)
    X, y = make_inverse_dynamics(robot, 120, noise=0.01, random_state=0)
    for basis in ("bezier", "fourier"):
        est = KBMInverseDynamics(basis=basis, gamma=0.4).fit(X, y)
        pipe = make_pipeline(
            InverseDynamicsFeatures(basis=basis, gamma=0.4),
            LinearRegression(fit_intercept=False),
        ).fit(X, y)
        assert np.abs(pipe.predict(X) - est.predict(X)).max() < 1e-9
    cv = KFold(4, shuffle=True, random_state=0)
    assert np.all(cross_val_score(KBMInverseDynamics(), X, y, cv=cv) > 0.99)
    pred = cross_val_predict(KBMInverseDynamics(), X, y, cv=cv)
    assert pred.shape == y.shape
    grid = GridSearchCV(
        KBMInverseDynamics(),
        {"gamma": [0.3, 0.6], "alpha": [0.0, "auto"], "basis": ["bezier", "fourier"]},
        cv=cv,
    ).fit(X, y)
    assert grid.best_score_ > 0.99
    est = clone(grid.best_estimator_).fit(X, y)
    again = pickle.loads(pickle.dumps(est))
    assert np.array_equal(again.predict(X), est.predict(X))


def test_too_few_samples_warns():
    X = np.random.default_rng(0).normal(size=(30, 6))
    y = X[:, :2]
    with pytest.warns(
        UserWarning, match="34 parameters and got 30 samples; at least 34 samples"
    ):
        KBMInverseDynamics().fit(X, y)


def test_bad_input():
    X = np.random.default_rng(0).normal(size=(80, 6))
    y = X[:, :2]
    with pytest.raises(
        ValueError, match="X has 10 columns; inverse dynamics needs 3\\*n_joints"
    ):
        KBMInverseDynamics().fit(np.zeros((5, 10)), np.zeros((5, 3)))
    with pytest.raises(
        ValueError, match="y has 3 columns.*one torque per joint \\(2\\)"
    ):
        KBMInverseDynamics().fit(X, np.zeros((80, 3)))
    bad = X.copy()
    bad[1, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        KBMInverseDynamics().fit(bad, y)
    bad[1, 1] = np.inf
    with pytest.raises(ValueError, match="infinity"):
        KBMInverseDynamics().fit(bad, y)
    model = KBMInverseDynamics().fit(X, y)
    with pytest.raises(ValueError, match="9 features.*expecting 6"):
        model.predict(np.zeros((2, 9)))
    with pytest.raises(ValueError, match="9 features.*expecting 6"):
        model.partial_fit(np.zeros((2, 9)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="y has 3 columns; the model has 2 joints"):
        model.partial_fit(X, np.zeros((80, 3)))
    with pytest.raises(ValueError, match="needs 3\\*n_joints = 9"):
        KBMInverseDynamics(n_joints=3).fit(X, y)
    with pytest.raises(ValueError, match="q has 3 columns; the model has 2 joints"):
        model.inertia_matrix(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="terms"):
        KBMInverseDynamics(terms=("mass",)).fit(X, y)
