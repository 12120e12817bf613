"""The Bayesian fit of designs too wide for their normal equations (7 joints):
the sample-space evidence step against the dense formulas, the two-stage fit
against the dense fit where both run (3 and 4 joints, the switch to the wide
path lowered), and the model it gives against Pinocchio."""

import pickle
from io import BytesIO as io_bytes

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.model_selection import GridSearchCV
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer

import sklearn_kbm._fit as fit_module
import sklearn_kbm._wide as wide_module
from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm._estimation.dual import dual_step, screen_candidates
from sklearn_kbm._estimation.evidence import evidence_maximisation
from sklearn_kbm.datasets import (
    add_paper_noise,
    load_robot,
    make_inverse_dynamics,
    paper_regions,
)


def _design(n_joints, m, noise, seed=1):
    robot = load_robot("puma560", n_joints=n_joints)
    train, _ = paper_regions(n_joints)
    X, y0 = make_inverse_dynamics(robot, m, q_range=train, random_state=seed)
    y = add_paper_noise(y0, noise, np.random.default_rng(seed + 1)) if noise else y0
    est = KBMInverseDynamics(structure="lagrangian", estimation="bayesian")
    est._validate_params()
    Xv, Y = est._validate_Xy(X, y, reset=True)
    est._setup(Xv, Y, y_range=(Y.min(0), Y.max(0)))
    Phi, T = est._weighted_rows(Xv, Y, basis="fourier")
    return Phi, T[:, 0], est._structure.column_layout.groups("block+joints+order")


@pytest.mark.parametrize("n_joints, m", [(3, 60), (4, 100)])
def test_dual_step_equals_the_dense_formulas(n_joints, m):
    """One evidence step in sample space against the posterior computed from
    the p x p precision (numpy's solve, inverse and log-determinant): the
    4-joint design has fewer rows (400) than columns (666). The precisions are
    within a decade of the mean column norm (posterior precision conditioned
    to about 2e3: both forms then agree to rounding)."""
    Phi, t, groups = _design(n_joints, m, 0.05)
    rng = np.random.default_rng(0)
    scale = np.mean(np.sum(Phi**2, axis=0))
    lam = scale * 10.0 ** rng.uniform(-1, 1, groups.max() + 1)
    act = np.flatnonzero(rng.uniform(size=Phi.shape[1]) < 0.8)  # a pruned fifth
    lam_act, beta = lam[groups[act]], 3.0
    w, gamma, logdet, rss, R = dual_step(Phi, t, act, lam_act, beta)
    Pa = Phi[:, act]
    P = beta * Pa.T @ Pa + np.diag(lam_act)
    w_ref = np.linalg.solve(P, beta * Pa.T @ t)
    assert_allclose(w, w_ref, atol=1e-11 * np.abs(w_ref).max())
    assert_allclose(gamma, 1.0 - lam_act * np.diag(np.linalg.inv(P)), atol=1e-12)
    assert_allclose(logdet, np.linalg.slogdet(P)[1], rtol=1e-13)
    assert_allclose(rss, np.sum((t - Pa @ w_ref) ** 2), rtol=1e-10)
    C = np.eye(t.size) / beta + (Pa / lam_act) @ Pa.T
    assert_allclose(R.T @ R, C, rtol=1e-12, atol=1e-12 * np.abs(C).max())


