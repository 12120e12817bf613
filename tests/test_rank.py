"""Rank: sound least squares from normal equations, and warnings that name
what the samples do not determine."""

import warnings

import numpy as np
import pytest

from sklearn_kbm import KBMForwardKinematics, KBMInverseDynamics
from sklearn_kbm._estimation import _linalg
from sklearn_kbm._estimation.least_squares import NormalEquations, RankDeficientError
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics


def _fk_two_positions(rng, m=2000):
    """3 joints over the circle, joint 1 at only two angles (0 and 0.7)."""
    Q = rng.uniform(-np.pi, np.pi, (m, 3))
    Q[:, 1] = rng.choice([0.0, 0.7], m)
    Y = np.c_[
        np.cos(Q[:, 0]) * np.sin(Q[:, 1]), np.sin(Q[:, 2]), np.cos(Q[:, 1] + Q[:, 2])
    ]
    return Q, Y


@pytest.mark.parametrize("solver", ["lstsq", "normal"])
def test_two_positions_of_a_joint_give_rank_two_thirds(solver):
    """Each joint's degree-2 basis has 3 functions; at 2 angles they span 2,
    so the tensor design of 27 columns has rank 2/3 * 27 = 18 (closed form)."""
    Q, Y = _fk_two_positions(np.random.default_rng(0))
    with pytest.warns(UserWarning, match=r"determine only 18 of the 27 param") as rec:
        model = KBMForwardKinematics(solver=solver).fit(Q, Y)
    message = str(rec[0].message)
    assert "q1" in message.split("weigh most on")[1].split(",")[0]
    # the determined part is exact: the samples' own configurations
    np.testing.assert_allclose(model.predict(Q), Y, atol=1e-10)
    with pytest.warns(UserWarning, match=r"determine only 18 of the 27 param"):
        batches = KBMForwardKinematics().fit_batches(
            [(Q[:900], Y[:900]), (Q[900:], Y[900:])]
        )
    np.testing.assert_allclose(batches.predict(Q), Y, atol=1e-10)


def test_full_rank_data_do_not_warn():
    rng = np.random.default_rng(1)
    Q = rng.uniform(-np.pi, np.pi, (500, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for solver in ("lstsq", "normal"):
            KBMForwardKinematics(solver=solver).fit(Q, np.sin(Q))


@pytest.mark.parametrize("structure", ["paper", "lagrangian"])
def test_normal_equations_exact_on_a_narrow_range(structure):
    """Train on +-45 deg (the Fourier Gram matrix has a condition number of
    ~1e17 for the paper structure): fit_batches, which only has normal
    equations, is exact against Pinocchio inside and outside the range."""
    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(robot, 2000, q_range=np.pi / 4, random_state=0)
    Xi, yi = make_inverse_dynamics(robot, 500, q_range=np.pi / 4, random_state=1)
    Xe, ye = make_inverse_dynamics(robot, 500, q_range=np.pi / 2, random_state=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = KBMInverseDynamics(structure=structure).fit_batches(
            [(X[:1100], y[:1100]), (X[1100:], y[1100:])]
        )
    for Xt, yt, bound in ((Xi, yi, 1e-18), (Xe, ye, 1e-10)):
        nmse = np.mean((model.predict(Xt) - yt) ** 2) / np.mean(yt**2)
        assert nmse < bound, (structure, nmse)


def test_orthonormal_solve_basis_maps_exactly():
    """The design in the samples' orthonormal basis times its coefficients
    is the Fourier design times the mapped coefficients (closed form)."""
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 300, q_range=0.8, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian", basis="fourier").fit(X, y)
    layout = model._column_layout()
    from sklearn_kbm._estimation.least_squares import orthonormal_maps

    maps = orthonormal_maps(layout, X[:, :3], model.center_)
    assert len(maps) == 2 * 3  # degrees 2 and 4, every joint
    Phi = model._design(X[:50], basis="fourier")
    w = np.random.default_rng(0).standard_normal(model.n_params_)
    np.testing.assert_allclose(
        layout.map_design(Phi, maps) @ w,
        Phi @ layout.map_coefficients(w, maps),
        rtol=1e-10,
        atol=1e-10 * np.abs(Phi).max(),
    )
    # orthonormal over the samples: the joint's own Gram matrix is I
    from sklearn_kbm._basis import joint_factors

    F, _ = joint_factors(
        X[:, :3], degree=4, gamma=0.5, center=model.center_, basis="fourier"
    )
    G = F[:, 1] @ maps[(4, 1)]
    np.testing.assert_allclose(G.T @ G / len(G), np.eye(5), atol=1e-8)


def test_paper_friction_without_zero_velocity_does_not_warn():
    """The two Coulomb levels of a joint and the constant torque are one
    function where qd != 0: undetermined by such samples, but harmless."""
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 600, random_state=2)
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = KBMInverseDynamics(friction=True).fit(X, y)
    assert np.abs(model.predict(Xt) - yt).max() / np.abs(yt).max() < 1e-9


def test_one_sided_velocity_is_named():
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, _ = make_inverse_dynamics(robot, 400, random_state=0)
    X[:, 4] = np.abs(X[:, 4])  # qd1 > 0 always
    with pytest.warns(UserWarning, match="qd1 is never negative"):
        KBMInverseDynamics(structure="lagrangian", friction=True).fit(
            X, robot.inverse_dynamics(X)
        )


def test_wide_singular_normal_equations_name_the_column(monkeypatch):
    """Beyond EIGH_MAX there is no minimum-norm fallback: the error names
    the first parameter that depends on the ones before it."""
    monkeypatch.setattr(_linalg, "EIGH_MAX", 10)
    rng = np.random.default_rng(0)
    Phi = rng.standard_normal((100, 30))
    Phi[:, 17] = Phi[:, 3] - 2.0 * Phi[:, 9]
    ne = NormalEquations(30, 1).add(Phi, rng.standard_normal((100, 1)))
    with pytest.raises(RankDeficientError, match="parameter 17 is a combination"):
        ne.solve(0.0, overwrite=True)
    # within EIGH_MAX: the minimum-norm solution and the rank
    monkeypatch.setattr(_linalg, "EIGH_MAX", 100)
    ne = NormalEquations(30, 1).add(Phi, Phi @ np.ones((30, 1)))
    W, _ = ne.solve(0.0)
    assert ne.rank == 29
    np.testing.assert_allclose(Phi @ W, Phi @ np.ones((30, 1)), atol=1e-9)
    null = ne.null_space[:, 0]
    np.testing.assert_allclose(Phi @ null, 0.0, atol=1e-9)
