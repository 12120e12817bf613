"""The column description and the Fourier-to-Bezier coefficient map."""

import numpy as np
import pytest

from sklearn_kbm import (
    BezierFeatures,
    InverseDynamicsFeatures,
    KBMForwardKinematics,
    KBMInverseDynamics,
)
from sklearn_kbm._columns import fourier_to_bezier
from sklearn_kbm._lagrangian import LagrangianLayout
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics


def _numerical_joint_masks(design, n, rng):
    """Bit mask of the joints each column depends on, by perturbing each joint."""
    X = rng.uniform(-2, 2, size=(40, 3 * n))
    base = design(X)
    mask = np.zeros(base.shape[-1], dtype=int)
    for j in range(n):
        Xp = X.copy()
        Xp[:, j] += rng.uniform(0.3, 1.0, size=40)
        diff = np.abs(design(Xp) - base).reshape(-1, base.shape[-1])
        moved = diff.max(axis=0) > 1e-12
        mask |= moved.astype(int) << j
    return mask


@pytest.mark.parametrize("structure", ["paper", "lagrangian"])
def test_joint_masks_match_perturbation(structure, rng):
    n = 3
    model = KBMInverseDynamics(structure=structure, basis="fourier", friction=True)
    robot = load_robot("puma560", n_joints=n)
    X, y = make_inverse_dynamics(robot, 500, random_state=0)
    model.fit(X, y)

    def design(X):  # (rows, p): one row per sample, or n per sample
        return model._design(X, basis="fourier")

    # in the Lagrangian structure a column drives several torque rows; a
    # perturbation of joint j moves it iff its basis function depends on j
    # (gravity: dV/dq_i depends on the same joints as V's function)
    expected = _numerical_joint_masks(design, n, np.random.default_rng(0))
    assert np.array_equal(model._column_layout().joints, expected)


def test_group_counts():
    # 4 joints: sum_a (n - a) 2^(n-1-a) blocks-and-joint-sets of M, plus 15 of V
    from math import comb

    lag = LagrangianLayout(4).columns
    assert lag.groups("block+joints").max() + 1 == 64
    assert lag.groups("block").max() + 1 == 11
    assert LagrangianLayout(6).columns.groups("block+joints").max() + 1 == 384

    # with the order: a joint set of size s has orders s .. 2 s in the degree-4
    # blocks (s + 1 groups), and order s only in the degree-2 potential
    def with_order(k):
        return sum(comb(k, s) * (s + 1) for s in range(k + 1))

    n = 4
    expected = sum((n - a) * with_order(n - 1 - a) for a in range(n)) + 2**n - 1
    assert lag.groups().max() + 1 == expected == 126
    f = InverseDynamicsFeatures().fit(np.zeros((1, 12)))
    # 14 multipliers x 8 joint sets of (q1, q2, q3), and 16 sets for h
    assert f.column_layout_.groups("block+joints").max() + 1 == 14 * 8 + 16
    assert f.column_layout_.groups().max() + 1 == 14 * with_order(3) + 16
    b = BezierFeatures(degree=4).fit(np.zeros((1, 2))).column_layout_
    assert b.order.tolist()[:5] == [0, 1, 1, 2, 2]


@pytest.mark.parametrize("degree", [2, 4])
def test_fourier_to_bezier_is_exact(degree):
    theta = np.linspace(-3.0, 3.0, 101)[:, None]
    for gamma in (0.3, 0.5, 0.9, -0.4):
        T = fourier_to_bezier(degree, gamma)
        F = BezierFeatures(degree=degree, basis="fourier").fit_transform(theta)
        B = BezierFeatures(degree=degree, gamma=gamma).fit_transform(theta)
        assert np.abs(F @ T - B).max() < 1e-12


@pytest.mark.parametrize("structure", ["paper", "lagrangian"])
def test_coefficient_map_equals_the_bezier_least_squares(structure):
    """Least squares is unique on full-rank data: the Fourier solution mapped to
    the Bezier basis must be the Bezier solution. (With Coulomb friction the
    paper's design is rank deficient: ``[qd > 0] + [qd < 0]`` is the constant
    of ``B_h``; the Lagrangian potential has no constant.)"""
    robot = load_robot("ur5", n_joints=3)
    X, y = make_inverse_dynamics(robot, 400, random_state=0)
    friction = structure == "lagrangian"
    kw = dict(structure=structure, friction=friction, gamma=[0.4, 0.6, 0.8])
    fourier = KBMInverseDynamics(basis="fourier", **kw).fit(X, y)
    bezier = KBMInverseDynamics(basis="bezier", **kw).fit(X, y)
    W = fourier._get_W()
    mapped = fourier._column_layout().from_fourier(
        W, basis="bezier", gamma=bezier.gamma_
    )
    ref = bezier._get_W()
    assert np.abs(mapped - ref).max() < 1e-8 * np.abs(ref).max()


def test_forward_kinematics_map():
    rng = np.random.default_rng(1)
    Q = rng.uniform(-2, 2, size=(60, 3))
    y = np.c_[np.cos(Q[:, 0]) * np.sin(Q[:, 1] + Q[:, 2]), np.sin(Q[:, 2])]
    f = KBMForwardKinematics(basis="fourier").fit(Q, y)
    b = KBMForwardKinematics(gamma=0.7).fit(Q, y)
    mapped = f._column_layout().from_fourier(f._get_W(), basis="bezier", gamma=0.7)
    assert np.abs(mapped - b._get_W()).max() < 1e-10


def test_bad_groups():
    layout = LagrangianLayout(2).columns
    with pytest.raises(ValueError, match="one non-negative integer label"):
        layout.groups(np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="one non-negative integer label"):
        layout.groups(np.zeros(layout.n_params))  # floats
    with pytest.raises(ValueError, match="one non-negative integer label"):
        layout.groups(-np.ones(layout.n_params, dtype=int))
    with pytest.raises(ValueError, match="groups must be one of"):
        layout.groups("by-colour")