def test_single_precision_step_on_noisy_data_and_its_fallback():
    """The screening's single-precision step against the double-precision one
    (which equals the dense formulas, above): on 5 % noise the rows'
    signal-to-noise ratio is below ``SINGLE_MAX_SNR``, and the mean, the
    gammas and the residual agree to single precision's rounding times the
    conditioning (measured 4e-6 on the mean, 5e-7 on the gammas); where the ratio is higher (the noise precision
    of nearly noise-free data) the step reads the double-precision design and
    gives the double-precision results exactly."""
    from sklearn_kbm._estimation import dual

    Phi, t, groups = _design(4, 100, 0.05)
    rng = np.random.default_rng(0)
    scale = np.mean(np.sum(Phi**2, axis=0))
    lam_act = scale * 10.0 ** rng.uniform(0, 2, groups.max() + 1)[groups]
    act = np.arange(Phi.shape[1])
    Phi32 = Phi.astype(np.float32)
    beta = 1.0 / np.var(t)
    # precisions scaled to a ratio of 100 (the 5 % noise of the paper gives
    # about that)
    lam_act *= dual.row_snr(Phi, act, lam_act, beta) / 100.0
    snr = dual.row_snr(Phi, act, lam_act, beta)
    assert_allclose(snr, 100.0)
    ref = dual_step(Phi, t, act, lam_act, beta)
    low = dual_step(Phi, t, act, lam_act, beta, Phi32)
    assert not np.array_equal(low[0], ref[0])  # it did run in single precision
    assert_allclose(low[0], ref[0], rtol=0, atol=3e-5 * np.abs(ref[0]).max())
    assert_allclose(low[1], ref[1], rtol=0, atol=5e-6)
    assert_allclose(low[2], ref[2], rtol=1e-7)
    assert_allclose(low[3], ref[3], rtol=1e-8)
    high = 10 * dual.SINGLE_MAX_SNR / snr * beta
    ref = dual_step(Phi, t, act, lam_act, high)
    same = dual_step(Phi, t, act, lam_act, high, Phi32)
    for a, b in zip(ref, same):
        assert np.array_equal(a, b)


def test_dual_evidence_iterations_equal_the_dense_ones():
    """The whole evidence maximisation, in sample space and from the normal
    equations, on a 4-joint design with fewer rows than columns: the same
    scores, precisions and posterior mean (the fixed-point iterations amplify
    rounding, hence a few iterations)."""
    Phi, t, groups = _design(4, 100, 0.05)
    kw = dict(max_iter=6, tol=0.0)
    dense = evidence_maximisation(Phi.T @ Phi, Phi.T @ t, t @ t, t.size, groups, **kw)
    dual = evidence_maximisation(
        None, None, t @ t, t.size, groups, design=(Phi, t), **kw
    )
    assert dense.n_iter == dual.n_iter == 6
    assert_allclose(dual.scores, dense.scores, rtol=1e-10)
    assert_allclose(dual.noise_precision, dense.noise_precision, rtol=1e-8)
    finite = np.isfinite(dense.group_precision)
    assert np.array_equal(finite, np.isfinite(dual.group_precision))
    # the groups the data determine; those on their way to pruning (precision
    # 1e11 and more, coefficients below 1e-5) are as ill-conditioned as their
    # coefficients are small
    kept = finite & (dense.group_precision < 1e8)
    assert kept.sum() > 10
    assert_allclose(dual.group_precision[kept], dense.group_precision[kept], rtol=1e-7)
    assert_allclose(
        np.log(dual.group_precision[finite]),
        np.log(dense.group_precision[finite]),
        atol=1e-3,
    )
    assert_allclose(dual.coef, dense.coef, atol=1e-7 * np.abs(dense.coef).max())


def test_screen_candidates_takes_the_groups_by_energy():
    groups = np.array([0, 0, 1, 1, 1, 2, 3, 3])
    coef = np.array([3.0, 4.0, 0.1, 0.0, 0.0, 2.0, 1.0, 1.5])
    lam = np.array([1.0, 1.0, 1.0, np.inf])
    # energies: g0 25, g2 4, g1 0.01, g3 pruned
    assert screen_candidates(coef, groups, lam, 10).tolist() == [0, 1, 2, 3, 4, 5]
    cols = screen_candidates(coef, groups, lam, 10, energy=0.9)
    assert cols.tolist() == [0, 1, 5]  # 25 + 4 of 29.01 > 0.9
    # a group larger than the room left gives its largest coefficients
    assert screen_candidates(coef, groups, lam, 4).tolist() == [0, 1, 2, 5]
    assert screen_candidates(coef, groups, lam, 1).tolist() == [1]


