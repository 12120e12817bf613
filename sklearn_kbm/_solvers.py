"""Linear solvers shared by every KBM estimator.

* :func:`solve_least_squares` - minimum-norm least squares, ridge, and ridge
  with ``alpha`` chosen by generalised cross-validation (GCV) from one SVD of
  the design matrix (as :class:`sklearn.linear_model.RidgeCV` does).
* :class:`NormalEquations` - the same solutions from a Gram matrix accumulated
  in chunks of rows, so that memory does not grow with the number of samples.
  The Gram matrix is formed in column blocks with general matrix products:
  numpy's bundled OpenBLAS crashes on ``Y.T @ Y`` (its symmetric rank-k path)
  once ``Y`` has about 16,000 columns (user guide, "Limits").
* :func:`nlms_update` and :func:`rls_update` - the incremental rules.
"""

from __future__ import annotations

import contextlib

import numpy as np
from scipy import linalg
from scipy.linalg import blas, lapack

__all__ = [
    "GRAM_BLOCK",
    "NormalEquations",
    "gram",
    "nlms_update",
    "rls_init_matrix",
    "rls_update",
    "solve_least_squares",
    "symmetrize_upper",
]

#: Width of the column blocks in which Gram matrices are formed; far below the
#: width at which the symmetric rank-k kernel of OpenBLAS crashes.
GRAM_BLOCK = 2048

#: Widest normal equations that ``alpha="auto"`` diagonalises (``eigh``);
#: beyond, GCV runs on Cholesky factorisations (OpenBLAS's threaded symmetric
#: kernels inside ``eigh`` crash from about 16,000 columns).
EIGH_MAX = 12_000

#: Relative ridge candidates of ``alpha="auto"``, in units of the largest
#: eigenvalue of the (weighted) Gram matrix.
RELATIVE_ALPHAS = np.logspace(-15, 0, 61)


