"""The Bayesian fit of designs too wide for their normal equations (seven joints).

At 7 joints the Lagrangian model has 134,022 parameters: its normal equations
(134 GiB) cannot be formed, and its design, ``7 m`` rows wide, is as large as
the samples make it. The fit (``solver="auto"``, plan ``"dual"``) runs in two
stages, each exact for what it sees:

1. **Screening in sample space.** The evidence iterations of
   :mod:`._estimation.evidence` on the design of an evenly spread subset of
   the samples (at most ``SCREEN_ROWS`` rows), in the dual form of
   :mod:`._estimation.dual`: every one of the 134,022 columns and every prior
   group, at ``2 r^2 p`` per iteration and ``8 r p`` bytes.
2. **The posterior on all samples.** The groups that carry the screening
   posterior (:func:`~._estimation.dual.screen_candidates`, at most
   ``WIDE_CANDIDATES_MAX`` columns) get the normal equations of *all* the
   samples, a chunk at a time, and the evidence iterations start again there
   from the screening's precisions: the posterior mean, its covariance and
   the noise precision of the model come from this stage.

The columns that the screening drops are zero with zero variance, as the
groups the evidence prunes are in the dense fit.
"""

from __future__ import annotations

import numpy as np

from ._estimation._linalg import symmetrize_upper
from ._estimation.dual import screen_candidates
from ._estimation.evidence import evidence_maximisation, mode_info
from ._estimation.least_squares import NormalEquations

__all__ = [
    "SCREEN_ROWS",
    "SCREEN_MAX_ITER",
    "WIDE_CANDIDATES_MAX",
    "screening_samples",
    "wide_bytes",
    "fit_wide_bayesian",
]

#: Most design rows of the screening stage (200 samples of 7 joints).
SCREEN_ROWS = 1400

#: Most evidence iterations of the screening stage (its precisions only
#: choose the candidates and start the second stage).
SCREEN_MAX_ITER = 20

#: Most candidate columns of the second stage (all outputs together).
WIDE_CANDIDATES_MAX = 6000

#: Design bytes of one chunk of samples in the second stage.
WIDE_CHUNK_BYTES = 256 * 2**20


def screening_samples(n_samples: int, rows_per_sample: int) -> np.ndarray:
    """Indices of the screening subset: evenly spread over the samples (a log
    of trajectories is screened over all of them, not its first seconds)."""
    m = max(min(n_samples, SCREEN_ROWS // rows_per_sample), 1)
    return np.unique(np.linspace(0, n_samples - 1, m).round().astype(int))


def wide_bytes(n_params: int, rows_per_sample: int, n_samples: int) -> float:
    """Largest memory of the two-stage fit: the screening design and its
    weighted chunk, the sample-space matrix and the candidates' normal
    equations."""
    r = screening_samples(n_samples, rows_per_sample).size * rows_per_sample
    k = min(n_params, WIDE_CANDIDATES_MAX)
    chunk = min(WIDE_CHUNK_BYTES, 8.0 * n_samples * rows_per_sample * n_params)
    return 8.0 * (r * n_params + 2 * r * r + k * k) + chunk


def fit_wide_bayesian(estimator, stats, X, Y):
    """The two-stage evidence fit of a wide design.

    Parameters
    ----------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        Set up by :func:`~._fit.begin_fit` (plan ``"dual"``).
    stats : FitStatistics
        With the weighted design and targets of the screening samples (its
        ``design``, released here).
    X, Y : ndarray
        All the validated samples.

    Returns
    -------
    W : ndarray of shape (p, k)
        Posterior means (Fourier coordinates).
    info : dict
        The fitted attributes of the Bayesian mode.
    converged : bool
        Whether the second stage converged for every output.
    """
    structure = estimator._structure
    groups = structure.column_layout.groups(estimator.prior_groups)
    n_groups = int(groups.max()) + 1
    Phi_s, T_s = stats.design
    stats.design = None
    k = T_s.shape[1]
    cap = max(WIDE_CANDIDATES_MAX // k, 1)
    screens, cands = [], []
    for j in range(k):
        t = T_s[:, j]
        res = evidence_maximisation(
            None,
            None,
            float(t @ t),
            t.size,
            groups,
            max_iter=min(SCREEN_MAX_ITER, estimator.max_iter),
            tol=estimator.tol,
            design=(Phi_s, t),
            keep_posterior=False,
        )
        screens.append(res)
        cands.append(screen_candidates(res.coef, groups, res.group_precision, cap))
    del Phi_s, T_s
    union = np.unique(np.concatenate(cands))
    normal = NormalEquations(union.size, k)
    p, rps = estimator.n_params_, structure.rows_per_sample
    # the regressor of the candidate columns alone, weighted (its rows and
    # per-joint factors: about three times its size)
    step = max(WIDE_CHUNK_BYTES // (3 * 8 * union.size * rps), 1)
    for a in range(0, X.shape[0], step):
        sl = slice(a, a + step)
        normal.add(
            *estimator._weighted_rows(X[sl], Y[sl], basis="fourier", columns=union)
        )
    A = symmetrize_upper(normal.A)
    fits = []
    for j in range(k):
        res = evidence_maximisation(
            A,
            normal.B[:, j],
            normal.yy[j],
            normal.n_rows,
            groups[union],
            max_iter=estimator.max_iter,
            tol=estimator.tol,
            beta_init=screens[j].noise_precision,
            lambda_init=np.where(
                np.isfinite(screens[j].group_precision), screens[j].group_precision, 1.0
            )[: int(groups[union].max()) + 1],
            candidates=np.searchsorted(union, cands[j]),
        )
        coef = np.zeros(p)
        coef[union] = res.coef
        lam = np.full(n_groups, np.inf)
        lam[: res.group_precision.size] = res.group_precision
        res.coef, res.group_precision = coef, lam
        res.posterior.active = union[res.posterior.active]
        fits.append(res)
    W, info, converged = mode_info(fits, groups)
    return W, info, converged
