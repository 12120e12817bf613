"""KBMInverseDynamics(structure="lagrangian") against Pinocchio."""

import numpy as np
import pytest

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm._estimation._linalg import gram
from sklearn_kbm._lagrangian import LagrangianLayout
from sklearn_kbm.datasets import figure_eight, load_robot, make_inverse_dynamics


def _lag(**kw):
    return KBMInverseDynamics(structure="lagrangian", **kw)


def test_parameter_counts():
    # user guide, the Lagrangian structure: 666, 3953, 23189 shared parameters for 4, 5, 6 joints
    assert [LagrangianLayout(n).n_params for n in (4, 5, 6)] == [666, 3953, 23189]
    # closed form: sum over a of (n - a) 5^(n-1-a), plus 3^n - 1
    for n in range(1, 7):
        expected = sum((n - a) * 5 ** (n - 1 - a) for a in range(n)) + 3**n - 1
        assert LagrangianLayout(n).n_params == expected
    assert LagrangianLayout(3, friction=("viscous", "coulomb")).n_params == 112 + 9


@pytest.mark.parametrize(
    "name, n",
    [
        ("puma560", 2),
        ("puma560", 3),
        ("puma560", 4),
        ("ur5", 3),
        ("ur5", 4),
        ("panda", 4),
        ("z1", 4),
        ("double_pendulum", 2),
    ],
)
@pytest.mark.parametrize("basis", ["bezier", "fourier"])
def test_exact_from_few_samples(name, n, basis):
    robot = load_robot(name, n_joints=n)
    p = LagrangianLayout(n).n_params
    m = int(1.2 * p / n)  # at most 1.2 x (parameters / n) samples
    X, y = make_inverse_dynamics(robot, m, random_state=0)
    Xt, yt = make_inverse_dynamics(
        robot, 500, qd_range=3.0, qdd_range=6.0, random_state=1
    )
    model = _lag(basis=basis).fit(X, y)
    assert model.n_params_ == p and model.coef_.shape == (p,)
    pred = model.predict(Xt)
    assert np.abs(pred - yt).max() / np.abs(yt).max() < 1e-9
    # the components equal Pinocchio's, M symmetric positive definite
    q, qd = Xt[:50, :n], Xt[:50, n : 2 * n]
    M = model.inertia_matrix(q)
    scale = np.abs(yt).max()
    assert np.array_equal(M, np.transpose(M, (0, 2, 1)))
    assert np.all(np.linalg.eigvalsh(M) > 0)
    assert np.abs(M - robot.inertia_matrix(q)).max() < 1e-9 * max(1, scale)
    assert np.abs(model.gravity(q) - robot.gravity(q)).max() < 1e-9 * scale
    assert np.abs(model.coriolis(q, qd) - robot.coriolis(q, qd)).max() < 1e-9 * scale


def test_far_fewer_samples_than_the_paper_structure():
    """200 samples: the Lagrangian model is exact, the paper's (1831 unknowns
    per joint) is not even determined."""
    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(robot, 200, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=1)
    lag = _lag().fit(X, y)
    assert np.abs(lag.predict(Xt) - yt).max() < 1e-8
    with pytest.warns(UserWarning, match="at least 1831 samples"):
        paper = KBMInverseDynamics().fit(X, y)
    assert np.abs(paper.predict(Xt) - yt).max() > 1e-2


def test_friction_learned_exactly():
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 120, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=1)
    exact = _lag(friction=True).fit(X, y)
    assert np.abs(exact.predict(Xt) - yt).max() / np.abs(yt).max() < 1e-9
    qd = Xt[:, 3:6]
    assert np.abs(exact.friction_torque(qd) - robot.friction_torque(qd)).max() < 1e-9
    rigid = _lag(friction=False).fit(X, y)
    assert np.abs(rigid.predict(Xt) - yt).max() > 1e-2
    # viscous only cannot explain Coulomb friction, and vice versa
    for part in ("viscous", "coulomb"):
        m = _lag(friction=part).fit(X, y)
        assert np.abs(m.predict(Xt) - yt).max() > 1e-3
    # the paper structure with friction columns is exact too
    Xp, yp = make_inverse_dynamics(robot, 600, random_state=2)
    paper = KBMInverseDynamics(friction=True).fit(Xp, yp)
    assert np.abs(paper.predict(Xt) - yt).max() / np.abs(yt).max() < 1e-9