def test_screen_candidates_gives_a_share_to_single_columns():
    """With ``group_share``, whole groups fill only that share of the budget;
    the rest are the largest single coefficients of the other columns (never
    of pruned groups, never zeros)."""
    groups = np.array([0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 3])
    coef = np.array([3.0, 0.1, 0.1, 0.1, 2.0, 0.0, 0.2, 0.05, 0.5, 0.4, 9.0])
    lam = np.array([1.0, 1.0, 1.0, np.inf])
    # energies: g0 9.03, g1 4.0425, g2 0.41; g3 pruned (its 9.0 never taken)
    assert screen_candidates(coef, groups, lam, 6).tolist() == [0, 1, 2, 3, 4, 6]
    half = screen_candidates(coef, groups, lam, 6, group_share=0.5)
    # group 0 would exceed 3 columns: its largest three, then columns 4, 8, 9
    assert half.tolist() == [0, 1, 2, 4, 8, 9]
    # a share that holds every live group takes them whole (zeros included),
    # and nothing of the pruned one
    wide = screen_candidates(coef, groups, lam, 20, group_share=0.5)
    assert wide.tolist() == list(range(10))


@pytest.fixture
def wide(monkeypatch):
    """The two-stage path for every Bayesian fit of more than 50 parameters."""
    monkeypatch.setattr(fit_module, "wide_params", lambda: 50)

    def set_screen(rows):
        monkeypatch.setattr(wide_module, "SCREEN_ROWS", rows)

    return set_screen


def _robot_data(n_joints, m, noise, seed):
    robot = load_robot("puma560", n_joints=n_joints)
    train, test = paper_regions(n_joints)
    X, y0 = make_inverse_dynamics(robot, m, q_range=train, random_state=seed)
    y = add_paper_noise(y0, noise, np.random.default_rng(seed + 1)) if noise else y0
    Xt, yt = make_inverse_dynamics(robot, 300, q_range=test, random_state=seed + 2)
    return robot, X, y, Xt, yt


@pytest.mark.parametrize(
    "chain",
    [{}, dict(basis="fourier", serial_chain_columns=True, positive_inertia="off")],
    ids=["full", "serial_chain"],
)
def test_two_stage_fit_matches_the_dense_fit(wide, monkeypatch, chain):
    """Screening on all the samples, then the posterior: the dense fit's
    predictions and standard deviations, 3 joints, 5 % noise; also on the
    84 columns of a serial chain (``serial_chain_columns=True``)."""
    _, X, y, Xt, _ = _robot_data(3, 300, 0.05, 3)
    kw = dict(structure="lagrangian", estimation="bayesian", tol=1e-9, max_iter=1000)
    kw.update(chain)
    wide(10**6)
    two = KBMInverseDynamics(**kw).fit(X, y)
    assert two.n_params_ == (84 if chain else 112)
    assert two._posterior[0].active.size <= two.n_params_
    monkeypatch.setattr(fit_module, "wide_params", lambda: 10**9)
    dense = KBMInverseDynamics(**kw).fit(X, y)
    p2, s2 = two.predict(Xt, return_std=True)
    pd, sd = dense.predict(Xt, return_std=True)
    assert_allclose(p2, pd, atol=1e-3 * np.abs(pd).max())
    assert_allclose(s2, sd, rtol=2e-2)
    assert_allclose(two.alpha_, dense.alpha_, rtol=1e-2)


def test_two_stage_fit_is_exact_noise_free_from_an_underdetermined_screen(wide):
    """Noise-free 3-joint PUMA: screened on 25 samples (75 rows for 112
    parameters), the posterior on all 200 samples is exact to rounding against
    Pinocchio, torques and inertia matrix, in extrapolation."""
    robot, X, y, Xt, yt = _robot_data(3, 200, 0.0, 5)
    wide(75)
    model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian").fit(X, y)
    assert_allclose(model.predict(Xt), yt, atol=1e-8 * np.abs(yt).max())
    q = Xt[:20, :3]
    M = model.inertia_matrix(q)
    assert_allclose(M, robot.inertia_matrix(q), atol=1e-8 * np.abs(M).max())


