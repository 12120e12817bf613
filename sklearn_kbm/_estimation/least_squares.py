"""Least squares and ridge regression, from the design or from normal equations.

* :func:`solve_least_squares` - minimum-norm least squares, ridge, and ridge
  with ``alpha`` chosen by generalised cross-validation (GCV) from one SVD of
  the design matrix (as :class:`sklearn.linear_model.RidgeCV` does).
* :class:`NormalEquations` - the same solutions from a Gram matrix accumulated
  in chunks of rows (and merged across chunks, batches or workers), so that
  memory does not grow with the number of samples. Its factorisations are
  those of :mod:`._linalg`, which cannot crash on wide matrices.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from .._basis import joint_factors
from . import _linalg
from ._linalg import (
    NotPositiveDefinite,
    _copy_lower_to_upper,
    _eigh,
    _scale_upper,
    _solve_upper,
    blocked_cholesky,
    gram,
    symmetrize_upper,
    upper_matmul,
)

__all__ = [
    "NormalEquations",
    "RankDeficientError",
    "orthonormal_maps",
    "ridge_from_normal_equations",
    "solve_least_squares",
]

#: Relative ridge candidates of ``alpha="auto"``, in units of the largest
#: eigenvalue of the (weighted) Gram matrix.
RELATIVE_ALPHAS = np.logspace(-15, 0, 61)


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

    def merge(self, other: NormalEquations) -> NormalEquations:
        """Add the statistics of other rows (``other``) into these, in place.

        Parameters
        ----------
        other : NormalEquations
            Statistics of the same columns and outputs.

        Returns
        -------
        self : NormalEquations
            The sum.
        """
        if other.A.shape != self.A.shape or other.B.shape != self.B.shape:
            raise ValueError(
                f"cannot merge normal equations of {other.B.shape} into "
                f"{self.B.shape} (parameters, outputs)."
            )
        self.A += other.A
        self.B += other.B
        self.yy += other.yy
        self.ysum += other.ysum
        self.n_rows += other.n_rows
        return self

    def correction(self, G: np.ndarray) -> np.ndarray:
        """``A^-1 G`` from the factor of the last full-rank least-squares
        solve (Jacobi-scaled Cholesky): one step of iterative refinement with
        the residual ``G = Phi^T (T - Phi W)`` of the data.

        Parameters
        ----------
        G : ndarray of shape (p, k)
            The residual of the normal equations at the current solution.

        Returns
        -------
        dW : ndarray of shape (p, k)
            The correction to add to the solution.
        """
        U, s, live = self.factor
        dW = s[:, None] * _solve_upper(U, s[:, None] * G)
        dW[~live] = 0.0
        return dW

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
        self.factor = None
        if isinstance(alpha, str) or np.ndim(alpha) > 0:
            if p > _linalg.EIGH_MAX:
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
        backup = p <= _linalg.EIGH_MAX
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
            self.factor = (U, s, live)  # for refinement steps
            self.rank = int(live.sum())
            self.null_space = np.eye(p)[:, ~live] if self.rank < p else None
            if np.all(np.isfinite(W)):
                return W
            self.factor = None  # its memory is reused below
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
            f"{n_params} > {_linalg.EIGH_MAX} is too wide for the minimum-norm solution). "
            f"Use alpha > 0 or estimation='bayesian'."
        )
        self.n_params, self.column = n_params, column


#: Most steps of iterative refinement of plain least squares on normal
#: equations (each: one pass over the data for the residual).
REFINE_MAX_STEPS = 3


def ridge_from_normal_equations(
    ne: NormalEquations, alpha, *, layout=None, maps=None, residual=None
):
    """Ridge (or least squares) from accumulated normal equations.

    Parameters
    ----------
    ne : NormalEquations
        The statistics; ``ne.A`` is overwritten by the factorisation.
    alpha : float, "auto" or array-like
        As for :func:`solve_least_squares`.
    layout : ColumnLayout or None
        The column description (with ``maps``).
    maps : dict or None
        Per-joint orthonormal maps of :func:`orthonormal_maps` in which the
        statistics were accumulated; the solution (and the undetermined
        directions) are mapped back to Fourier coordinates.
    residual : callable or None
        ``residual(W)``: ``Phi^T (T - Phi W)`` from the data themselves, in
        the coordinates of the statistics. Given for plain least squares
        (``alpha=0``) on a full-rank system, the solution is refined with it
        (at most ``REFINE_MAX_STEPS`` steps, each with the same factor):
        normal equations square the condition number of the design, and the
        exact residual of the data brings the error back to that of the
        design itself (Björck's corrected semi-normal equations).

    Returns
    -------
    W : ndarray of shape (p, k)
        The solution.
    alpha : float
        The penalty used.
    rank : int
        Numerical rank of the normal equations (``p`` where not examined).
    null_space : ndarray of shape (p, p - rank) or None
        Orthonormal basis of the undetermined directions.
    """
    W, alpha = ne.solve(alpha, overwrite=True)
    if residual is not None and alpha == 0.0 and ne.factor is not None:
        size, last = np.linalg.norm(W), np.inf
        for _ in range(REFINE_MAX_STEPS):
            dW = ne.correction(residual(W))
            W = W + dW
            step = np.linalg.norm(dW)
            # converged to rounding, or no longer contracting (the noise floor)
            if not step > 4 * np.finfo(float).eps * size or step > 0.5 * last:
                break
            last = step
    null = ne.null_space
    if maps:  # back to Fourier coefficients (and directions)
        W = layout.map_coefficients(W, maps)
        if null is not None:
            null = np.linalg.qr(layout.map_coefficients(null, maps))[0]
    return W, alpha, ne.rank, null


def orthonormal_maps(layout, Q, center, max_samples=20_000):
    """Per ``(degree, joint)``: the upper-triangular ``T`` for which the
    functions ``f_j(theta) @ T`` of joint ``j`` (``f_j``: its Fourier
    functions) are orthonormal over the angles ``Q[:, j] - center[j]``
    (at most ``max_samples`` of them, evenly strided). Joints whose functions
    are dependent over the samples keep the Fourier ones.

    Plain least squares from normal equations is solved in these bases: the
    Gram matrix of Fourier functions on a range like +-45 deg has a condition
    number near 1e17 (the squared one of the design), which no factorisation
    survives; in the orthonormal basis it is that of the design's
    correlations. The coefficients are mapped back exactly (the bases span
    the same functions).
    """
    Q = np.asarray(Q, dtype=float)
    if Q.shape[0] > max_samples:
        Q = Q[:: -(-Q.shape[0] // max_samples)]
    maps = {}
    degrees = {seg.degree for seg in layout.segments if seg.joints}
    for d in degrees:
        F, _ = joint_factors(Q, degree=d, gamma=0.5, center=center, basis="fourier")
        for j in range(Q.shape[1]):
            G = F[:, j].T @ F[:, j] / len(F)
            try:
                R = linalg.cholesky(G, lower=False)
            except linalg.LinAlgError:
                continue
            if np.linalg.cond(R) < 1e6:  # else dependent: keep Fourier
                maps[(d, j)] = linalg.solve_triangular(R, np.eye(d + 1))
    return maps
