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

3. **Rounds** (``WIDE_ROUNDS``): the posterior's residual is screened again
   on samples the first screening did not see, the groups it carries join
   the candidates, and stage 2 runs again on them from the posterior's
   precisions. (7-joint Panda, 5 % noise, 2000 samples: two rounds 8.7e-3 /
   9.3e-2 test nMSE inside / outside the training region, one round
   1.3e-2 / 1.05e-1.)

The columns that the screening drops are zero with zero variance, as the
groups the evidence prunes are in the dense fit.
"""

from __future__ import annotations

import numpy as np

from ._estimation._linalg import symmetrize_upper
from ._estimation.dual import screen_candidates
from ._estimation.evidence import evidence_maximisation
from ._estimation.least_squares import NormalEquations
from ._estimation.per_output import mode_info

__all__ = [
    "SCREEN_ROWS",
    "SCREEN_MAX_ITER",
    "WIDE_CANDIDATES_MAX",
    "WIDE_ROUNDS",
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

#: Screening rounds: each after the first screens the residual of the
#: posterior on samples the earlier rounds did not see and adds the groups it
#: carries to the candidates (at most ``WIDE_CANDIDATES_MAX`` more a round).
WIDE_ROUNDS = 2

#: Fraction of each round's candidates taken as whole prior groups (ranked by
#: the energy of the screening's mean); the rest are the largest single
#: coefficients (:func:`~._estimation.dual.screen_candidates`).
WIDE_GROUP_SHARE = 1.0

#: Design bytes of one chunk of samples in the second stage.
WIDE_CHUNK_BYTES = 256 * 2**20


def screening_samples(
    n_samples: int, rows_per_sample: int, offset: float = 0.0
) -> np.ndarray:
    """Indices of the screening subset: evenly spread over the samples (a log
    of trajectories is screened over all of them, not its first seconds),
    shifted by ``offset`` of the spacing (a later round's subset)."""
    m = max(min(n_samples, SCREEN_ROWS // rows_per_sample), 1)
    spacing = (n_samples - 1) / max(m - 1, 1)
    at = (np.linspace(0, n_samples - 1, m) + offset * spacing).round()
    return np.unique(at[at <= n_samples - 1].astype(int))


def wide_bytes(n_params: int, rows_per_sample: int, n_samples: int) -> float:
    """Largest memory of the two-stage fit: the screening design and its
    weighted chunk, the sample-space matrix and the candidates' normal
    equations."""
    r = screening_samples(n_samples, rows_per_sample).size * rows_per_sample
    k = min(n_params, WIDE_CANDIDATES_MAX * WIDE_ROUNDS)
    chunk = min(WIDE_CHUNK_BYTES, 8.0 * n_samples * rows_per_sample * n_params)
    return 8.0 * (r * n_params + 2 * r * r + k * k) + chunk


def fit_wide_bayesian(ctx, stats, X, Y, warm=None):
    """The two-stage evidence fit of a wide design.

    Parameters
    ----------
    ctx : FitContext
        The model's fit context, from :func:`~._fit.begin_fit` (plan
        ``"dual"``).
    stats : FitStatistics
        With the weighted design and targets of the screening samples (its
        ``design``, released here).
    X, Y : ndarray
        All the validated samples.
    warm : dict or None
        Where it holds the ``"candidates"`` and ``"starts"`` of an earlier fit
        of these samples (with other row weights: ``output_weights="noise"``),
        only the second stage runs, on those candidates; the candidates and
        the posterior's precisions of this fit are stored into it.

    Returns
    -------
    W : ndarray of shape (p, k)
        Posterior means (Fourier coordinates).
    info : dict
        The fitted attributes of the Bayesian mode.
    converged : bool
        Whether the second stage converged for every output.
    """
    structure = ctx.structure
    groups = structure.column_layout.groups(ctx.mode.prior_groups)
    if warm is not None and "candidates" in warm:
        fits = _posterior(ctx, X, Y, groups, warm["starts"], warm["candidates"])
        return _finish(fits, groups, warm, warm["candidates"])
    Phi_s, T_s = stats.design
    stats.design = None
    k = T_s.shape[1]
    cap = max(WIDE_CANDIDATES_MAX // k, 1)
    single = Phi_s.astype(np.float32)  # one copy for every output
    screens = [_screen(ctx, Phi_s, T_s[:, j], groups, single) for j in range(k)]
    cands = [_candidates(r, groups, cap) for r in screens]
    starts = [(r.noise_precision, r.group_precision) for r in screens]
    del Phi_s, T_s, single
    fits = _posterior(ctx, X, Y, groups, starts, cands)
    rps = structure.rows_per_sample
    first = screening_samples(X.shape[0], rps)
    for rnd in range(1, WIDE_ROUNDS):
        # the residual of the posterior, screened on samples the earlier
        # screening did not see: the groups it carries are what the
        # candidates miss
        idx = screening_samples(X.shape[0], rps, offset=rnd / WIDE_ROUNDS)
        idx = np.setdiff1d(idx, first)
        if idx.size == 0:
            break
        Phi_s, T_s = ctx.rows(X[idx], Y[idx], basis="fourier")
        single = Phi_s.astype(np.float32)
        for j in range(k):
            t = T_s[:, j] - Phi_s @ fits[j].coef
            res = _screen(ctx, Phi_s, t, groups, single)
            new = _candidates(res, groups, cap)
            cands[j] = np.union1d(cands[j], new)
            # the posterior's precisions, and the residual screening's for
            # the groups the posterior did not have
            lam = fits[j].group_precision
            starts[j] = (
                fits[j].noise_precision,
                np.where(np.isfinite(lam), lam, res.group_precision),
            )
        del Phi_s, T_s, single
        fits = _posterior(ctx, X, Y, groups, starts, cands)
    return _finish(fits, groups, warm, cands)


def _candidates(screen, groups, cap):
    return screen_candidates(
        screen.coef,
        groups,
        screen.group_precision,
        cap,
        group_share=WIDE_GROUP_SHARE,
    )


def _finish(fits, groups, warm, cands):
    if warm is not None:
        warm["candidates"] = cands
        warm["starts"] = [(f.noise_precision, f.group_precision) for f in fits]
    return mode_info(fits, groups)


def _screen(ctx, Phi, t, groups, single):
    """The sample-space evidence iterations of one output on a screening
    design (precisions and mean only), reading its single-precision copy
    ``single`` where the noise allows (they only choose the candidates and the
    starting precisions)."""
    return evidence_maximisation(
        None,
        None,
        float(t @ t),
        t.size,
        groups,
        max_iter=min(SCREEN_MAX_ITER, ctx.mode.max_iter),
        tol=ctx.mode.tol,
        design=(Phi, t),
        keep_posterior=False,
        single=single,
    )


def _posterior(ctx, X, Y, groups, starts, cands):
    """The second stage: the candidates' normal equations over all samples, a
    chunk at a time, and the evidence iterations on them from the starting
    precisions ``starts`` (noise, groups) of each output; the results widened
    to all ``p`` columns."""
    n_groups = int(groups.max()) + 1
    k = len(cands)
    union = np.unique(np.concatenate(cands))
    normal = NormalEquations(union.size, k)
    p, rps = ctx.n_params, ctx.structure.rows_per_sample
    # the regressor of the candidate columns alone, weighted (its rows and
    # per-joint factors: about three times its size)
    step = max(WIDE_CHUNK_BYTES // (3 * 8 * union.size * rps), 1)
    for a in range(0, X.shape[0], step):
        sl = slice(a, a + step)
        normal.add(*ctx.rows(X[sl], Y[sl], basis="fourier", columns=union))
    A = symmetrize_upper(normal.A)
    fits = []
    for j in range(k):
        beta0, lam0 = starts[j]
        res = evidence_maximisation(
            A,
            normal.B[:, j],
            normal.yy[j],
            normal.n_rows,
            groups[union],
            max_iter=ctx.mode.max_iter,
            tol=ctx.mode.tol,
            beta_init=beta0,
            lambda_init=np.where(np.isfinite(lam0), lam0, 1.0)[
                : int(groups[union].max()) + 1
            ],
            candidates=np.searchsorted(union, cands[j]),
        )
        coef = np.zeros(p)
        coef[union] = res.coef
        lam = np.full(n_groups, np.inf)
        lam[: res.group_precision.size] = res.group_precision
        res.coef, res.group_precision = coef, lam
        res.posterior.active = union[res.posterior.active]
        fits.append(res)
    return fits
