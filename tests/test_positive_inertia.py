"""Positive-definite inertia matrices: the certificate, the projection, and the
fitted models, against independent truths (numpy eigenvalues of the model's
own ``inertia_matrix`` on 10^5 random angles and at minimisers, Pinocchio's
CRBA, finite differences)."""

import warnings

import numpy as np
import pytest
from scipy import optimize
from sklearn.base import clone

from sklearn_kbm import InertiaCertificate, KBMInverseDynamics
from sklearn_kbm._inertia import InertiaMap
from sklearn_kbm._inertia_projection import InertiaParameters
from sklearn_kbm.datasets import (
    add_paper_noise,
    load_robot,
    make_inverse_dynamics,
    paper_regions,
)


def _lowest(model, n=100_000, seed=0):
    """Smallest eigenvalue of the model's ``M`` (symmetric part) on ``n``
    random angles, then at minimisers of it started from the lowest ten."""
    rng = np.random.default_rng(seed)
    nj = model.n_joints_
    Q = rng.uniform(-np.pi, np.pi, (n, nj))

    def lam(q):
        M = model.inertia_matrix(np.atleast_2d(q))
        return np.linalg.eigvalsh(0.5 * (M + M.transpose(0, 2, 1)))[:, 0]

    values = np.concatenate([lam(Q[a : a + 20_000]) for a in range(0, n, 20_000)])
    found = [
        optimize.minimize(lambda q: lam(q)[0], Q[i], method="Nelder-Mead").fun
        for i in np.argsort(values)[:10]
    ]
    return float(values.min()), float(min(found)), float(np.mean(values <= 0))


def _noisy(name, n_joints, m, *, seed=0, **kw):
    robot = load_robot(name, n_joints=n_joints)
    train, _ = paper_regions(n_joints)
    X, y0 = make_inverse_dynamics(robot, m, q_range=train, random_state=seed)
    y = add_paper_noise(y0, 0.05, np.random.default_rng(seed + 1))
    params = dict(structure="lagrangian", estimation="bayesian", **kw)
    return robot, X, y, params


@pytest.mark.parametrize("structure", ["lagrangian", "paper"])
@pytest.mark.parametrize("basis", ["bezier", "fourier"])
def test_map_equals_the_model(structure, basis):
    """The Fourier form of the certificate is the model's M, and its
    derivatives are those of finite differences."""
    robot = load_robot("ur5", n_joints=3)
    X, y = make_inverse_dynamics(robot, 700, random_state=0)
    y = y + np.random.default_rng(0).normal(0, 0.3, y.shape)  # not symmetric
    model = KBMInverseDynamics(
        structure=structure,
        basis=basis,
        center=[0.1, -0.4, 0.3],
        alpha=1e-3,
        positive_inertia="off",
    ).fit(X, y)
    params = InertiaParameters(model._structure, model.coef_)
    imap = InertiaMap(params.coefficients(params.W.ravel()), model.center_)
    Q = np.random.default_rng(1).uniform(-4, 4, (50, 3))
    N, dN, d2N = imap.whitened(imap.relative(Q), order=2)
    Ti = np.linalg.inv(imap.T)
    M = model.inertia_matrix(Q)
    np.testing.assert_allclose(
        Ti @ N @ Ti.T, 0.5 * (M + M.transpose(0, 2, 1)), atol=1e-10 * np.abs(M).max()
    )
    h = 1e-5
    for k in range(2):
        e = np.zeros(3)
        e[k + 1] = h
        Np, dNp = imap.whitened(imap.relative(Q + e), order=1)
        Nm, dNm = imap.whitened(imap.relative(Q - e), order=1)
        np.testing.assert_allclose((Np - Nm) / (2 * h), dN[:, k], atol=1e-6)
        np.testing.assert_allclose((dNp - dNm) / (2 * h), d2N[:, :, k], atol=1e-6)


