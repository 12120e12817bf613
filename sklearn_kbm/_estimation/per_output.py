"""The Bayesian mode over every output of normal equations: one evidence
maximisation (:mod:`.evidence`) per output, candidate columns on wide designs,
and the fitted attributes the estimators store."""

from __future__ import annotations

import numpy as np

from .evidence import evidence_maximisation
from .matching_pursuit import first_if_single, omp_information_criterion

__all__ = ["evidence_per_output", "mode_info"]

#: Widest design on which the Bayesian mode estimates every column; wider
#: designs are first reduced to candidates by the sparse path.
BAYES_DENSE_MAX = 6000

#: Most candidate columns of the Bayesian mode on a wide design.
BAYES_CANDIDATES_MAX = 5000


def evidence_per_output(A, normal, groups, *, max_iter, tol, design=None, starts=None):
    """Evidence maximisation of every output of symmetric normal equations.

    Parameters
    ----------
    A : ndarray of shape (p, p)
        Symmetric ``Phi^T Phi`` (both triangles).
    normal : NormalEquations
        Its ``B``, ``yy`` and ``n_rows`` (one column of ``B`` per output).
    groups : ndarray of int, shape (p,)
        Group label of each column.
    max_iter : int
        Most iterations per output.
    tol : float
        Relative change of the log evidence at which the iterations stop.
    design : (Phi, T) or None
        The design and targets, where they are at hand (exact residuals).
    starts : list of (float, ndarray) or None
        Starting noise and group precisions of each output (those of an
        earlier fit of the same columns); a pruned group starts at the
        largest finite precision.

    Returns
    -------
    W : ndarray of shape (p, k)
        The posterior means.
    info : dict
        The fitted attributes of the Bayesian mode (``alpha_``, ``lambda_``,
        ``scores_``, ``n_iter_``, ``groups_``, ``_posterior``).
    converged : bool
        Whether every output converged within ``max_iter``.
    """
    k = normal.B.shape[1]
    starts = [(None, None)] * k if starts is None else starts
    fits = [
        evidence_maximisation(
            A,
            normal.B[:, j],
            normal.yy[j],
            normal.n_rows,
            groups,
            max_iter=max_iter,
            tol=tol,
            beta_init=starts[j][0],
            lambda_init=_finite(starts[j][1]),
            candidates=_candidates(A, normal.B[:, j], normal.yy[j], normal.n_rows),
            design=None if design is None else (design[0], design[1][:, j]),
        )
        for j in range(k)
    ]
    return mode_info(fits, groups)


def _finite(lam):
    """Group precisions to start from: a pruned group (``inf``) at the largest
    finite one."""
    if lam is None:
        return None
    lam = np.asarray(lam, dtype=float)
    ok = np.isfinite(lam)
    return np.where(ok, lam, lam[ok].max() if ok.any() else 1.0)


def mode_info(fits, groups):
    """The posterior means, the fitted attributes of the Bayesian mode and
    whether every output converged, from one :class:`EvidenceResult` per
    output."""
    single = len(fits) == 1
    info = {
        "alpha_": first_if_single(np.array([f.noise_precision for f in fits]), single),
        "lambda_": first_if_single(np.array([f.group_precision for f in fits]), single),
        "scores_": fits[0].scores if single else [f.scores for f in fits],
        "n_iter_": first_if_single(np.array([f.n_iter for f in fits]), single),
        "groups_": groups,
        "_posterior": [f.posterior for f in fits],
    }
    W = np.column_stack([f.coef for f in fits])
    return W, info, all(f.converged for f in fits)


def _candidates(A, b, yy, n_rows):
    """Columns for the Bayesian mode on designs wider than BAYES_DENSE_MAX.

    Each evidence iteration factors the ``p x p`` posterior precision; beyond
    BAYES_DENSE_MAX columns (the 6-joint Lagrangian model has 23,189) the
    candidates are the first columns of the orthogonal-matching-pursuit path,
    run on past its BIC optimum (to twice its length, at most
    BAYES_CANDIDATES_MAX), so that the prior, not the greedy path, decides
    which of them stay. ``None`` (all columns) on smaller designs.
    """
    p = A.shape[0]
    if p <= BAYES_DENSE_MAX:
        return None
    return omp_information_criterion(
        A,
        b,
        yy,
        n_rows,
        max_terms=min(p, max(n_rows - 1, 1), BAYES_CANDIDATES_MAX),
        patience_factor=1.0,
    ).path
