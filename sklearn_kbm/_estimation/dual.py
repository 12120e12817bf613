"""The evidence iterations in sample space (the dual, or kernel, form).

The group-prior model of :mod:`.evidence` has the sample-space covariance

    C = I / beta + Phi diag(1 / lambda) Phi^T            (r x r, r rows)

and everything an evidence iteration needs follows from a Cholesky factor
``C = R^T R`` and the design, without the ``p x p`` normal equations
(Woodbury; Sylvester's determinant identity):

    u = C^-1 t,                w_k = phi_k^T u / lambda_k
    gamma_k = |R^-T phi_k|^2 / lambda_k
    log det(beta A + diag(lambda)) = sum_k log lambda_k + r log beta + log det C

with ``phi_k`` column ``k`` of ``Phi``. Its cost per iteration is
``2 r^2 p`` against ``p^3`` for the normal equations: the form of wide designs
(the 7-joint Lagrangian model has 134,022 columns). The design is read a chunk
of columns at a time, so that no copy of it is ever made.

The identities say that ``C`` is a kernel matrix: a group's term
``sum_{k in g} phi_k(x) phi_k(x') / lambda_g`` is a product of per-joint
kernels (user guide, "Seven joints").
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

__all__ = ["DUAL_CHUNK_BYTES", "SINGLE_MAX_SNR", "dual_step", "column_sq_norms"]

#: Columns of the design read at once (as a weighted copy) by the dual form.
DUAL_CHUNK_BYTES = 64 * 2**20

#: Largest signal-to-noise ratio of a row, ``beta * max_i (C_ii - 1 / beta)``,
#: at which :func:`dual_step` forms ``C`` and solves with its factor in single
#: precision (when it is given a single-precision copy of the design). Its
#: rounding perturbs ``C`` by at most about ``6e-8 r`` times this ratio
#: relative to ``C``'s smallest eigenvalue (8 % at 1,400 rows and the limit;
#: 5 % noise gives a ratio near 100, and rounding errors add up as ``sqrt(r)``,
#: not ``r``). Above it (nearly noise-free data) the step runs in double
#: precision.
SINGLE_MAX_SNR = 1e3


def _chunks(n_cols, n_rows):
    step = max(DUAL_CHUNK_BYTES // (8 * max(n_rows, 1)), 1)
    for a in range(0, n_cols, step):
        yield slice(a, min(a + step, n_cols))


def column_sq_norms(Phi: np.ndarray) -> np.ndarray:
    """``sum_i Phi[i, k]^2`` of every column, a chunk of columns at a time."""
    out = np.empty(Phi.shape[1])
    for sl in _chunks(Phi.shape[1], Phi.shape[0]):
        out[sl] = np.einsum("ij,ij->j", Phi[:, sl], Phi[:, sl])
    return out


def column_products(Phi: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``Phi^T t``, a chunk of columns at a time."""
    out = np.empty(Phi.shape[1])
    for sl in _chunks(Phi.shape[1], Phi.shape[0]):
        out[sl] = Phi[:, sl].T @ t
    return out


def _take(Phi, act, sl):
    """Columns ``act[sl]`` of ``Phi`` (a slice view where they are contiguous)."""
    cols = act[sl]
    if cols.size and cols[-1] - cols[0] == cols.size - 1:
        return Phi[:, cols[0] : cols[-1] + 1]
    return Phi[:, cols]


def sample_covariance(Phi, act, lam_act, beta):
    """``C = I / beta + Phi_act diag(1 / lam_act) Phi_act^T`` (shape (r, r)),
    each chunk's product in ``Phi``'s precision, their sum in double."""
    r = Phi.shape[0]
    C = np.zeros((r, r))
    for sl in _chunks(act.size, r):
        V = _take(Phi, act, sl) * (1.0 / np.sqrt(lam_act[sl])).astype(Phi.dtype)
        C += V @ V.T
    C.flat[:: r + 1] += 1.0 / beta
    return C


def row_snr(Phi, act, lam_act, beta):
    """``beta * max_i sum_k Phi[i, k]^2 / lam_k``: the largest signal-to-noise
    ratio of a row under the prior (one read of the design)."""
    power = np.zeros(Phi.shape[0])
    for sl in _chunks(act.size, Phi.shape[0]):
        P = _take(Phi, act, sl)
        power += (P * P) @ (1.0 / lam_act[sl]).astype(Phi.dtype)
    return beta * float(power.max(initial=0.0))


def cholesky_upper(C):
    """Upper factor ``R`` with ``C = R^T R``: Jacobi-scaled, with a relative
    jitter of at most 1e-8 where rounding makes ``C`` indefinite."""
    r = C.shape[0]
    d = 1.0 / np.sqrt(np.diag(C))
    for jitter in (0.0, 1e-12, 1e-10, 1e-8):
        Cs = C * d[:, None] * d[None, :]
        Cs.flat[:: r + 1] += jitter
        try:
            R = linalg.cholesky(Cs, lower=False, check_finite=False, overwrite_a=True)
            break
        except linalg.LinAlgError:
            if jitter == 1e-8:
                raise
    return R / d[None, :]