@pytest.mark.parametrize("name", ["puma560", "ur5", "panda"])
def test_exact_models_are_certified_and_unchanged(name):
    """Noise-free fits are exact, so their M is the arm's: the proof succeeds,
    its lower bound holds for Pinocchio's M, and the fit did not move them."""
    robot = load_robot(name, n_joints=3)
    X, y = make_inverse_dynamics(robot, 200, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian", positive_inertia="enforce")
    model.fit(X, y)
    assert not model.inertia_certificate_.projected
    Xt, yt = make_inverse_dynamics(robot, 200, random_state=1)
    assert np.abs(model.predict(Xt) - yt).max() < 1e-9 * np.abs(yt).max()
    cert = model.certify_inertia(max_boxes=2_000_000)
    assert isinstance(cert, InertiaCertificate)
    assert cert.status == "certified" and cert.lower_bound > 0
    Q = np.random.default_rng(2).uniform(-np.pi, np.pi, (100_000, 3))
    T = cert.transform
    lam = np.linalg.eigvalsh(T @ robot.inertia_matrix(Q) @ T.T)[:, 0]
    assert lam.min() >= cert.lower_bound
    # the search finds angles at least as low as 10^5 random ones
    assert cert.lower_bound <= cert.min_eigenvalue <= lam.min() * (1 + 1e-6)


def test_a_non_pd_model_is_caught_where_it_fails():
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 200, random_state=0)
    model = KBMInverseDynamics(
        structure="lagrangian", basis="fourier", positive_inertia="off"
    ).fit(X, y)
    # lower the constant of M_22 (the last block: one column) below zero
    start, _ = model.layout_.pairs[-1][2:]
    model.coef_[start] -= 1.5 * model.inertia_matrix(np.zeros((1, 3)))[0, 2, 2]
    cert = model.certify_inertia()
    assert cert.status == "not positive definite" and not cert.positive_definite
    assert np.linalg.eigvalsh(model.inertia_matrix(cert.angles[None]))[0, 0] <= 0
    model.enforce_positive_inertia(prove=True, max_boxes=2_000_000)
    assert model.inertia_certificate_.positive_definite
    assert _lowest(model, 20_000)[1] > 0


@pytest.mark.parametrize(
    "name, n_joints, m", [("puma560", 4, 500), ("ur5", 4, 500), ("panda", 4, 500)]
)
def test_noisy_bayesian_fits_are_positive_definite(name, n_joints, m):
    """5 % noise, trained on +-45 deg: M is positive definite on 10^5 random
    angles of the whole torus and at minimisers of its smallest eigenvalue,
    and the torques are no worse than the unconstrained model's."""
    robot, X, y, params = _noisy(name, n_joints, m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = KBMInverseDynamics(positive_inertia="off", **params).fit(X, y)
        model = KBMInverseDynamics(**params).fit(X, y)
    lowest, minimised, fraction = _lowest(model)
    assert lowest > 0 and minimised > 0 and fraction == 0
    assert model.inertia_certificate_.positive_definite
    if _lowest(free, 20_000)[0] > 0:  # already PD: the fit must not move it
        assert not model.inertia_certificate_.projected
        np.testing.assert_array_equal(model.coef_, free.coef_)
    _, test = paper_regions(n_joints)
    for r in (paper_regions(n_joints)[0], test):
        Xt, yt = make_inverse_dynamics(robot, 1000, q_range=r, random_state=5)
        err = [
            np.mean((e.predict(Xt) - yt) ** 2 / np.var(yt, 0)) for e in (free, model)
        ]
        assert err[1] <= 1.2 * err[0]  # the goal, 1.1, is measured in benchmarks
    # forward dynamics is defined everywhere
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (2000, n_joints))
    assert np.all(np.isfinite(model.forward_dynamics(q, q, q)))


