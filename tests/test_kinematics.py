"""KBMForwardKinematics against Pinocchio on real arms."""

import pickle
import warnings

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.linear_model import LinearRegression
from sklearn.model_selection import GridSearchCV, KFold, cross_val_score
from sklearn.pipeline import make_pipeline

from sklearn_kbm import BezierFeatures, KBMForwardKinematics
from sklearn_kbm.datasets import load_robot, make_forward_kinematics


def _data(robot, m, q_range, seed, rotation=False):
    return make_forward_kinematics(
        robot, m, q_range=q_range, random_state=seed, rotation=rotation
    )


@pytest.mark.parametrize("n", [3, 4, 5])
@pytest.mark.parametrize("basis, q_range", [("bezier", 2.5), ("fourier", np.pi)])
def test_ur5_fk_exact(n, basis, q_range):
    robot = load_robot("ur5", n_joints=n)
    Q, P = _data(robot, int(1.1 * 3**n) + 1, q_range, 0)
    Qt, Pt = _data(robot, 1000, q_range, 1)
    model = KBMForwardKinematics(basis=basis).fit(Q, P)
    assert model.coef_.shape == (3, 3**n)
    assert np.abs(model.predict(Qt) - Pt).max() < 1e-9


@pytest.mark.parametrize("name", ["panda", "puma560", "z1"])
def test_fk_exact_with_rotation_other_arms(name):
    robot = load_robot(name, n_joints=4)
    Q, P = _data(robot, 100, np.pi, 0, rotation=True)
    Qt, Pt = _data(robot, 1000, np.pi, 1, rotation=True)
    model = KBMForwardKinematics(basis="bezier").fit(Q, P)
    assert P.shape[1] == 12
    assert np.abs(model.predict(Qt) - Pt).max() < 1e-9


def test_bases_predict_the_same():
    robot = load_robot("ur5", n_joints=4)
    Q, P = _data(robot, 120, 2.5, 0)
    Qt, _ = _data(robot, 500, np.pi, 1)
    b = KBMForwardKinematics(basis="bezier", gamma=0.3).fit(Q, P)
    f = KBMForwardKinematics(basis="fourier").fit(Q, P)
    assert np.abs(b.predict(Qt) - f.predict(Qt)).max() < 1e-9


def test_per_joint_gamma_and_center_stay_exact():
    robot = load_robot("puma560", n_joints=3)
    lo, hi = np.radians([-45.0, -45.0, -200.0]), np.radians([45.0, 225.0, 40.0])
    Q, P = make_forward_kinematics(robot, 40, q_range=np.c_[lo, hi], random_state=0)
    Qt, Pt = make_forward_kinematics(robot, 300, q_range=np.c_[lo, hi], random_state=1)
    model = KBMForwardKinematics(gamma=[0.7, 0.2, 0.3], center=(lo + hi) / 2).fit(Q, P)
    assert np.abs(model.predict(Qt) - Pt).max() < 1e-9


def test_jacobian_matches_pinocchio_and_finite_differences():
    robot = load_robot("ur5", n_joints=4)
    Q, P = _data(robot, 100, np.pi, 0)
    Qt, _ = _data(robot, 30, np.pi, 2)
    model = KBMForwardKinematics().fit(Q, P)
    J = model.jacobian(Qt)
    assert J.shape == (30, 3, 4)
    J_pin = robot.frame_jacobian(Qt)[:, :3, :]
    assert np.abs(J - J_pin).max() < 1e-6
    h = 1e-6
    for j in range(4):
        E = np.zeros(4)
        E[j] = h
        fd = (model.predict(Qt + E) - model.predict(Qt - E)) / (2 * h)
        assert np.abs(J[:, :, j] - fd).max() < 1e-6


def test_single_output_is_1d():
    robot = load_robot("ur5", n_joints=2)
    Q, P = _data(robot, 20, np.pi, 0)
    model = KBMForwardKinematics().fit(Q, P[:, 2])
    assert model.predict(Q).shape == (20,)
    assert np.abs(model.predict(Q) - P[:, 2]).max() < 1e-12
    assert model.jacobian(Q).shape == (20, 1, 2)