def gram(
    Phi: np.ndarray,
    out: np.ndarray | None = None,
    *,
    block: int = GRAM_BLOCK,
    upper_only: bool = False,
):
    """``Phi.T @ Phi`` built from general products of column blocks.

    Never calls the symmetric rank-k BLAS kernel (``dsyrk``), whatever the
    width of ``Phi``. If ``out`` is given the product is added to it. With
    ``upper_only`` only the blocks on and above the diagonal are formed (half
    the work; the strict lower triangle of ``out`` is then not meaningful).
    """
    p = Phi.shape[1]
    if out is None:
        out = np.zeros((p, p))
    # tiles of block x block / 2: each product's temporary stays small enough
    # for the allocator to reuse (fresh pages are slow on some machines)
    tile = max(block // 2, 1)
    for a in range(0, p, block):
        b = min(a + block, p)
        for c in range(a if upper_only else 0, p, tile):
            d = min(c + tile, p)
            out[a:b, c:d] += Phi[:, a:b].T @ Phi[:, c:d]
    return out


def upper_matmul(A: np.ndarray, W: np.ndarray, *, block: int = GRAM_BLOCK):
    """``S @ W`` for the symmetric ``S`` whose upper triangle is stored in ``A``."""
    p = A.shape[0]
    out = np.zeros((p,) + W.shape[1:])
    for a in range(0, p, block):
        b = min(a + block, p)
        out[a:b] += np.triu(A[a:b, a:b]) @ W[a:b] + A[a:b, b:] @ W[b:]
        out[a:b] += np.triu(A[a:b, a:b], 1).T @ W[a:b]
        out[b:] += A[a:b, b:].T @ W[a:b]
    return out


#: Up to this width one in-place ``potrf`` call factors a matrix (OpenBLAS's
#: crash starts near 16,000 columns); wider ones go block by block.
POTRF_MAX = 8192


class NotPositiveDefinite(linalg.LinAlgError):
    """Cholesky factorisation failed at pivot ``index`` (0-based)."""

    def __init__(self, index: int):
        super().__init__(f"the matrix is not positive definite (pivot {index})")
        self.index = int(index)


def blocked_cholesky(
    A: np.ndarray, *, block: int = GRAM_BLOCK, zero_lower: bool = True
) -> np.ndarray:
    """Upper Cholesky factor ``U`` (``A = U^T U``) computed in place, from the
    upper triangle of ``A``, with small ``potrf`` calls on diagonal blocks and
    general matrix products for the trailing updates.

    LAPACK's ``potrf`` of OpenBLAS crashes on this machine from about 16,000
    columns (its trailing updates go through the symmetric rank-k kernel,
    user guide, "Limits"); blocks of ``GRAM_BLOCK`` never reach that width.
    The strict lower triangle of the result is zero (with ``zero_lower``),
    else untouched (it may hold a copy of ``A``). Raises
    :class:`NotPositiveDefinite` with the index of the first failing pivot.
    """
    p = A.shape[0]
    if p <= POTRF_MAX and A.flags.c_contiguous:
        # one LAPACK call, in place: the transpose is a Fortran-ordered view
        # whose lower triangle is A's upper one
        L, info = lapack.dpotrf(A.T, lower=1, clean=int(zero_lower), overwrite_a=1)
        if not np.shares_memory(L, A):
            # f2py copied (an array it cannot write in place, e.g. one that
            # arrived from another process): the factor is in the copy
            A.T[...] = L
        if info != 0:
            raise NotPositiveDefinite(info - 1)
        return A
    for k in range(0, p, block):
        e = min(k + block, p)
        D = A[k:e, k:e]
        U_kk, info = lapack.dpotrf(D, lower=0, clean=1, overwrite_a=0)
        if info != 0:
            raise NotPositiveDefinite(k + info - 1)
        # the upper triangle only: the strict lower one may hold a copy of A
        D[...] = U_kk + np.tril(D, -1)
        if e == p:
            break
        # panel: U_k,rest = U_kk^-T A_k,rest
        A[k:e, e:] = linalg.solve_triangular(
            U_kk, A[k:e, e:], trans="T", lower=False, check_finite=False
        )
        panel = np.array(A[k:e, e:], order="F")  # a distinct operand: dgemm, not dsyrk
        for j in range(e, p, block):
            f = min(j + block, p)
            # upper part of the trailing block column j:f
            if zero_lower:
                A[e:f, j:f] -= panel[:, : f - e].T @ panel[:, j - e : f - e]
                continue
            # the strict lower triangle is kept: the diagonal block apart
            if j > e:
                A[e:j, j:f] -= panel[:, : j - e].T @ panel[:, j - e : f - e]
            D, Pj = A[j:f, j:f], panel[:, j - e : f - e]
            keep = np.tril(D, -1)
            D -= Pj.T @ Pj
            D[...] = np.triu(D) + keep
    return _zero_lower(A) if zero_lower else A


def _zero_lower(A, block=GRAM_BLOCK):
    """Zero the strict lower triangle in place, block by block (no p x p index arrays)."""
    p = A.shape[0]
    for k in range(0, p, block):
        e = min(k + block, p)
        A[e:, k:e] = 0.0
        A[k:e, k:e] = np.triu(A[k:e, k:e])
    return A


def _single_thread_if_wide(p):
    """OpenBLAS's threaded symmetric kernels (``syrk``, inside ``potrf`` and the
    tridiagonal reduction of ``eigh``) crash here from about 16,000 columns
    (user guide, "Limits"); one thread does not."""
    if p < 12_000:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def _candidate_alphas(alpha, scale: float) -> np.ndarray:
    if isinstance(alpha, str):  # "auto"
        return RELATIVE_ALPHAS * max(scale, np.finfo(float).tiny)
    return np.atleast_1d(np.asarray(alpha, dtype=float))


def _gcv_pick(alphas, m, rss_fn, df_fn, y_scale):
    """Return the alpha of least GCV score ``mean(RSS / y_scale) / (1 - df/m)^2``."""
    best, best_score, scores = None, np.inf, []
    for a in alphas:
        df = df_fn(a)
        if df >= m:
            scores.append(np.inf)
            continue
        score = float(np.mean(rss_fn(a) / y_scale)) / (1.0 - df / m) ** 2
        scores.append(score)
        if score < best_score:
            best, best_score = a, score
    if best is None:  # every candidate interpolates the data
        best = float(alphas[-1])
    return float(best), np.asarray(scores)


def solve_least_squares(Phi: np.ndarray, Y: np.ndarray, alpha=0.0, *, report=None):
    """Solve ``min |Phi W - Y|^2 + alpha |W|^2``.

    Parameters
    ----------
    Phi : ndarray of shape (r, p)
    Y : ndarray of shape (r, k)
    alpha : float, "auto" or array of candidates
        ``0`` gives the minimum-norm least-squares solution (LAPACK ``gelsd``),
        exact for consistent data. ``"auto"`` or an array picks alpha by GCV.

    Returns
    -------
    W : ndarray of shape (p, k)
    alpha : float
        The alpha used.

    With ``alpha=0`` and a dict ``report``, the numerical rank of ``Phi`` is
    stored in ``report["rank"]`` and, when it is below ``p``, an orthonormal
    basis of the undetermined directions in ``report["null_space"]``.
    """
    if not isinstance(alpha, str) and np.ndim(alpha) == 0 and float(alpha) == 0.0:
        W, _, rank, _ = linalg.lstsq(
            Phi,
            Y,
            cond=np.finfo(float).eps * max(Phi.shape),  # numpy's rcond
            lapack_driver="gelsd",
            check_finite=False,
        )
        if report is not None:
            p = Phi.shape[1]
            report["rank"], report["null_space"] = int(rank), None
            if rank < p <= Phi.shape[0]:  # (fewer rows: the count says it)
                Vt = linalg.svd(Phi, full_matrices=False, check_finite=False)[2]
                report["null_space"] = Vt[rank:].T
        return W, 0.0
    U, s, Vt = linalg.svd(Phi, full_matrices=False, check_finite=False)
    C = U.T @ Y
    s2 = s**2
    if isinstance(alpha, str) or np.ndim(alpha) > 0:
        Y_perp = Y - U @ C  # the part of Y no alpha can fit
        rss_perp = np.sum(Y_perp**2, axis=0)
        y_scale = _output_scale(Y)
        alpha, _ = _gcv_pick(
            _candidate_alphas(alpha, s2[0] if s2.size else 1.0),
            Phi.shape[0],
            lambda a: rss_perp + np.sum(((a / (s2 + a))[:, None] * C) ** 2, axis=0),
            lambda a: float(np.sum(s2 / (s2 + a))),
            y_scale,
        )
    alpha = float(alpha)
    W = Vt.T @ ((s / (s2 + alpha))[:, None] * C)
    return W, alpha


def _output_scale(Y):
    """Per-output variance used to put the GCV score of every output on one scale."""
    v = np.var(Y, axis=0) * Y.shape[0]
    return np.where(v > 0, v, 1.0)


class NormalEquations:
    """Gram matrix ``A = Phi^T Phi``, ``B = Phi^T Y`` accumulated over row chunks.

    Only the upper triangle of ``A`` is formed and read (the factorisations
    use ``lower=False``).

    Parameters
    ----------
    n_params : int
    n_outputs : int
    """

    def __init__(self, n_params: int, n_outputs: int):
        self.A = np.zeros((n_params, n_params))
        self.B = np.zeros((n_params, n_outputs))
        self.yy = np.zeros(n_outputs)
        self.ysum = np.zeros(n_outputs)
        self.n_rows = 0

    def add(self, Phi: np.ndarray, Y: np.ndarray) -> NormalEquations:
        gram(Phi, self.A, upper_only=True)
        self.B += Phi.T @ Y
        self.yy += np.sum(Y**2, axis=0)
        self.ysum += np.sum(Y, axis=0)
        self.n_rows += Phi.shape[0]
        return self

    def _y_scale(self):
        v = self.yy - self.ysum**2 / max(self.n_rows, 1)
        return np.where(v > 0, v, 1.0)

    def _gcv_by_cholesky(self, alpha, n_probes=32):
        """GCV on normal equations too wide to diagonalise (``p > EIGH_MAX``).

        Each candidate costs one blocked Cholesky factorisation (never the
        crash-prone wide BLAS kernels): the residual from the normal
        equations, the degrees of freedom ``p - a tr((A + a I)^-1)`` by
        Hutchinson's estimator with ``n_probes`` Rademacher probes. A coarse
        grid of 7 candidates, then golden-section refinement of ``log a``
        (6 more); with explicit candidates, each is evaluated.
        """
        A, B = self.A, self.B
        p, m = A.shape[0], self.n_rows
        y_scale = self._y_scale()
        Z = np.random.default_rng(0).choice([-1.0, 1.0], size=(p, n_probes))
        cache = {}

        def gcv(log_a):
            a = float(np.exp(log_a))
            if a in cache:
                return cache[a][0]
            M = A.copy()
            M.flat[:: p + 1] += a
            U = blocked_cholesky(M)
            W = linalg.solve_triangular(
                U,
                linalg.solve_triangular(U, B, trans="T", check_finite=False),
                check_finite=False,
            )
            tr_inv = np.mean(
                np.sum(
                    linalg.solve_triangular(U, Z, trans="T", check_finite=False) ** 2,
                    axis=0,
                )
            )
            del U, M
            df = p - a * tr_inv
            rss = np.maximum(
                self.yy
                - 2 * np.sum(W * B, axis=0)
                + np.sum(W * upper_matmul(A, W), axis=0),
                0.0,
            )
            score = (
                np.inf if df >= m else float(np.mean(rss / y_scale)) / (1 - df / m) ** 2
            )
            cache[a] = (score, W)
            return score

        if isinstance(alpha, str):
            scale = float(np.max(np.diag(A))) * p  # above the largest eigenvalue
            grid = np.log(scale) + np.log(10.0) * np.linspace(-15.0, 0.0, 7)
            scores = [gcv(g) for g in grid]
            i = int(np.argmin(scores))
            lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
            phi = (np.sqrt(5.0) - 1.0) / 2.0
            c, d = hi - phi * (hi - lo), lo + phi * (hi - lo)
            fc, fd = gcv(c), gcv(d)
            for _ in range(4):
                if fc < fd:
                    hi, d, fd = d, c, fc
                    c = hi - phi * (hi - lo)
                    fc = gcv(c)
                else:
                    lo, c, fc = c, d, fd
                    d = lo + phi * (hi - lo)
                    fd = gcv(d)
        else:
            for a in np.atleast_1d(alpha):
                gcv(np.log(max(float(a), np.finfo(float).tiny)))
        best = min(cache, key=lambda a: cache[a][0])
        return cache[best][1], best

    def solve(self, alpha=0.0, *, overwrite=False):
        """Return ``(W, alpha)``; same contract as :func:`solve_least_squares`.

        ``overwrite=True`` lets the Cholesky factorisation work in the memory
        of ``A`` (no second ``p x p`` matrix; ``A`` is destroyed). Sets
        ``rank`` and ``null_space`` (None: full rank, or not examined).
        """
        A, B = self.A, self.B
        p = A.shape[0]
        self.rank, self.null_space = p, None
        if isinstance(alpha, str) or np.ndim(alpha) > 0:
            if p > EIGH_MAX:
                return self._gcv_by_cholesky(alpha)
            lam, V = _eigh(A)
            lam = np.clip(lam, 0.0, None)
            C = V.T @ B
            y_scale = self._y_scale()
            alpha, _ = _gcv_pick(
                _candidate_alphas(alpha, lam[-1] if p else 1.0),
                self.n_rows,
                lambda a: np.maximum(
                    self.yy
                    - np.sum(((lam + 2 * a) / (lam + a) ** 2)[:, None] * C**2, axis=0),
                    0.0,
                ),
                lambda a: float(np.sum(lam / (lam + a))),
                y_scale,
            )
            return V @ (C / (lam + alpha)[:, None]), float(alpha)
        alpha = float(alpha)
        if alpha == 0.0 and self.n_rows >= p:
            return self._solve_scaled(overwrite), alpha
        if alpha > 0:
            M = A if overwrite else A.copy()
            M.flat[:: p + 1] += alpha  # the ridge, added in place
            try:
                U = blocked_cholesky(M)
                W = _solve_upper(U, B)
                if np.all(np.isfinite(W)):
                    return W, alpha
            except linalg.LinAlgError:
                pass
            if overwrite:
                raise linalg.LinAlgError(
                    f"the normal equations with the ridge alpha={alpha:g} are not "
                    f"positive definite (non-finite statistics?)."
                )
        # fewer rows than parameters: minimum-norm solution from the eigenvalues
        lam, V = _eigh(A)
        keep = lam > lam[-1] * p * np.finfo(float).eps
        self.rank, self.null_space = int(keep.sum()), V[:, ~keep]
        C = V[:, keep].T @ B
        return V[:, keep] @ (C / (lam[keep] + alpha)[:, None]), alpha

    def _solve_scaled(self, overwrite):
        """Least squares from ``A`` with at least as many rows as parameters.

        Cholesky of the Jacobi-scaled ``D^-1/2 A D^-1/2`` (unit diagonal: the
        best diagonal scaling to within a factor ``p``, van der Sluis). A pivot
        below ``p * eps`` (a column that is a combination of those before it
        to working precision) or a failed factorisation means the data do not
        determine every parameter: then, up to ``EIGH_MAX`` parameters, the
        minimum-norm solution in scaled coordinates from the eigenvalues (the
        strict lower triangle keeps a copy of the matrix for this); beyond,
        an error naming the column. Records ``rank`` and ``null_space`` (an
        orthonormal basis of the undetermined directions, or None).
        """
        A, B = self.A, self.B
        p = A.shape[0]
        tol = p * np.finfo(float).eps
        M = A if overwrite else A.copy()
        d = M.diagonal().copy()
        live = d > 0  # a zero column: a function the samples never excite
        s = np.zeros(p)
        s[live] = 1.0 / np.sqrt(d[live])
        _scale_upper(M, s)
        M.flat[:: p + 1] = 1.0
        backup = p <= EIGH_MAX
        if backup:
            symmetrize_upper(M)
        sB = s[:, None] * B
        try:
            U = blocked_cholesky(M, zero_lower=False)
            pivots = np.diag(U) ** 2
            bad = np.flatnonzero(live & ~(pivots > tol))
        except NotPositiveDefinite as err:
            bad = np.array([err.index])
        if not bad.size:
            W = s[:, None] * _solve_upper(U, sB)
            W[~live] = 0.0
            self.rank = int(live.sum())
            self.null_space = np.eye(p)[:, ~live] if self.rank < p else None
            if np.all(np.isfinite(W)):
                return W
            bad = np.array([0])
        if not backup:
            raise RankDeficientError(p, int(bad[0]))
        _copy_lower_to_upper(M)
        M.flat[:: p + 1] = live.astype(float)
        lam, V = _eigh(M)
        keep = lam > max(lam[-1], 1.0) * tol
        self.rank = int(keep.sum())
        null = s[:, None] * V[:, ~keep]
        null[~live] = V[~live][:, ~keep]  # the unexcited columns themselves
        self.null_space = np.linalg.qr(null)[0] if null.shape[1] else None
        C = V[:, keep].T @ sB
        return s[:, None] * (V[:, keep] @ (C / lam[keep][:, None]))


class RankDeficientError(linalg.LinAlgError):
    """Normal equations too wide to diagonalise are singular at ``column``."""

    def __init__(self, n_params: int, column: int):
        super().__init__(
            f"the normal equations of {n_params} parameters are singular: "
            f"parameter {column} is a combination of those before it to working "
            f"precision, so the samples do not determine every parameter (and "
            f"{n_params} > {EIGH_MAX} is too wide for the minimum-norm solution). "
            f"Use alpha > 0 or estimation='bayesian'."
        )
        self.n_params, self.column = n_params, column


def _solve_upper(U, B):
    """``(U^T U)^-1 B`` by two triangular solves."""
    return linalg.solve_triangular(
        U,
        linalg.solve_triangular(U, B, trans="T", check_finite=False),
        check_finite=False,
    )


def _scale_upper(A, s, block=GRAM_BLOCK):
    """``A <- diag(s) A diag(s)`` on the upper triangle, in place, by blocks."""
    p = A.shape[0]
    for k in range(0, p, block):
        e = min(k + block, p)
        A[k:e, k:] *= s[k:e, None]
        A[k:e, k:] *= s[None, k:]


def symmetrize_upper(A: np.ndarray, *, block: int = GRAM_BLOCK) -> np.ndarray:
    """Copy the upper triangle of ``A`` onto its lower one, in place, by blocks."""
    p = A.shape[0]
    for k in range(0, p, block):
        e = min(k + block, p)
        A[e:, k:e] = A[k:e, e:].T
        D = A[k:e, k:e]
        D[...] = np.triu(D) + np.triu(D, 1).T
    return A


def _copy_lower_to_upper(A, block=GRAM_BLOCK):
    p = A.shape[0]
    for k in range(0, p, block):
        e = min(k + block, p)
        A[k:e, e:] = A[e:, k:e].T
        D = A[k:e, k:e]
        D[...] = np.tril(D) + np.tril(D, -1).T


def _eigh(A):
    """Eigendecomposition of the symmetric ``A`` from its upper triangle."""
    with _single_thread_if_wide(A.shape[0]):
        return linalg.eigh(A, lower=False, check_finite=False)


def nlms_update(W, Phi, Y, *, learning_rate: float, epsilon: float, rows_per_step=1):
    """Normalised least mean squares (the paper's delta rule), in place.

    For each step of ``rows_per_step`` rows ``phi`` (one sample):
    ``W += mu * phi^T e / (epsilon + |phi|^2)``, ``e = y - phi W``.
    """
    r = rows_per_step
    for start in range(0, Phi.shape[0], r):
        phi = Phi[start : start + r]
        e = Y[start : start + r] - phi @ W
        W += (learning_rate / (epsilon + np.sum(phi * phi))) * (phi.T @ e)
    return W


def rls_update(W, P, Phi, Y, *, forgetting_factor: float, rows_per_step=1):
    """Recursive least squares with exponential forgetting, in place.

    ``P`` is the (scaled) inverse information matrix, symmetric, of which only
    the upper triangle is read and written; it is updated in its own memory
    when Fortran-ordered (the order of :func:`rls_init_matrix`), so a step
    allocates nothing of size ``p x p``. For each sample ``phi``
    (``rows_per_step`` rows), with ``S = lambda I + phi P phi^T = R^T R``:
    ``K = P phi^T S^-1``, ``W += K (y - phi W)``,
    ``P = (P - (P phi^T R^-1)(P phi^T R^-1)^T) / lambda``.
    """
    lam = float(forgetting_factor)
    r = rows_per_step
    if not P.flags.f_contiguous:
        P = np.asfortranarray(P)
    # each step is a few matrix-vector products: threads only add latency
    with single_threaded_blas():
        return _rls_steps(W, P, Phi, Y, lam, r)


def _rls_steps(W, P, Phi, Y, lam, r):
    # OpenBLAS's symmetric kernels are not called beyond EIGH_MAX columns (the
    # hazard of the module docstring): general products on both triangles then
    symmetric = P.shape[0] <= EIGH_MAX
    p = P.shape[0]
    for start in range(0, Phi.shape[0], r):
        phi = Phi[start : start + r]
        k = phi.shape[0]
        if symmetric and k <= 8:
            # one symmetric matrix-vector product per row: OpenBLAS's dsymm
            # with a few columns ran 1.8x slower than these (p = 666, 4 rows)
            Pphi = np.empty((p, k), order="F")
            for i in range(k):
                Pphi[:, i] = blas.dsymv(1.0, P, phi[i], lower=0)
        elif symmetric:
            Pphi = blas.dsymm(1.0, P, np.asfortranarray(phi.T), side=0, lower=0)
        else:
            Pphi = blas.dgemm(1.0, P, np.asfortranarray(phi.T))
        S = phi @ Pphi
        S.flat[:: k + 1] += lam
        # S = L L^T (k x k): Lt = L^-1 Pphi^T, K = Pphi S^-1 = Lt^T L^-1
        Linv = np.linalg.inv(np.linalg.cholesky(S))
        Lt = Linv @ Pphi.T
        K = Lt.T @ Linv
        W += K @ (Y[start : start + r] - phi @ W)
        if not symmetric:
            Ltf = np.asfortranarray(Lt)
            P = blas.dgemm(
                -1.0 / lam, Ltf, Ltf, beta=1.0 / lam, c=P, trans_a=1, overwrite_c=1
            )
            continue
        P = blas.dsyrk(
            -1.0 / lam,
            np.asfortranarray(Lt),
            beta=1.0 / lam,
            c=P,
            trans=1,
            lower=0,
            overwrite_c=1,
        )
    return W, P


_CONTROLLER = None


def single_threaded_blas():
    """A context with BLAS on one thread (for many small products in a row)."""
    global _CONTROLLER
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")


def rls_init_matrix(p: int, value: float) -> np.ndarray:
    """``value * I`` of size ``p``, Fortran-ordered for :func:`rls_update`."""
    P = np.zeros((p, p), order="F")
    P.flat[:: p + 1] = value
    return P