def test_two_stage_model_in_pipelines_search_and_pickle(wide):
    wide(60)
    _, X, y, Xt, _ = _robot_data(3, 120, 0.05, 7)
    pipe = make_pipeline(
        FunctionTransformer(),
        KBMInverseDynamics(structure="lagrangian", estimation="bayesian"),
    )
    search = GridSearchCV(
        pipe,
        {"kbminversedynamics__prior_groups": ["block+joints+order", "block"]},
        cv=2,
    ).fit(X, y)
    model = search.best_estimator_[-1]
    p, s = model.predict(Xt, return_std=True)
    clone = pickle.loads(pickle.dumps(model))
    p2, s2 = clone.predict(Xt, return_std=True)
    assert np.array_equal(p, p2) and np.array_equal(s, s2)
    assert np.all(s > 0)
    pytest.importorskip("skops")
    from sklearn_kbm import io

    buf = io_bytes()
    io.dump(model, buf)
    buf.seek(0)
    p3, s3 = io.load(buf).predict(Xt, return_std=True)
    assert np.array_equal(p, p3) and np.array_equal(s, s3)


def test_seven_joint_batches_say_the_bayesian_fit_needs_fit():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (50, 21))
    y = rng.normal(size=(50, 7))
    model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian")
    with pytest.raises(ValueError, match="runs it in sample space"):
        model.fit_batches([(X, y)])


def test_the_screening_is_refused_above_the_limit(monkeypatch):
    monkeypatch.setattr(fit_module, "FIT_MAX_BYTES", 8 * 100 * 100)
    _, X, y, _, _ = _robot_data(3, 50, 0.0, 1)
    with pytest.raises(ValueError, match=r"screens its columns in sample space"):
        KBMInverseDynamics(structure="lagrangian", estimation="bayesian").fit(X, y)


@pytest.mark.parametrize("friction", [(), ("viscous", "coulomb")])
@pytest.mark.parametrize("basis", ["fourier", "bezier"])
def test_regressor_of_some_columns_is_those_columns_of_the_regressor(friction, basis):
    """The regressor computed for a sorted subset of columns (the design of a
    sparse model) against the same columns of the whole regressor, for every
    part of the torque."""
    from sklearn_kbm._lagrangian import LagrangianLayout, lagrangian_regressor

    rng = np.random.default_rng(4)
    layout = LagrangianLayout(4, friction=friction)
    Q, Qd, Qdd = rng.uniform(-2, 2, (3, 6, 4))
    cols = np.sort(rng.choice(layout.n_params, 60, replace=False))
    kw = dict(basis=basis, gamma=-0.5, center=0.3)
    for terms in [("inertia",), ("coriolis",), ("gravity",), friction]:
        full = lagrangian_regressor(Q, Qd, Qdd, layout, terms=terms, **kw)
        part = lagrangian_regressor(Q, Qd, Qdd, layout, terms=terms, columns=cols, **kw)
        assert part.shape == (6, 4, 60)
        assert_allclose(part, full[:, :, cols], rtol=1e-14, atol=1e-14)


def test_standard_deviations_from_the_posterior_columns_alone(wide, monkeypatch):
    """A sparse posterior's standard deviations from the design of its
    columns only: those of the whole design."""
    import sklearn_kbm._base as base

    wide(60)
    _, X, y, Xt, _ = _robot_data(3, 150, 0.05, 11)
    model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian").fit(X, y)
    monkeypatch.setattr(base, "SPARSE_STD_FRACTION", 1.0)
    s_sub = model._predict_std(Xt)
    monkeypatch.setattr(base, "SPARSE_STD_FRACTION", 0.0)
    s_full = model._predict_std(Xt)
    assert_allclose(s_sub, s_full, rtol=1e-12)


