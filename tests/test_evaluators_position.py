"""PositionEvaluator: equal to predict and the Jacobian, every joint count and
degree."""

import numpy as np
import pytest

from sklearn_kbm import (
    KBMForwardKinematics,
    PositionEvaluator,
)
from sklearn_kbm.datasets import (
    load_robot,
    make_forward_kinematics,
)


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
