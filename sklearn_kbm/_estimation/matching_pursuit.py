"""Sparse least squares: orthogonal matching pursuit on the normal equations,
stopped by an information criterion.

Greedy forward selection (OMP): at each step the column most correlated with
the residual, ``argmax_k |Phi_k^T (t - Phi w)| / |Phi_k|``, joins the support
and ``w`` is the least-squares solution on the support, kept by a Cholesky
factor updated one column at a time. Everything comes from ``A = Phi^T Phi``,
``b = Phi^T t`` and ``t^T t`` (as scikit-learn's ``orthogonal_mp_gram``), so the
design is never needed whole and one Gram matrix serves every output.

The number of terms needs no test data: the path is scored by the Bayesian
(``"bic"``, ``r log(RSS/r) + k log r``) or Akaike (``"aic"``, ``... + 2 k``)
criterion and the support of least score is kept; the path stops early once the
criterion has not improved for ``patience`` steps. Written here rather than
taken from scikit-learn because the path is scored without storing it, and the
search stops early, which matters with tens of thousands of columns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

__all__ = ["SparseResult", "omp_information_criterion", "pursuit_per_output"]

#: Residual sums of squares below this fraction of ``t^T t`` are rounding:
#: ``t^T t - b_S^T w_S`` cancels to about this level.
RSS_FLOOR = 1e-14

#: Columns whose part orthogonal to the support is below this fraction of
#: their norm are linearly dependent on the support and never selected.
DEPENDENCE_TOL = 1e-10


@dataclass
class SparseResult:
    coef: np.ndarray
    support: np.ndarray
    scores: np.ndarray
    n_iter: int
    path: np.ndarray  # columns in the order of selection


def omp_information_criterion(
    A: np.ndarray,
    b: np.ndarray,
    yy: float,
    n_rows: int,
    *,
    max_terms: int | None = None,
    criterion: str = "bic",
    patience: int | None = None,
    patience_factor: float = 0.5,
) -> SparseResult:
    """OMP path on ``(A, b)`` scored by an information criterion.

    Parameters
    ----------
    A : ndarray of shape (p, p)
        Symmetric ``Phi^T Phi`` (both triangles).
    b : ndarray of shape (p,)
    yy : float
        ``t^T t``.
    n_rows : int
        Rows ``r`` of the design.
    max_terms : int or None
        Longest path; default ``min(p, r - 1)``.
    criterion : {"bic", "aic"}
    patience : int or None
        Stop after this many steps without a better score; default
        ``max(25, patience_factor * k_best)``.
    patience_factor : float, default=0.5

    Returns
    -------
    SparseResult
        ``coef`` (p,), boolean ``support``, ``scores`` (criterion after 0, 1,
        ... terms), ``n_iter`` (steps taken).
    """
    p = A.shape[0]
    r = int(n_rows)
    yy = float(yy)
    k_max = min(p, max(r - 1, 0)) if max_terms is None else int(max_terms)
    penalty = np.log(max(r, 2)) if criterion == "bic" else 2.0
    floor = RSS_FLOOR * yy if yy > 0 else np.finfo(float).tiny
    d = np.diag(A).copy()
    usable = d > np.finfo(float).tiny * max(float(d.max(initial=0.0)), 1.0)
    norms = np.sqrt(np.where(usable, d, 1.0))

    def score(rss, k):
        return r * np.log(max(rss, floor) / max(r, 1)) + k * penalty

    S: list[int] = []
    # columns A[:, S] and the Cholesky factor of A[S, S], grown as S grows
    # (never p x p: the path is short next to p on large designs)
    cap = min(k_max, 64)
    C = np.empty((p, cap))
    L = np.zeros((cap, cap))
    w_S = np.zeros(0)
    scores = [score(yy, 0)]
    best_k, best_w = 0, w_S
    corr = b.copy()
    n_iter = 0
    while len(S) < k_max:
        c = np.abs(corr) / norms
        c[~usable] = -1.0
        j = int(np.argmax(c))
        if c[j] <= 0:
            break
        k = len(S)
        v = (
            linalg.solve_triangular(L[:k, :k], C[j, :k], lower=True, check_finite=False)
            if k
            else np.zeros(0)
        )
        rest = d[j] - v @ v
        usable[j] = False  # selected now, or dependent on the support
        if rest <= DEPENDENCE_TOL * d[j]:
            continue
        if k == cap:
            cap = min(2 * cap, k_max)
            C = np.concatenate([C, np.empty((p, cap - k))], axis=1)
            L = np.pad(L, ((0, cap - k), (0, cap - k)))
        C[:, k] = A[:, j]
        L[k, :k] = v
        L[k, k] = np.sqrt(rest)
        S.append(j)
        n_iter += 1
        Lk = L[: k + 1, : k + 1]
        z = linalg.solve_triangular(Lk, b[S], lower=True, check_finite=False)
        w_S = linalg.solve_triangular(Lk, z, lower=True, trans="T", check_finite=False)
        rss = yy - z @ z
        scores.append(score(rss, k + 1))
        if scores[-1] < scores[best_k]:
            best_k, best_w = k + 1, w_S
        corr = b - C[:, : k + 1] @ w_S
        wait = max(25, int(patience_factor * best_k)) if patience is None else patience
        if len(S) - best_k >= wait:
            break
    coef = np.zeros(p)
    coef[S[:best_k]] = best_w
    support = np.zeros(p, dtype=bool)
    support[S[:best_k]] = True
    return SparseResult(coef, support, np.asarray(scores), n_iter, np.asarray(S))


def first_if_single(values, single):
    """The first entry for a single-output system, else the whole array."""
    return values[0] if single else values


def pursuit_per_output(A, normal, *, max_terms, criterion):
    """Matching pursuit of every output of symmetric normal equations.

    Parameters
    ----------
    A : ndarray of shape (p, p)
        Symmetric ``Phi^T Phi`` (both triangles).
    normal : NormalEquations
        Its ``B``, ``yy`` and ``n_rows`` (one column of ``B`` per output).
    max_terms : int or None
        Longest path.
    criterion : {"bic", "aic"}
        The information criterion.

    Returns
    -------
    W : ndarray of shape (p, k)
        The sparse solutions.
    info : dict
        The fitted attributes of the sparse mode (``alpha_``, ``support_``,
        ``n_nonzero_coefs_``, ``scores_``, ``n_iter_``).
    """
    k = normal.B.shape[1]
    fits = [
        omp_information_criterion(
            A,
            normal.B[:, j],
            normal.yy[j],
            normal.n_rows,
            max_terms=max_terms,
            criterion=criterion,
        )
        for j in range(k)
    ]
    single = k == 1
    support = np.array([f.support for f in fits])
    info = {
        "alpha_": 0.0,
        "support_": first_if_single(support, single),
        "n_nonzero_coefs_": first_if_single(support.sum(axis=1), single),
        "scores_": fits[0].scores if single else [f.scores for f in fits],
        "n_iter_": first_if_single(np.array([f.n_iter for f in fits]), single),
    }
    return np.column_stack([f.coef for f in fits]), info