def dual_step(Phi, t, act, lam_act, beta, single=None):
    """One evidence step in sample space.

    Parameters
    ----------
    Phi : ndarray of shape (r, p)
        The design (not copied).
    t : ndarray of shape (r,)
        The target.
    act : ndarray of int
        Active columns (finite precision).
    lam_act : ndarray of shape (act.size,)
        Their prior precisions.
    beta : float
        Noise precision.
    single : ndarray of shape (r, p), dtype float32, or None
        A single-precision copy of ``Phi``. Where the rows' signal-to-noise
        ratio is at most ``SINGLE_MAX_SNR``, the step reads it instead of
        ``Phi`` (twice as fast): ``C`` is summed and factored in double
        precision, and the residual is ``|C^-1 t|^2 / beta^2``. For the
        screening of wide designs, whose results only choose candidates.

    Returns
    -------
    w : ndarray of shape (act.size,)
        Posterior mean of the active coefficients.
    gamma : ndarray of shape (act.size,)
        ``1 - lambda_k Sigma_kk``: how well the data determine each.
    logdet : float
        ``log det(beta Phi^T Phi + diag(lambda))`` over the active columns.
    rss : float
        ``|t - Phi w|^2``.
    R : ndarray of shape (r, r)
        Upper Cholesky factor of ``C``.
    """
    r = Phi.shape[0]
    low = single is not None and row_snr(single, act, lam_act, beta) <= SINGLE_MAX_SNR
    src = single if low else Phi
    R = cholesky_upper(sample_covariance(src, act, lam_act, beta))
    u = linalg.solve_triangular(R, t, trans="T", check_finite=False)
    u = linalg.solve_triangular(R, u, check_finite=False)
    Rd = R.astype(src.dtype, copy=False)
    ud = u.astype(src.dtype, copy=False)
    w = np.empty(act.size)
    gamma = np.empty(act.size)
    fit = np.zeros(r)
    for sl in _chunks(act.size, r):
        P = _take(src, act, sl)
        w[sl] = (P.T @ ud) / lam_act[sl]
        if not low:
            fit += P @ w[sl]
        Z = linalg.solve_triangular(Rd, P, trans="T", check_finite=False)
        gamma[sl] = np.einsum("ij,ij->j", Z, Z, dtype=np.float64) / lam_act[sl]
    logdet = (
        np.sum(np.log(lam_act))
        + r * np.log(beta)
        + 2.0 * np.sum(np.log(np.abs(np.diag(R))))
    )
    # t - Phi w = u / beta; from the design where C is ill-conditioned
    rss = float(u @ u) / beta**2 if low else float(np.sum((t - fit) ** 2))
    return w, gamma, logdet, rss, R


def screen_candidates(
    coef: np.ndarray,
    groups: np.ndarray,
    group_precision: np.ndarray,
    max_columns: int,
    *,
    energy: float = 1.0 - 1e-12,
    group_share: float = 1.0,
) -> np.ndarray:
    """Columns of the groups that carry the posterior mean of a screening fit.

    The groups whose precision is finite are ranked by the energy
    ``sum_{k in g} w_k^2`` of their posterior mean and taken in that order
    until they hold ``energy`` of the total or ``group_share`` of
    ``max_columns``; a group that would exceed them gives its largest
    coefficients to fill them. The rest of ``max_columns`` goes to the
    largest ``|w_k|`` of the other columns, whatever their group.

    Parameters
    ----------
    coef : ndarray of shape (p,)
        Posterior mean of the screening fit.
    groups : ndarray of int, shape (p,)
        Group of each column.
    group_precision : ndarray of shape (n_groups,)
        Its prior precisions (``inf``: pruned).
    max_columns : int
        Most columns returned.
    energy : float
        Fraction of the energy of ``coef`` the groups taken must hold.
    group_share : float, default=1.0
        Fraction of ``max_columns`` taken as whole groups.

    Returns
    -------
    columns : ndarray of int
        Sorted column indices.
    """
    by_groups = _whole_groups(
        coef, groups, group_precision, int(round(group_share * max_columns)), energy
    )
    rest = max_columns - by_groups.size
    if rest <= 0 or group_share >= 1.0:
        return by_groups
    live = np.isfinite(group_precision[groups]) & (coef != 0)
    live[by_groups] = False
    idx = np.flatnonzero(live)
    extra = idx[np.argsort(-np.abs(coef[idx]), kind="stable")[:rest]]
    return np.union1d(by_groups, extra)


def _whole_groups(coef, groups, group_precision, max_columns, energy):
    n_groups = group_precision.size
    gv = np.bincount(groups, weights=coef**2, minlength=n_groups)
    gv[~np.isfinite(group_precision)] = 0.0
    sizes = np.bincount(groups, minlength=n_groups)
    order = [g for g in np.argsort(-gv, kind="stable") if gv[g] > 0]
    total = gv.sum()
    taken, n_cols, acc, part = [], 0, 0.0, np.zeros(0, dtype=int)
    for g in order:
        if acc >= energy * total or n_cols >= max_columns:
            break
        if n_cols + sizes[g] > max_columns:
            cols = np.flatnonzero(groups == g)
            keep = np.argsort(-np.abs(coef[cols]), kind="stable")[
                : max_columns - n_cols
            ]
            part = cols[keep]
            break
        taken.append(g)
        n_cols += sizes[g]
        acc += gv[g]
    cols = np.concatenate([np.flatnonzero(np.isin(groups, taken)), part])
    return np.sort(cols)