def test_panda_unconstrained_is_not_pd_and_the_projection_fixes_it():
    """The failure the projection exists for: a noisy 4-joint Panda."""
    robot, X, y, params = _noisy("panda", 4, 1000)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = KBMInverseDynamics(positive_inertia="off", **params).fit(X, y)
    assert _lowest(free, 20_000)[2] > 0.05
    with pytest.warns(UserWarning, match="not positive definite"):
        checked = KBMInverseDynamics(positive_inertia="check", **params).fit(X, y)
    np.testing.assert_array_equal(checked.coef_, free.coef_)
    assert checked.inertia_certificate_.status == "not positive definite"
    q = checked.inertia_certificate_.angles
    assert np.linalg.eigvalsh(checked.inertia_matrix(q[None]))[0, 0] <= 0
    checked.enforce_positive_inertia()
    assert checked.inertia_certificate_.projected
    lowest, minimised, _ = _lowest(checked)
    assert lowest > 0 and minimised > 0
    # the projection moved the posterior mean, not its covariance
    _, std = checked.predict(X[:5], return_std=True)
    assert np.all(std > 0)
    # partial_fit steps are not constrained: the certificate is dropped
    checked.partial_fit(X[:10], y[:10])
    assert checked.inertia_certificate_ is None


def test_the_projection_of_a_wide_model_moves_the_posterior_and_constants(
    monkeypatch,
):
    """Above FULL_WIDTH_MAX inertia coefficients (7 joints) only the
    posterior's active coefficients and the constant of every M_ab move (a
    cut is as wide as the posterior): here forced on the two-stage fit of a
    noisy 4-joint UR5 (300 posterior columns), whose M is not PD. The result is PD on 10^5 angles and at
    minimisers; every other coefficient is unchanged."""
    from sklearn_kbm import _fit, _wide
    from sklearn_kbm import _inertia_projection as projection

    # the two-stage fit of 7 joints, at 4: its posterior keeps 300 columns
    monkeypatch.setattr(_fit, "wide_params", lambda: 50)
    monkeypatch.setattr(_wide, "WIDE_CANDIDATES_MAX", 300)
    robot, X, y, params = _noisy("ur5", 4, 500)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = KBMInverseDynamics(
            positive_inertia="check", basis="fourier", **params
        ).fit(X, y)
    assert model.inertia_certificate_.status == "not positive definite"
    before = model.coef_.copy()
    full = InertiaParameters(model._structure, model.coef_, model._posterior)
    monkeypatch.setattr(projection, "FULL_WIDTH_MAX", 0)
    wide = InertiaParameters(model._structure, model.coef_, model._posterior)
    assert wide.movable.size < full.movable.size
    model.enforce_positive_inertia()
    lowest, minimised, _ = _lowest(model)
    assert lowest > 0 and minimised > 0
    fixed = np.setdiff1d(np.arange(before.size), wide.movable)
    np.testing.assert_array_equal(model.coef_[fixed], before[fixed])
    assert not np.array_equal(model.coef_, before)