def test_seven_joint_predict_of_a_batch_agrees_with_the_design():
    """At 7 joints ``predict`` of any batch goes through the model's evaluator
    (the design of one sample has 7 x 134,022 entries): the same torques as
    the design, on a model with every coefficient non-zero (NLMS steps)."""
    rng = np.random.default_rng(2)
    X = np.hstack([rng.uniform(-2, 2, (40, 7)), rng.uniform(-1, 1, (40, 14))])
    y = rng.normal(size=(40, 7))
    model = KBMInverseDynamics(structure="lagrangian", incremental="nlms")
    model.partial_fit(X[:3], y[:3])
    assert model._structure.evaluator_batch_rows
    tau = model.predict(X)
    ref = model._structure.predict(X[:20], model.coef_)
    assert_allclose(tau[:20], ref, atol=1e-10 * np.abs(ref).max())


def test_two_stage_fit_of_the_paper_structure(wide, monkeypatch):
    """One design, one output per joint (2 joints, 34 columns): every output
    screened and given its posterior; the dense fit's predictions, noise-free
    exact."""
    monkeypatch.setattr(fit_module, "wide_params", lambda: 20)
    wide(10**6)
    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 200, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 100, random_state=1)
    model = KBMInverseDynamics(estimation="bayesian").fit(X, y)
    assert len(model._posterior) == 2 and model.alpha_.shape == (2,)
    assert_allclose(model.predict(Xt), yt, atol=1e-8 * np.abs(yt).max())
    p, s = model.predict(Xt, return_std=True)
    assert s.shape == yt.shape and np.all(s > 0)


def _nmse(model, Xt, yt):
    return float(np.mean(np.mean((model.predict(Xt) - yt) ** 2, 0) / np.var(yt, 0)))


def test_a_second_screening_of_the_residual_adds_what_the_first_missed(
    wide, monkeypatch
):
    """4-joint PUMA, 1000 samples, screening on 100 samples and at most 250
    candidates: a second round (the posterior's residual screened on other
    samples) brings the noise-free fit 100x closer to Pinocchio's torques
    inside the training region and the noisy one to within 25 % of the dense
    fit's nMSE, where one round stays further."""
    wide(400)
    monkeypatch.setattr(wide_module, "WIDE_CANDIDATES_MAX", 250)
    kw = dict(structure="lagrangian", estimation="bayesian")
    robot = load_robot("puma560", n_joints=4)
    train, _ = paper_regions(4)
    X, y0 = make_inverse_dynamics(robot, 1000, q_range=train, random_state=1)
    Xt, yt = make_inverse_dynamics(robot, 1000, q_range=train, random_state=3)
    y = add_paper_noise(y0, 0.05, np.random.default_rng(2))

    def by_rounds(targets):
        errors = {}
        for rounds in (1, 2):
            monkeypatch.setattr(wide_module, "WIDE_ROUNDS", rounds)
            errors[rounds] = _nmse(KBMInverseDynamics(**kw).fit(X, targets), Xt, yt)
        return errors

    exact = by_rounds(y0)
    assert exact[2] < exact[1] / 100, exact
    noisy = by_rounds(y)
    monkeypatch.setattr(fit_module, "wide_params", lambda: 10**9)
    dense = _nmse(KBMInverseDynamics(**kw).fit(X, y), Xt, yt)
    assert noisy[2] < 1.25 * dense < noisy[1]


def test_later_screening_subsets_are_spread_and_new():
    """The second round's subset: the first's size (less the one past the
    end), evenly spread, none of the first's (half a spacing later)."""
    first = wide_module.screening_samples(2000, 7)
    later = wide_module.screening_samples(2000, 7, offset=0.5)
    assert first.size == wide_module.SCREEN_ROWS // 7 == later.size + 1
    assert np.intersect1d(first, later).size == 0
    spacing = 1999 / (first.size - 1)
    assert np.diff(later).max() <= spacing + 1
    assert later.min() >= 0 and later.max() <= 1999