def test_row_weighting_rescues_the_small_joint():
    """5 % noise, 4-joint PUMA, 2000 samples: joint 4 (torques ~0.01 N m next to
    ~30 N m on joint 2) is learned below its noise level only with weighting."""
    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(robot, 2000, noise=0.05, random_state=0)
    _, y0 = make_inverse_dynamics(robot, 2000, random_state=0)
    sigma = 0.05 * (y0.max(0) - y0.min(0))
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=1)

    def rmse(model):
        return np.sqrt(np.mean((model.predict(Xt) - yt) ** 2, axis=0))

    weighted = _lag(basis="fourier", output_weights="auto").fit(X, y)
    plain = _lag(basis="fourier", output_weights=None).fit(X, y)
    assert np.allclose(
        weighted.output_weights_ * (y.max(0) - y.min(0)), (y.max(0) - y.min(0)).max()
    )
    assert rmse(weighted)[3] < sigma[3]
    assert rmse(plain)[3] > 10 * sigma[3]
    # explicit weights equal to "auto"'s give the same model
    given = _lag(basis="fourier", output_weights=weighted.output_weights_).fit(X, y)
    assert np.allclose(given.coef_, weighted.coef_)
    with pytest.raises(ValueError, match="output_weights"):
        _lag(output_weights=[1.0, 2.0]).fit(X, y)


def test_chunked_fit_equals_one_shot():
    robot = load_robot("ur5", n_joints=3)
    X, y = make_inverse_dynamics(robot, 300, noise=0.01, random_state=0)
    w = np.array([1.0, 2.0, 5.0])
    one = _lag(output_weights=w, solver="lstsq").fit(X, y)
    normal = _lag(output_weights=w, solver="normal").fit(X, y)
    blocks = [(X[a : a + 70], y[a : a + 70]) for a in range(0, 300, 70)]
    chunked = _lag(output_weights=w).fit_batches(iter(blocks))
    for other in (normal, chunked):
        assert np.abs(other.coef_ - one.coef_).max() < 1e-8 * np.abs(one.coef_).max()
    # with a ridge penalty and GCV too
    one = _lag(output_weights=w, alpha="auto", solver="lstsq").fit(X, y)
    chunked = _lag(output_weights=w, alpha="auto").fit_batches(blocks)
    assert np.isclose(chunked.alpha_, one.alpha_)
    assert np.abs(chunked.coef_ - one.coef_).max() < 1e-6 * np.abs(one.coef_).max()
    assert chunked.n_samples_seen_ == 300


def test_wide_gram_matrix_does_not_crash():
    """>= 16,000 columns: the width at which OpenBLAS's syrk crashes here."""
    rng = np.random.default_rng(0)
    Phi = rng.normal(size=(12, 16_400))
    A = gram(Phi)
    assert A.shape == (16_400, 16_400)
    idx = rng.integers(0, 16_400, size=(200, 2))
    expected = np.einsum("ri,ri->i", Phi[:, idx[:, 0]], Phi[:, idx[:, 1]])
    assert np.allclose(A[idx[:, 0], idx[:, 1]], expected, rtol=1e-12, atol=1e-12)
    assert np.allclose(A[idx[:, 0], idx[:, 1]], A[idx[:, 1], idx[:, 0]])


