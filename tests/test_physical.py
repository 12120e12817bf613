"""Physically consistent chain parameters, against Pinocchio and an SDP solver."""

import numpy as np
import pytest
from scipy import optimize

from sklearn_kbm import KBMChainDynamics
from sklearn_kbm._chain.physical import MARGIN, link_bodies, pseudo_inertia
from sklearn_kbm.datasets import add_paper_noise, load_robot, make_inverse_dynamics
from sklearn_kbm.metrics import normalized_mean_squared_error

pin = pytest.importorskip("pinocchio")


def test_pseudo_inertia_and_bodies_match_pinocchio():
    rng = np.random.default_rng(0)
    for _ in range(5):
        # a box of random sides, turned and moved at random
        sides = rng.uniform(0.05, 0.5, 3)
        mass = rng.uniform(0.5, 5.0)
        sq = sides**2
        box = mass / 12 * np.diag(sq.sum() - sq)
        turn, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        inertia = pin.Inertia(mass, rng.normal(size=3) * 0.2, turn @ box @ turn.T)
        p = inertia.toDynamicParameters()
        J = pseudo_inertia(p)[0]
        # the second moment about the origin: int rho r r^T
        c, m, Ic = inertia.lever, inertia.mass, inertia.inertia
        Sigma_c = 0.5 * np.trace(Ic) * np.eye(3) - Ic
        np.testing.assert_allclose(J[:3, :3], Sigma_c + m * np.outer(c, c), atol=1e-12)
        np.testing.assert_allclose(J[:3, 3], m * c, atol=1e-12)
        mass, com, I = link_bodies(p)
        np.testing.assert_allclose(mass[0], m)
        np.testing.assert_allclose(com[0], c, atol=1e-12)
        np.testing.assert_allclose(I[0], Ic, atol=1e-12)


def _is_body(model):
    """Each link's smallest pseudo-inertia eigenvalue, less the margin the
    fit keeps (a millionth of a 1 kg, 0.1 m body's)."""
    J = pseudo_inertia(model.coef_[: 10 * model.n_joints_])
    return np.linalg.eigvalsh(J)[:, 0] - MARGIN * 0.01


def test_noise_free_consistent_fit_is_exact_and_physical():
    robot = load_robot("panda", n_joints=5)
    X, y = make_inverse_dynamics(robot, 200, random_state=0)
    model = KBMChainDynamics(random_state=0).fit(X, y)
    free = KBMChainDynamics(physical=False, random_state=0).fit(X, y)
    assert np.all(_is_body(model) > 0)
    assert _is_body(free).min() < 0  # the minimum-norm solution is no body
    assert np.all(model.link_mass_ > 0)
    assert np.all(model.coef_[50:55] >= 0)  # armature
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=1)
    nmse = normalized_mean_squared_error(
        yt, model.predict(Xt), multioutput="raw_values"
    )
    assert nmse.max() < 1e-16
    # each learned link satisfies the triangle inequalities about its centre
    ev = np.linalg.eigvalsh(model.link_inertia_)
    assert np.all(ev[:, 0] + ev[:, 1] > ev[:, 2])


def test_inertia_matrix_positive_definite_where_the_unconstrained_is_not():
    robot = load_robot("panda", n_joints=4)
    X, y0 = make_inverse_dynamics(robot, 300, random_state=0)
    y = add_paper_noise(y0, 0.05, np.random.default_rng(1))
    model = KBMChainDynamics(random_state=0).fit(X, y)
    free = KBMChainDynamics(physical=False, random_state=0).fit(X, y)
    assert np.all(_is_body(model) > 0)
    rng = np.random.default_rng(2)
    Q = rng.uniform(-np.pi, np.pi, size=(20000, 4))
    low = np.linalg.eigvalsh(model.inertia_matrix(Q))[:, 0]
    assert low.min() > 0
    # and at a minimiser of the smallest eigenvalue, from the worst sample
    res = optimize.minimize(
        lambda q: np.linalg.eigvalsh(model.inertia_matrix(q))[0],
        Q[np.argmin(low)],
        method="Nelder-Mead",
        options={"xatol": 1e-8, "fatol": 1e-12, "maxiter": 2000},
    )
    assert res.fun > 0
    # the consistent fit is as good as the unconstrained one on new data
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=3)
    e_phys = normalized_mean_squared_error(yt, model.predict(Xt))
    e_free = normalized_mean_squared_error(yt, free.predict(Xt))
    assert e_phys < 1.05 * e_free, (e_phys, e_free)
    # in-sample it pays the noise prior's price, about one noise variance
    # per determined direction at most (rank of m rows)
    m = y.size
    prior = 2 * model.rank_ / (m - model.rank_)
    assert model.cost_ <= (1 + prior) * model.unconstrained_cost_


def test_compromise_is_the_semidefinite_optimum():
    """The PUMA 560's published links 1 and 3 are no rigid bodies: no
    consistent chain fits it exactly. The compromise equals the optimum of
    the semidefinite program that an interior-point solver finds."""
    cp = pytest.importorskip("cvxpy")
    robot = load_robot("puma560")
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    model = KBMChainDynamics(random_state=0).fit(X, y)
    assert np.all(_is_body(model) > 0)
    assert model.cost_ > 1e-3  # a real compromise
    problem = model._problem(X, y)
    A, b = problem.design(model.geometry_), problem.b
    positive, _ = model._term_functionals(A.shape[1])
    x = cp.Variable(A.shape[1])
    from sklearn_kbm._chain.physical import _E, MARGIN

    floor = MARGIN * np.diag([0.01, 0.01, 0.01, 1.0])  # the fit's margin
    constraints = [
        sum(x[10 * k + i] * _E[i] for i in range(10)) >> floor for k in range(6)
    ]
    constraints.append(positive @ x >= 0)
    sdp = cp.Problem(cp.Minimize(cp.sum_squares(A @ x - b) / (b @ b)), constraints)
    sdp.solve(solver="CLARABEL")
    assert model.cost_ == pytest.approx(sdp.value, rel=1e-5)


def test_friction_levels_are_nonnegative_and_the_geometry_compact():
    robot = load_robot("puma560", n_joints=3, armature=True, friction=True)
    X, y0 = make_inverse_dynamics(robot, 800, random_state=0)
    y = add_paper_noise(y0, 0.05, np.random.default_rng(1))
    model = KBMChainDynamics(friction=True, random_state=0).fit(X, y)
    n = 3
    rest = model.coef_[10 * n :].reshape(-1, n)
    armature, viscous, up, down = rest
    assert np.all(armature >= 0) and np.all(viscous >= 0)
    assert np.all(up - down >= 0)
    assert np.all(_is_body(model) > 0)
    # no link frame far from the arm (the unconstrained search's offsets
    # along nearly parallel axes drift to tens of metres; 1.2 m here)
    assert np.abs(model.dh_[:, [1, 3]]).max() < 2.0
    # the search's geometry (second twist 0.25 rad, true 0) fits well only
    # with parameters no body has; the descent of the consistent cost moves
    # it to one that a body fits (there 2.0x the unconstrained cost before)
    assert model.cost_ <= 1.05 * model.unconstrained_cost_