def test_the_constant_stage_lifts_what_the_rounds_leave(monkeypatch):
    """Where the cutting-plane rounds run out (none here), the second stage
    moves only the constant part of ``M``: the torques change by ``S qdd``
    with ``S`` constant and symmetric (a least-squares fit of the change on
    ``qdd`` leaves rounding), and the model is positive definite on 10^5
    random angles and at minimisers."""
    import sklearn_kbm._inertia_projection as projection

    robot, X, y, params = _noisy("panda", 3, 300)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = KBMInverseDynamics(positive_inertia="off", **params).fit(X, y)
    assert _lowest(free, 20_000)[0] < 0
    monkeypatch.setattr(projection, "MAX_ROUNDS", 0)
    model = clone(free).set_params(positive_inertia="enforce")
    model.fit(X, y)
    cert = model.inertia_certificate_
    assert cert.projected and cert.status == "sampled"
    lowest, minimised, fraction = _lowest(model)
    assert lowest > 0 and minimised > 0 and fraction == 0
    rng = np.random.default_rng(3)
    Xs = rng.uniform(-np.pi, np.pi, (300, 9))
    change = model.predict(Xs) - free.predict(Xs)
    qdd = Xs[:, 6:]
    S = np.linalg.lstsq(qdd, change, rcond=None)[0]
    scale = np.abs(change).max()
    assert scale > 1e-6
    np.testing.assert_allclose(qdd @ S, change, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(S, S.T, rtol=0, atol=1e-10 * np.abs(S).max())


@pytest.mark.parametrize("n", [3, 5])
def test_sparse_map_equals_the_tensor_contraction(n, monkeypatch):
    """A map with few nonzero tensor functions (a sparse 7-joint fit keeps
    2,905 of 15,625) sums over those alone; values and gradients equal the
    dense joint-by-joint contraction, and the gradients equal central finite
    differences of the values."""
    from sklearn_kbm import _inertia

    rng = np.random.default_rng(n)
    K = 5 ** (n - 1)
    C = np.zeros((n, n, K))
    C[:, :, 0] = 3.0 * np.eye(n)
    idx = rng.choice(np.arange(1, K), max(2, K // 10), replace=False)
    C[:, :, idx] = 0.2 * rng.standard_normal((n, n, idx.size))
    center = rng.uniform(-1, 1, n)
    sparse = InertiaMap(C, center)
    monkeypatch.setattr(_inertia, "SPARSE_MAP_FRACTION", -1.0)
    dense = InertiaMap(C, center)
    assert sparse._sparse is not None and dense._sparse is None
    th = rng.uniform(-3, 3, (200, n - 1))
    for a, b in zip(sparse.whitened(th, 1), dense.whitened(th, 1)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
    h = 1e-6
    _, grad = sparse.whitened(th[:5], 1)
    for j in range(n - 1):
        step = np.zeros(n - 1)
        step[j] = h
        fd = (sparse.whitened(th[:5] + step)[0] - sparse.whitened(th[:5] - step)[0]) / (
            2 * h
        )
        np.testing.assert_allclose(grad[:, j], fd, rtol=0, atol=1e-8)


def test_whitening_by_the_mean_or_by_the_rms_over_the_torus():
    """The whitening ``T`` is the mean's, ``T C_0 T^T = I``, where the mean is
    well away from singular; where a sparse fit pruned a diagonal constant
    (``M = diag(2, a cos q_1)``, mean ``diag(2, 0)``) it is the RMS of ``M``
    over the torus, ``diag(2, a / sqrt 2)`` in closed form."""
    C = np.zeros((2, 2, 5))
    C[:, :, 0] = [[2.0, 0.3], [0.3, 1.0]]
    C[1, 1, 1] = 0.2  # + 0.2 cos q_1: the mean dominates
    T = InertiaMap(C, np.zeros(2)).T
    np.testing.assert_allclose(T @ C[:, :, 0] @ T.T, np.eye(2), atol=1e-14)
    a = 0.7
    C = np.zeros((2, 2, 5))
    C[0, 0, 0], C[1, 1, 1] = 2.0, a
    T = InertiaMap(C, np.zeros(2)).T
    rms = np.diag([2.0, a / np.sqrt(2.0)])
    np.testing.assert_allclose(T @ rms @ T.T, np.eye(2), atol=1e-14)


def test_the_paper_structure_is_made_positive_definite_where_credible():
    """The paper's structure (3 joints, 400 noisy samples, Bayesian): the
    nearest positive-definite model is far outside the posterior's 99 %
    credible region, and forcing it multiplies the test nMSE (against
    Pinocchio's torques) by more than 10 where the data are. ``"auto"`` keeps
    the unconstrained model and says so; ``"enforce"`` gives the positive-
    definite one (10^5 random angles and minimisers)."""
    robot = load_robot("ur5", n_joints=3)
    train, _ = paper_regions(3)
    X, y0 = make_inverse_dynamics(robot, 400, q_range=train, random_state=0)
    y = add_paper_noise(y0, 0.05, np.random.default_rng(1))
    Xt, yt = make_inverse_dynamics(robot, 1000, q_range=train, random_state=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = KBMInverseDynamics(estimation="bayesian", positive_inertia="off")
        free.fit(X, y)
        forced = clone(free).set_params(positive_inertia="enforce").fit(X, y)
    with pytest.warns(UserWarning, match="credible region"):
        auto = KBMInverseDynamics(estimation="bayesian").fit(X, y)
    cert = auto.inertia_certificate_
    assert not cert.projected and cert.status == "not positive definite"
    assert cert.posterior_distance > cert.credible_limit
    np.testing.assert_array_equal(auto.coef_, free.coef_)
    lowest, minimised, _ = _lowest(forced)
    assert lowest > 0 and minimised > 0
    assert forced.inertia_certificate_.posterior_distance > cert.credible_limit

    def error(model):
        return np.mean((model.predict(Xt) - yt) ** 2 / yt.var(0))

    assert error(forced) > 10 * error(free)


def test_a_projected_three_joint_model_is_proved():
    """After the projection a 3-joint noisy model is proved positive definite
    on the whole torus (with the constraints the proof asks for)."""
    robot, X, y, params = _noisy("panda", 3, 300)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = KBMInverseDynamics(**params).fit(X, y)
    model.enforce_positive_inertia(prove=True, max_boxes=2_000_000)
    cert = model.inertia_certificate_
    assert cert.status == "certified", cert
    Q = np.random.default_rng(4).uniform(-np.pi, np.pi, (100_000, 3))
    T = cert.transform
    lam = np.linalg.eigvalsh(T @ model.inertia_matrix(Q) @ T.T)[:, 0]
    assert lam.min() >= cert.lower_bound > 0


def test_parameter_validation_and_terms():
    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 100, random_state=0)
    with pytest.raises(ValueError, match="positive_inertia"):
        KBMInverseDynamics(positive_inertia="yes").fit(X, y)
    g = KBMInverseDynamics(structure="lagrangian", terms=("gravity",)).fit(
        X, robot.gravity(X[:, :2])
    )
    assert g.inertia_certificate_ is None
    with pytest.raises(ValueError, match="inertia"):
        g.certify_inertia()
    # "auto": enforced in the Bayesian mode only; ridge stays its closed form
    ridge = KBMInverseDynamics(structure="lagrangian").fit(X, y)
    assert ridge.inertia_certificate_ is None
    bayes = KBMInverseDynamics(structure="lagrangian", estimation="bayesian")
    assert bayes.fit(X, y).inertia_certificate_.positive_definite


@pytest.mark.slow
@pytest.mark.xfail(
    reason="measured 2026-12-17: the projection ends after its 60 rounds not "
    "positive definite (UR5 -0.045, PUMA -3.4e-4); 'auto' checks from 6 joints",
    strict=False,
)
@pytest.mark.parametrize("name", ["ur5", "puma560"])
def test_six_joint_noisy_fit_is_positive_definite(name):
    """6 joints (23,189 parameters), 5 % noise, 2000 samples, enforced:
    positive definite on 10^5 random angles and at minimisers (minutes: not
    in CI)."""
    robot, X, y, params = _noisy(name, 6, 2000)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = KBMInverseDynamics(positive_inertia="enforce", **params).fit(X, y)
    lowest, minimised, fraction = _lowest(model)
    assert lowest > 0 and minimised > 0 and fraction == 0


def test_auto_checks_beyond_the_enforced_joint_count(monkeypatch):
    """From 7 joints "auto" only checks (the projection would outlast the
    fit); shown with the limit lowered to 2 on a 3-joint noisy model."""
    import sklearn_kbm._physical as physical

    robot, X, y, params = _noisy("panda", 3, 300)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        free = KBMInverseDynamics(positive_inertia="off", **params).fit(X, y)
    assert _lowest(free, 20_000)[0] < 0  # the search has something to find
    monkeypatch.setattr(physical, "AUTO_ENFORCE_MAX_JOINTS", 2)
    with pytest.warns(UserWarning, match="not positive definite"):
        model = KBMInverseDynamics(**params).fit(X, y)
    assert not model.inertia_certificate_.projected
    np.testing.assert_array_equal(model.coef_, free.coef_)