@pytest.mark.parametrize("rule", ["nlms", "rls"])
def test_incremental_tool_adaptation(rule):
    robot = load_robot("puma560", n_joints=4)
    tool = load_robot("puma560", n_joints=4, payload=dict(mass=2.5, com=[0.2, 0, 0]))
    X, y = make_inverse_dynamics(robot, 250, random_state=0)
    model = _lag(incremental=rule, learning_rate=0.5, rls_init=10.0).fit(X, y)
    _, Xf, yf = figure_eight(tool)
    Xtr, ytr, Xte, yte = Xf[::2], yf[::2], Xf[1::2], yf[1::2]

    def rmse():
        return np.sqrt(np.mean((model.predict(Xte) - yte) ** 2))

    start = rmse()
    errors = []
    for _ in range(3):
        model.partial_fit(Xtr, ytr)
        errors.append(rmse())
    assert errors[-1] < 0.5 * start
    if rule == "rls":
        # RLS is ahead of NLMS after every pass; one pass of RLS beats two of
        # NLMS (NLMS steps in Fourier coordinates, so it is not far behind)
        nlms = _lag(incremental="nlms", learning_rate=0.5).fit(X, y)
        nl = []
        for _ in range(3):
            nlms.partial_fit(Xtr, ytr)
            nl.append(np.sqrt(np.mean((nlms.predict(Xte) - yte) ** 2)))
        assert all(r < e for r, e in zip(errors, nl))
        assert errors[0] < nl[1]


def test_rls_from_scratch_equals_ridge():
    robot = load_robot("ur5", n_joints=2)
    X, y = make_inverse_dynamics(robot, 40, random_state=0)
    c = 1e4
    rls = _lag(incremental="rls", rls_init=c, output_weights=None).partial_fit(X, y)
    ridge = _lag(alpha=1 / c, output_weights=None, solver="lstsq").fit(X, y)
    assert np.abs(rls.coef_ - ridge.coef_).max() < 1e-7 * np.abs(ridge.coef_).max()


@pytest.mark.parametrize("path", ["blocks", "one call", "one call, unaligned"])
def test_blocked_cholesky_equals_lapack(path, monkeypatch):
    from scipy import linalg

    from sklearn_kbm._estimation import _linalg
    from sklearn_kbm._estimation._linalg import blocked_cholesky

    if path == "blocks":
        monkeypatch.setattr(_linalg, "POTRF_MAX", 0)
    rng = np.random.default_rng(0)
    G = rng.normal(size=(700, 600))
    A = G.T @ G
    M = np.triu(A)  # reads the upper triangle only
    if path.endswith("unaligned"):  # f2py cannot work in place: copied back
        buf = np.zeros(M.nbytes + 1, dtype=np.uint8)
        M2 = np.ndarray(M.shape, dtype=float, buffer=buf, offset=1)
        M2[...] = M
        assert not M2.flags.aligned
        M = M2
    U = blocked_cholesky(M, block=128)
    assert np.shares_memory(U, M)
    assert np.allclose(U, linalg.cholesky(A), rtol=0, atol=1e-10 * np.abs(A).max())
    assert np.abs(np.tril(U, -1)).max() == 0
    # zero_lower=False keeps the strict lower triangle (a backup of A there)
    B = A.copy()
    U = blocked_cholesky(B, block=128, zero_lower=False)
    assert np.array_equal(np.tril(U, -1), np.tril(A, -1))
    assert np.allclose(np.triu(U), linalg.cholesky(A), atol=1e-10 * np.abs(A).max())


@pytest.mark.parametrize("structure", ["paper", "lagrangian"])
def test_refit_with_another_joint_count(structure):
    """fit resets: a model fitted on 3 joints can be refitted on 2."""
    model = KBMInverseDynamics(structure=structure)
    for n in (3, 2):
        robot = load_robot("ur5", n_joints=n)
        X, y = make_inverse_dynamics(robot, 300, random_state=0)
        Xt, yt = make_inverse_dynamics(robot, 50, random_state=1)
        model.fit(X, y)
        assert model.n_joints_ == n
        assert np.abs(model.predict(Xt) - yt).max() < 1e-8
