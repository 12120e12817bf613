"""The public names the benchmarks use: the fit's building blocks
(``sklearn_kbm.distributed``), the estimation algorithms on arrays
(``sklearn_kbm.estimation``) and the study hooks of ``sklearn_kbm.experiments``,
each against an independent truth."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import (
    lagrangian_parameters,
    load_robot,
    make_inverse_dynamics,
)
from sklearn_kbm.distributed import begin_fit, fit_from_statistics, sample_statistics
from sklearn_kbm.estimation import rls_init_matrix, rls_update
from sklearn_kbm.experiments import (
    chain_problem,
    chain_start_cost,
    lagrangian_design,
    lagrangian_layout,
    wide_candidates_max,
    wide_fit_settings,
)


@pytest.fixture(scope="module")
def puma3():
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    return robot, X, y


def test_building_blocks_equal_fit_and_read_the_current_alpha(puma3):
    """Statistics of two halves merged and solved equal ``fit`` on all the
    rows; a second solve of the same statistics after ``set_params(alpha=)``
    equals a fresh fit with that alpha."""
    _, X, y = puma3
    kw = dict(structure="lagrangian", basis="fourier", solver="normal")
    model = KBMInverseDynamics(alpha=1e-3, **kw)
    Xv, Yv, plan = begin_fit(model, X[:150], y[:150], y_range=(y.min(0), y.max(0)))
    stats = sample_statistics(plan, Xv, Yv).merge(
        sample_statistics(plan, X[150:], y[150:])
    )
    A0 = stats.normal.A.copy()
    fit_from_statistics(stats)
    ref = KBMInverseDynamics(alpha=1e-3, **kw).fit(X, y)
    assert_allclose(
        model.coef_, ref.coef_, rtol=1e-8, atol=1e-10 * np.abs(ref.coef_).max()
    )
    stats.normal.A[...] = A0  # the solve may factor in place
    model.set_params(alpha=1e-1)
    fit_from_statistics(stats)
    ref = KBMInverseDynamics(alpha=1e-1, **kw).fit(X, y)
    assert_allclose(
        model.coef_, ref.coef_, rtol=1e-8, atol=1e-10 * np.abs(ref.coef_).max()
    )


def test_lagrangian_design_times_the_true_parameters_is_pinocchio(puma3):
    """The hook's design, with the robot's exact Lagrangian parameters, gives
    the RNEA torques; a column subset equals those columns of the whole."""
    robot, X, y = puma3
    theta = lagrangian_parameters(robot)
    layout = lagrangian_layout(3)
    assert layout.n_params == theta.size
    Phi = lagrangian_design(X, 3)
    assert_allclose(Phi @ theta, y.ravel(), atol=1e-9 * np.abs(y).max())
    cols = np.array([0, 5, 17, theta.size - 1])
    assert_allclose(lagrangian_design(X[:5], 3, cols), Phi[:15, cols])
    groups = layout.columns.groups("block+joints+order")
    assert groups.shape == (theta.size,)


def test_rls_update_is_least_squares(puma3):
    """RLS from a tiny prior over every row equals ridge with that prior."""
    _, X, y = puma3
    Phi = lagrangian_design(X[:200], 3)
    T = y[:200].reshape(-1, 1)
    p, c = Phi.shape[1], 1e6
    W, P = rls_update(
        np.zeros((p, 1)),
        rls_init_matrix(p, c),
        Phi,
        T,
        forgetting_factor=1.0,
        rows_per_step=3,
    )
    ridge = np.linalg.solve(Phi.T @ Phi + np.eye(p) / c, Phi.T @ T)
    assert_allclose(W, ridge, rtol=1e-5, atol=1e-6 * np.abs(ridge).max())


def test_chain_start_cost_is_a_relative_residual(puma3):
    """A start's cost lies in [0, 1] (the zero model has cost 1) and is the
    same for the same seed."""
    _, X, y = puma3
    problem = chain_problem(X, y, 3)
    a, b = chain_start_cost(problem, 0), chain_start_cost(problem, 0)
    assert 0.0 <= a <= 1.0 and a == b


def test_wide_fit_settings_are_restored():
    """The settings hold inside the block and the defaults come back after."""
    before = wide_candidates_max()
    with wide_fit_settings(rounds=5, group_share=0.5, stage_seconds={}) as now:
        assert now == {"rounds": 5, "group_share": 0.5}
    with wide_fit_settings() as after:
        assert after["rounds"] != 5 and after["group_share"] != 0.5
    assert wide_candidates_max() == before