def test_too_few_samples_warns_and_gives_minimum_norm():
    robot = load_robot("ur5", n_joints=3)
    Q, P = _data(robot, 20, np.pi, 0)
    with pytest.warns(UserWarning, match="at least 27 samples"):
        model = KBMForwardKinematics().fit(Q, P)
    # the minimum-norm solution interpolates the data and equals the pseudo-inverse one
    Phi = BezierFeatures().fit_transform(Q)
    assert np.abs(model.predict(Q) - P).max() < 1e-10
    assert np.allclose(model.coef_.T, np.linalg.pinv(Phi) @ P, atol=1e-10)


def test_ridge_and_auto_alpha_with_noise():
    robot = load_robot("ur5", n_joints=3)
    Q, P = make_forward_kinematics(robot, 300, noise=0.05, random_state=0)
    Qt, Pt = make_forward_kinematics(robot, 1000, random_state=1)
    ols = KBMForwardKinematics().fit(Q, P)
    auto = KBMForwardKinematics(alpha="auto").fit(Q, P)
    assert auto.alpha_ > 0
    # the GCV choice is at least as good as OLS on noise-free test data
    err = lambda m: np.mean((m.predict(Qt) - Pt) ** 2)  # noqa: E731
    assert err(auto) <= 1.05 * err(ols)
    # ridge closed form: (Phi^T Phi + alpha I)^-1 Phi^T P
    Phi = BezierFeatures().fit_transform(Q)
    W = np.linalg.solve(Phi.T @ Phi + 0.1 * np.eye(27), Phi.T @ P)
    r = KBMForwardKinematics(alpha=0.1).fit(Q, P)
    assert np.allclose(r.coef_.T, W, atol=1e-10)


def test_nlms_converges_from_scratch():
    robot = load_robot("ur5", n_joints=3)
    Q, P = _data(robot, 400, np.pi, 0)
    Qt, Pt = _data(robot, 300, np.pi, 1)
    model = KBMForwardKinematics(learning_rate=0.8)
    errors = []
    for _ in range(30):
        model.partial_fit(Q, P)
        errors.append(np.sqrt(np.mean((model.predict(Qt) - Pt) ** 2)))
    start = np.sqrt(np.mean(Pt**2))  # the error of the zero model it starts from
    errors = np.array(errors)
    assert np.all(np.diff(errors) < 0)  # falls steadily, pass after pass
    assert errors[-1] < start / 100


def test_partial_fit_after_fit_refines():
    """A model of the flange adapts to a 10 cm tool along the flange's z axis."""
    robot = load_robot("ur5", n_joints=3)

    def tool_tip(Q):
        P, R = robot.forward_kinematics(Q, rotation=True)
        return P + R @ np.array([0.0, 0.0, 0.1])

    Q, P = _data(robot, 60, np.pi, 0)
    model = KBMForwardKinematics(learning_rate=1.0).fit(Q, P)
    Qn, _ = _data(robot, 200, np.pi, 3)
    Qt, _ = _data(robot, 300, np.pi, 4)
    before = np.abs(model.predict(Qt) - tool_tip(Qt)).max()
    for _ in range(10):
        model.partial_fit(Qn, tool_tip(Qn))
    after = np.abs(model.predict(Qt) - tool_tip(Qt)).max()
    assert after < before / 10
    assert model.n_samples_seen_ == 60 + 10 * 200


def test_rls_equals_ridge_closed_form():
    """RLS from P0 = c I with no forgetting is ridge with alpha = 1/c, exactly."""
    robot = load_robot("ur5", n_joints=3)
    Q, P = _data(robot, 60, np.pi, 0)
    Qt, Pt = _data(robot, 300, np.pi, 4)
    c = 1e3
    model = KBMForwardKinematics(incremental="rls", rls_init=c)
    model.partial_fit(Q[:25], P[:25]).partial_fit(Q[25:], P[25:])
    Phi = BezierFeatures().fit_transform(Q)
    W = np.linalg.solve(Phi.T @ Phi + np.eye(27) / c, Phi.T @ P)
    assert np.abs(model.coef_.T - W).max() < 1e-8 * np.abs(W).max()


