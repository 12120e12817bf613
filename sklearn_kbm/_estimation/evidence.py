"""Evidence maximisation with one prior precision per group of columns.

Linear model ``t = Phi w + e``, ``e ~ N(0, 1/beta)`` per row, prior
``w_k ~ N(0, 1/lambda_g(k))`` with one precision per group ``g``. The
hyper-parameters maximise the marginal likelihood (type-II maximum likelihood;
MacKay's fixed-point updates, grouped as in Tipping's relevance vectors), from
the normal equations ``A = Phi^T Phi``, ``b = Phi^T t``, ``t^T t`` and the row
count ``r`` alone, so that the design is never needed whole:

    P = beta A + diag(lambda_g(k)),   Sigma = P^-1,   w = beta Sigma b
    gamma_k  = 1 - lambda_g(k) Sigma_kk
    lambda_g <- sum_{k in g} gamma_k / sum_{k in g} w_k^2
    beta     <- (r - sum_k gamma_k) / |t - Phi w|^2

With a single group and no hyper-priors this is scikit-learn's ``BayesianRidge``
without intercept. A group whose precision diverges (the data say its
coefficients are zero) is held at a finite cap, from which it can come back;
columns that the data never excite are left out. The predictive variance of a new row ``phi`` is
``1/beta + phi^T Sigma phi``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg
from scipy.linalg import lapack

from ._linalg import blocked_cholesky
from .dual import column_sq_norms, dual_step

__all__ = [
    "DualPosterior",
    "GaussianPosterior",
    "evidence_maximisation",
]

#: A group's precision is capped at this multiple of the largest data
#: precision ``beta * A_kk`` of its columns: its coefficients are then zero to
#: rounding, yet it can come back when later iterations see more signal.
LAMBDA_CAP_RATIO = 1e12

#: The noise variance is kept above this fraction of ``t^T t / r``: noise-free
#: data would otherwise drive ``beta`` to infinity.
NOISE_FLOOR = 1e-20

#: Iterations without a better log marginal likelihood after which the
#: iterations stop (the best hyper-parameters seen are kept).
STALL = 3


@dataclass
class GaussianPosterior:
    """``N(w, Sigma)`` over the active columns, with ``Sigma = (S U^T U S)^-1``.

    ``U`` is the upper Cholesky factor of the Jacobi-scaled posterior
    precision ``S P S`` (``S = diag(scale)``), ``active`` the columns it covers
    (the others are pruned: zero with zero variance).
    """

    active: np.ndarray
    U: np.ndarray
    scale: np.ndarray
    noise_precision: float

    def covariance(self) -> np.ndarray:
        """``Sigma`` over the active columns (shape (k, k), k = active.size)."""
        k = self.active.size
        Z = self.scale[:, None] * linalg.solve_triangular(
            self.U, np.eye(k), check_finite=False
        )  # S U^-1: Sigma = Z Z^T
        return Z @ Z.T

    def parameter_variance(
        self, Phi: np.ndarray, columns: np.ndarray | None = None
    ) -> np.ndarray:
        """``phi^T Sigma phi`` for every row of ``Phi`` (shape (m, p)); with
        ``columns`` (sorted, holding ``active``), ``Phi`` has those columns only."""
        if self.active.size == 0:
            return np.zeros(Phi.shape[0])
        act = self.active if columns is None else np.searchsorted(columns, self.active)
        Z = (Phi[:, act] * self.scale).T
        Z = linalg.solve_triangular(self.U, Z, trans="T", check_finite=False)
        return np.einsum("km,km->m", Z, Z)


@dataclass
class DualPosterior:
    """``N(w, Sigma)`` in the dual (Woodbury) form, for designs with fewer rows
    than active columns: ``Sigma = L^-1 - L^-1 Phi^T C^-1 Phi L^-1`` with
    ``L = diag(lam)`` and ``C = I / beta + Phi L^-1 Phi^T = R^T R``.
    """

    active: np.ndarray
    Phi: np.ndarray
    lam: np.ndarray
    R: np.ndarray
    noise_precision: float

    def covariance(self) -> np.ndarray:
        """``Sigma`` over the active columns (shape (k, k), k = active.size)."""
        V = self.Phi / self.lam  # Phi L^-1
        Z = linalg.solve_triangular(self.R, V, trans="T", check_finite=False)
        return np.diag(1.0 / self.lam) - Z.T @ Z

    def parameter_variance(
        self, Phi: np.ndarray, columns: np.ndarray | None = None
    ) -> np.ndarray:
        """``phi^T Sigma phi`` for every row of ``Phi`` (shape (m, p)); with
        ``columns`` (sorted, holding ``active``), ``Phi`` has those columns only."""
        act = self.active if columns is None else np.searchsorted(columns, self.active)
        V = Phi[:, act] / self.lam
        prior = np.einsum("mk,mk->m", Phi[:, act], V)
        Z = linalg.solve_triangular(
            self.R, self.Phi @ V.T, trans="T", check_finite=False
        )
        return np.maximum(prior - np.einsum("km,km->m", Z, Z), 0.0)


#: The dual form is used when the design has fewer than this fraction of rows
#: per active column (its cost per iteration is ``2 r^2 p`` against ``2 p^3 / 3``).
DUAL_RATIO = 0.5


@dataclass
class EvidenceResult:
    coef: np.ndarray
    noise_precision: float
    group_precision: np.ndarray
    scores: np.ndarray
    n_iter: int
    posterior: GaussianPosterior
    converged: bool


def _factor(A_act, beta, lam_act):
    """Scaled Cholesky factor of ``beta A + diag(lam)``; returns (U, scale, logdet).

    The scaled matrix has a unit diagonal. Where the data leave directions
    unseen and the prior is weak, rounding can make it indefinite; a jitter of
    at most 1e-8 (relative) then restores the factorisation.
    """
    scale = 1.0 / np.sqrt(np.maximum(beta * np.diag(A_act) + lam_act, 1e-300))
    for jitter in (0.0, 1e-12, 1e-10, 1e-8):
        P = A_act * beta  # a new p x p array, factored in place
        P.flat[:: P.shape[0] + 1] += lam_act
        P *= scale[:, None]
        P *= scale[None, :]
        P.flat[:: P.shape[0] + 1] += jitter
        try:
            U = blocked_cholesky(P)
            break
        except linalg.LinAlgError:
            del P
            if jitter == 1e-8:
                raise
    logdet = 2.0 * np.sum(np.log(np.diag(U))) - 2.0 * np.sum(np.log(scale))
    return U, scale, logdet


def _solve(U, scale, v):
    """``P^-1 v`` from the scaled factor."""
    z = linalg.solve_triangular(U, v * scale, trans="T", check_finite=False)
    return scale * linalg.solve_triangular(U, z, check_finite=False)


def _sigma_diag(U, scale):
    """Diagonal of ``P^-1``; overwrites ``U`` with its inverse (in place where
    ``U`` is C-ordered: its transpose is the lower factor in Fortran order)."""
    Linv, info = lapack.dtrtri(U.T, lower=1, overwrite_c=1)
    if info != 0:
        raise linalg.LinAlgError("singular posterior precision")
    # rows of U^-1 are the columns of its transpose L^-1
    return scale**2 * np.einsum("ij,ij->j", Linv, Linv)


def evidence_maximisation(
    A: np.ndarray | None,
    b: np.ndarray | None,
    yy: float,
    n_rows: int,
    groups: np.ndarray,
    *,
    max_iter: int = 300,
    tol: float = 1e-4,
    beta_init: float | None = None,
    lambda_init: float | np.ndarray | None = None,
    candidates: np.ndarray | None = None,
    design: tuple | None = None,
    keep_posterior: bool = True,
    single: np.ndarray | None = None,
) -> EvidenceResult:
    """Type-II maximum likelihood of the group-prior linear model.

    Parameters
    ----------
    A : ndarray of shape (p, p) or None
        Symmetric ``Phi^T Phi`` (both triangles; not modified). None: the
        iterations run in sample space (:mod:`.dual`) on ``design``.
    b : ndarray of shape (p,) or None
        ``Phi^T t`` (None with ``A``).
    yy : float
        ``t^T t``.
    n_rows : int
        Number of rows ``r`` of the design.
    groups : ndarray of int, shape (p,)
        Group label ``0 .. G-1`` of each column.
    max_iter : int
        Most fixed-point iterations.
    tol : float
        Stop when the log marginal likelihood changes by less than
        ``tol * max(1, |log evidence|)``.
    beta_init : float or None
        Starting noise precision; by default ``1 / (t^T t / r)``.
    lambda_init : float, ndarray of shape (n_groups,) or None
        Starting prior precisions (one for all groups or one per group); by
        default the precision that makes the prior explain the data's power.
    candidates : ndarray of int or None
        Estimate only these columns (the others are zero with zero variance);
        used on designs too wide to factor at every iteration.
    design : (Phi, t) or None
        The design and target themselves, when they are at hand: the residual
        ``|t - Phi w|^2`` is then computed from them, not from
        ``t^T t - 2 w^T b + w^T A w``, which cancels to about ``1e-16 t^T t``
        and would cap the noise precision of noise-free data there.
    keep_posterior : bool, default=True
        Return the posterior covariance (in the dual form it holds a copy of
        the active columns of the design); False: ``posterior`` is None.
    single : ndarray of dtype float32 or None
        A single-precision copy of the design: the sample-space steps read it
        where the data's noise allows (:func:`.dual.dual_step`; twice as
        fast). For screenings, whose results only choose candidates.

    Returns
    -------
    result : EvidenceResult
        The posterior mean ``coef``, the precisions ``noise_precision`` and
        ``group_precision``, the log evidence per iteration ``scores``,
        ``n_iter``, the ``posterior`` and whether it ``converged``.
    """
    if candidates is not None:
        cand = np.sort(np.asarray(candidates, dtype=int))
        kept, sub_groups = np.unique(groups[cand], return_inverse=True)
        if lambda_init is not None and np.ndim(lambda_init):
            lambda_init = np.asarray(lambda_init)[kept]
        sub = evidence_maximisation(
            None if A is None else A[np.ix_(cand, cand)],
            None if b is None else b[cand],
            yy,
            n_rows,
            sub_groups,
            max_iter=max_iter,
            tol=tol,
            beta_init=beta_init,
            lambda_init=lambda_init,
            design=None if design is None else (design[0][:, cand], design[1]),
            keep_posterior=keep_posterior,
            single=None if single is None else single[:, cand],
        )
        coef = np.zeros(groups.size)
        coef[cand] = sub.coef
        lam = np.full(int(np.max(groups)) + 1, np.inf)
        lam[np.unique(groups[cand])] = sub.group_precision
        if sub.posterior is not None:
            sub.posterior.active = cand[sub.posterior.active]
        sub.coef, sub.group_precision = coef, lam
        return sub
    groups = np.asarray(groups, dtype=int)
    p = groups.size
    n_groups = int(groups.max()) + 1 if p else 0
    r = float(n_rows)
    yy = float(yy)
    # power of the target per row: the scale of the noise precision (a target
    # that is all zero has none; unit scale then)
    t_power = yy / max(r, 1.0) if yy > 0 else 1.0
    diagA = column_sq_norms(design[0]) if A is None else np.diag(A).copy()
    beta = 1.0 / t_power if beta_init is None else float(beta_init)
    if lambda_init is None:
        lambda_init = max(p * np.mean(diagA) * beta / max(r, 1.0), 1e-300) if p else 1.0
    lam = np.broadcast_to(np.asarray(lambda_init, dtype=float), (n_groups,)).copy()
    active_g = np.bincount(groups, weights=diagA, minlength=n_groups) > 0
    lam[~active_g] = np.inf
    beta_max = 1.0 / (NOISE_FLOOR * t_power)
    # the noise variance stays below 1e12 times the target's power
    beta_min = 1e-12 / t_power
    scores = []
    best = (-np.inf, lam, beta, 0)
    w = np.zeros(p)
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        act = np.flatnonzero(np.isfinite(lam[groups]))
        w = np.zeros(p)
        if act.size == 0:
            rss = max(yy, NOISE_FLOOR * t_power * max(r, 1.0))
            gamma = np.zeros(0)
            score = 0.5 * (r * np.log(beta) - beta * rss - r * np.log(2 * np.pi))
        else:
            lam_act = lam[groups[act]]
            if _use_dual(A, design, act):
                w_act, gamma, logdet, rss, _ = dual_step(
                    *design, act, lam_act, beta, single
                )
                gamma = np.clip(gamma, 0.0, 1.0)
                w[act] = w_act
            else:
                A_act = A if act.size == p else A[np.ix_(act, act)]
                U, scale, logdet = _factor(A_act, beta, lam_act)
                w_act = beta * _solve(U, scale, b[act])
                w[act] = w_act
                if design is None:
                    rss = yy - 2.0 * w_act @ b[act] + w_act @ (A_act @ w_act)
                else:
                    rss = float(np.sum((design[1] - design[0][:, act] @ w_act) ** 2))
                sigma = _sigma_diag(U, scale)
                del U
                gamma = np.clip(1.0 - lam_act * sigma, 0.0, 1.0)
            rss = max(rss, NOISE_FLOOR * t_power * max(r, 1.0))
            score = 0.5 * (
                np.sum(np.log(lam_act))
                + r * np.log(beta)
                - beta * rss
                - np.sum(lam_act * w_act**2)
                - logdet
                - r * np.log(2 * np.pi)
            )
        scores.append(score)
        if score > best[0]:
            best = (score, lam.copy(), beta, it)
        if it > 1 and abs(scores[-1] - scores[-2]) < tol * max(1.0, abs(score)):
            converged = True
            break
        if it - best[3] >= STALL:
            # no gain for STALL iterations: rounding (noise-free data at the
            # noise floor) or a cycle; the best hyper-parameters are kept
            converged = True
            break
        # updates
        if act.size:
            g_act = groups[act]
            gsum = np.bincount(g_act, weights=gamma, minlength=n_groups)
            wsum = np.bincount(g_act, weights=w[act] ** 2, minlength=n_groups)
            dmax = np.zeros(n_groups)
            np.maximum.at(dmax, g_act, diagA[act])
            live = np.isfinite(lam)
            with np.errstate(divide="ignore"):
                new = np.where(wsum > 0, gsum / np.where(wsum > 0, wsum, 1.0), np.inf)
            lam = np.where(live, new, np.inf)
            lam[live & (lam <= 0)] = np.finfo(float).tiny  # gamma == 0 cannot happen
            beta = max(r - float(np.sum(gamma)), 0.0) / rss
            beta = float(min(max(beta, beta_min), beta_max))
            dpos = np.maximum(dmax, np.finfo(float).tiny)
            lam = np.minimum(lam, LAMBDA_CAP_RATIO * beta * dpos)
        else:
            beta = float(min(max(r / rss, beta_min), beta_max))
    # the posterior at the best hyper-parameters
    _, lam, beta, _ = best
    act = np.flatnonzero(np.isfinite(lam[groups]))
    w = np.zeros(p)
    if act.size and _use_dual(A, design, act):
        lam_act = lam[groups[act]]
        w[act], _, _, _, R = dual_step(
            *design, act, lam_act, beta, None if keep_posterior else single
        )
        posterior = None
        if keep_posterior:
            posterior = DualPosterior(act, design[0][:, act], lam_act, R, beta)
    else:
        if act.size:
            A_act = A if act.size == p else A[np.ix_(act, act)]
            U, scale, _ = _factor(A_act, beta, lam[groups[act]])
            w[act] = beta * _solve(U, scale, b[act])
        else:
            U, scale = np.zeros((0, 0)), np.zeros(0)
        posterior = GaussianPosterior(act, U, scale, beta)
    return EvidenceResult(
        coef=w,
        noise_precision=beta,
        group_precision=lam,
        scores=np.asarray(scores),
        n_iter=it,
        posterior=posterior,
        converged=converged,
    )


def _use_dual(A, design, act):
    return A is None or (
        design is not None and design[0].shape[0] < DUAL_RATIO * act.size
    )