def test_errors():
    robot = load_robot("ur5", n_joints=3)
    Q, P = _data(robot, 40, np.pi, 0)
    bad = Q.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        KBMForwardKinematics().fit(bad, P)
    bad[3, 1] = np.inf
    with pytest.raises(ValueError, match="infinity"):
        KBMForwardKinematics().fit(bad, P)
    Pbad = P.copy()
    Pbad[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        KBMForwardKinematics().fit(Q, Pbad)
    model = KBMForwardKinematics().fit(Q, P)
    with pytest.raises(ValueError, match="4 features.*expecting 3|3.*4"):
        model.predict(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="NaN"):
        model.predict(bad * np.nan)
    with pytest.raises(ValueError, match="gamma"):
        KBMForwardKinematics(gamma=0.0).fit(Q, P)
    with pytest.raises(ValueError, match="gamma"):
        KBMForwardKinematics(gamma=1.0).fit(Q, P)
    with pytest.raises(ValueError, match="gamma"):
        KBMForwardKinematics(gamma=[0.5, 0.5]).fit(Q, P)
    with pytest.raises(ValueError, match="degree"):
        KBMForwardKinematics(degree=3).fit(Q, P)
    with pytest.raises(ValueError, match="degree"):
        BezierFeatures(degree=6).fit(Q)


def test_huge_tensor_product_fails_fast():
    import time

    t0 = time.perf_counter()
    with pytest.raises(ValueError, match="MAX_FEATURES"):
        BezierFeatures().fit(np.zeros((2, 40)))
    with pytest.raises(ValueError, match="GiB"):
        BezierFeatures(degree=4).fit(np.zeros((1, 9))).transform(np.zeros((300_000, 9)))
    assert time.perf_counter() - t0 < 1.0  # nothing was allocated


def test_feature_names():
    F = BezierFeatures(degree=2).fit(np.zeros((1, 2)))
    names = F.get_feature_names_out(["shoulder", "elbow"])
    assert names.shape == (9,)
    assert names[5] == "B2_1(shoulder) B2_2(elbow)"
    # names follow the column order: check against the factors
    Q = np.array([[0.3, -0.7]])
    col = F.transform(Q)[0, 5]
    from sklearn_kbm._basis import univariate_basis

    a = univariate_basis(Q[:, 0], degree=2, gamma=0.5)[0, 1]
    b = univariate_basis(Q[:, 1], degree=2, gamma=0.5)[0, 2]
    assert np.isclose(col, a * b)


def test_sklearn_tools():
    robot = load_robot("ur5", n_joints=3)
    Q, P = make_forward_kinematics(robot, 200, noise=0.01, random_state=0)
    model = KBMForwardKinematics()
    scores = cross_val_score(model, Q, P, cv=KFold(4, shuffle=True, random_state=0))
    assert np.all(scores > 0.99)
    grid = GridSearchCV(
        KBMForwardKinematics(),
        {"gamma": [0.2, 0.6], "alpha": [0.0, 1e-3, "auto"]},
        cv=3,
    ).fit(Q, P)
    assert grid.best_score_ > 0.99
    fitted = clone(model).fit(Q, P)
    again = pickle.loads(pickle.dumps(fitted))
    assert np.array_equal(again.predict(Q), fitted.predict(Q))
    # a pipeline of the transformer and a linear model is the same model
    pipe = make_pipeline(BezierFeatures(), LinearRegression(fit_intercept=False)).fit(
        Q, P
    )
    assert np.abs(pipe.predict(Q) - fitted.predict(Q)).max() < 1e-9
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model.set_params(gamma=0.3).fit(Q, P)


def test_refit_with_another_joint_count():
    model = KBMForwardKinematics()
    for n in (3, 2):
        robot = load_robot("ur5", n_joints=n)
        Q, P = _data(robot, 40, np.pi, 0)
        assert np.abs(model.fit(Q, P).predict(Q) - P).max() < 1e-10
        assert model.n_features_in_ == n
