"""The one fit path of every KBM estimator, from samples to stored coefficients.

A fit is a sum over samples. Whatever gathers the samples (``fit`` on an
array, ``fit_batches`` on an iterable of blocks, ``fit_dask`` on a cluster),
it runs the same three functions:

1. :func:`begin_fit` - the estimator validates the first samples and sets
   itself up (its structure object, the row weights from a statistic of the
   targets, its estimation mode object) and hands back a :class:`FitContext`;
   the fit chooses a :class:`FitPlan` (solve basis, solver);
2. :func:`sample_statistics` - the :class:`FitStatistics` of some samples:
   their normal equations (merged over chunks, blocks or workers), or the
   weighted design itself where the mode solves from it;
3. :func:`fit_from_statistics` - the estimation mode on the statistics, the
   coefficients mapped to the model's basis and stored.

The fit path knows a model only through its context: the structure object
(:mod:`._structures`: design rows, layout, coefficient shapes), the mode
object (:mod:`._estimation.modes`) and three callbacks (validate, rows,
store). It calls one private method of the estimator, ``_begin_fit``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from sklearn.exceptions import ConvergenceWarning

from ._diagnostics import Diagnostics
from ._estimation.least_squares import NormalEquations
from ._estimation.modes import EstimationMode
from ._warnings import warn_user
from ._wide import fit_wide_bayesian, screening_samples, wide_bytes

__all__ = [
    "LSTSQ_MAX_BYTES",
    "FitContext",
    "FitPlan",
    "FitStatistics",
    "FIT_MAX_BYTES",
    "begin_fit",
    "check_fit_size",
    "chunk_samples",
    "fit_from_statistics",
    "make_plan",
    "sample_statistics",
]

#: Design matrices larger than this are never formed whole: the batch fit then
#: accumulates normal equations over chunks of samples (``solver="auto"``).
LSTSQ_MAX_BYTES = 2 * 2**30

#: Largest float64 array a fit allocates: the ``p x p`` normal equations, or
#: the design kept whole (counted three times: the design, its weighted copy
#: and LAPACK's copy). Larger fits are refused before anything is allocated.
FIT_MAX_BYTES = 16 * 2**30

#: Size of one chunk of design rows on the normal-equations path (at least
#: ``CHUNK_MIN_ROWS`` rows). Small enough for the allocator to reuse the
#: memory of the previous chunk: fresh pages cost more than the arithmetic on
#: some virtual machines.
CHUNK_BYTES = 16 * 2**20

#: Fewest design rows in one chunk: each chunk reads and writes the whole
#: ``p x p`` Gram matrix, which only many rows amortise.
CHUNK_MIN_ROWS = 2048


@dataclass
class FitContext:
    """What the fit path knows of a model, from its ``_begin_fit``.

    Attributes
    ----------
    name : str
        The estimator's class name (for messages).
    structure : object
        Its structure object (design rows, column layout, coefficients).
    mode_of : callable
        ``mode_of() -> EstimationMode``: its estimation mode, from its
        current parameters (a solve after ``set_params(alpha=...)`` on the
        same statistics takes the new ones); :attr:`mode` calls it.
    n_params : int
        Parameters per output column of the solve.
    basis : {"bezier", "fourier"}
        The model's basis (the coefficients are stored in it).
    solver : {"auto", "lstsq", "normal"}
        The solver the estimator asks for.
    validate : callable
        ``validate(X, y) -> (X, Y)``: later samples against the fitted input
        description.
    rows : callable
        ``rows(X, Y, *, basis=None, columns=None) -> (Phi, T)``: the weighted
        design rows and targets of validated samples.
    store : callable
        ``store(W, info, n_samples, final) -> estimator``: the coefficients
        (in the model's basis) and the mode's fitted attributes; ``final``:
        this is the model the fit returns (its last step runs).
    """

    name: str
    structure: object
    mode_of: Callable[[], EstimationMode]
    n_params: int
    basis: str
    solver: str
    validate: Callable
    rows: Callable
    store: Callable

    @property
    def mode(self) -> EstimationMode:
        """The estimation mode of the estimator's current parameters."""
        return self.mode_of()


@dataclass
class FitPlan:
    """What a fit decides once, from its first samples.

    Attributes
    ----------
    ctx : FitContext
        The model's fit context.
    basis : {"bezier", "fourier"}
        Basis of the solve (the coefficients are mapped to the model's).
    solver : {"lstsq", "normal", "dual"}
        ``"lstsq"``: the design is kept; ``"normal"``: normal equations;
        ``"dual"``: the Bayesian mode on a design too wide for its normal
        equations (:mod:`._wide`).
    maps : dict or None
        Per-joint orthonormal maps of plain least squares on normal equations.
    """

    ctx: FitContext
    basis: str
    solver: str
    maps: dict | None = None


@dataclass
class FitStatistics:
    """Everything the estimation needs from the samples.

    Attributes
    ----------
    plan : FitPlan
        How the statistics were formed.
    n_samples : int
        Samples summed.
    x_min, x_max : ndarray of shape (n_features,)
        Column-wise range of the structure's excitation inputs (``X``, and
        the motor velocities where a transmission is set; the diagnostics).
    normal : NormalEquations or None
        The normal equations of the weighted rows (None: ridge on the design).
    design : tuple (Phi, T) or None
        The weighted design and targets, where the mode solves from them.
    """

    plan: FitPlan
    n_samples: int
    x_min: np.ndarray
    x_max: np.ndarray
    normal: NormalEquations | None = None
    design: tuple | None = None

    def merge(self, other: FitStatistics) -> FitStatistics:
        """Add the statistics of other samples into these, in place.

        Parameters
        ----------
        other : FitStatistics
            Normal-equation statistics of the same model.

        Returns
        -------
        self : FitStatistics
            The sum.
        """
        if self.design is not None or other.design is not None:
            raise ValueError("statistics that keep the design cannot be merged.")
        self.normal.merge(other.normal)
        self.n_samples += other.n_samples
        self.x_min = np.minimum(self.x_min, other.x_min)
        self.x_max = np.maximum(self.x_max, other.x_max)
        return self


def begin_fit(estimator, X, y, *, y_range=None, whole=False, solver=None):
    """Validate the first samples and set the estimator up for a fit.

    Parameters
    ----------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        Its parameters are validated; it is reset.
    X : array-like of shape (n_samples, n_features)
        The first samples (all of them for :meth:`fit`).
    y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        Their targets.
    y_range : (ndarray, ndarray) or None
        Column-wise minimum and maximum of all the targets, where the fit
        sees only some of them (``output_weights="auto"``); default: the
        range of ``y``.
    whole : bool, default=False
        ``X`` holds all the samples (:meth:`fit`): their number chooses the
        solver and the basis.
    solver : {"lstsq", "normal"} or None
        Force a solver (batches and clusters take ``"normal"``).

    Returns
    -------
    X : ndarray of shape (n_samples, n_features)
        The validated samples.
    Y : ndarray
        Their validated targets.
    plan : FitPlan
        The fit's plan (its ``ctx`` the model's fit context).
    """
    X, Y, ctx = estimator._begin_fit(X, y, y_range=y_range, whole=whole)
    n_samples = X.shape[0] if whole else None
    plan = make_plan(ctx, X, n_samples=n_samples, solver=solver)
    check_fit_size(plan, n_samples)
    return X, Y, plan


def sample_statistics(plan, X, y, *, out=None, validate=True):
    """The fit statistics of some samples (added into ``out`` if given).

    Parameters
    ----------
    plan : FitPlan
        The fit's plan, from :func:`begin_fit`.
    X : array-like of shape (n_samples, n_features)
        Samples.
    y : array-like of shape (n_samples,) or (n_samples, n_outputs)
        Their targets.
    out : FitStatistics or None
        Statistics to add these samples to (normal equations only).
    validate : bool, default=True
        Validate ``X`` and ``y`` against the fitted input description.

    Returns
    -------
    stats : FitStatistics
        The statistics (``out`` itself where given).
    """
    ctx = plan.ctx
    if validate:
        X, y = ctx.validate(X, y)
    Z = ctx.structure.excitation_inputs(X)
    lo, hi = Z.min(axis=0), Z.max(axis=0)
    if plan.solver in ("dual", "lstsq") and out is not None:
        raise ValueError("statistics that keep the design cannot be merged.")
    if plan.solver == "dual":  # the design of the screening samples is kept
        idx = screening_samples(X.shape[0], ctx.structure.rows_per_sample)
        Phi, T = ctx.rows(X[idx], y[idx], basis=plan.basis)
        return FitStatistics(plan, X.shape[0], lo, hi, None, (Phi, T))
    if plan.solver == "lstsq":  # the design is kept
        Phi, T = ctx.rows(X, y, basis=plan.basis)
        normal = None
        if ctx.mode.keeps_normal_with_design:
            normal = NormalEquations(ctx.n_params, T.shape[1]).add(Phi, T)
        return FitStatistics(plan, X.shape[0], lo, hi, normal, (Phi, T))
    stats = out
    if stats is None:
        normal = NormalEquations(ctx.n_params, ctx.structure.n_columns)
        stats = FitStatistics(plan, 0, lo, hi, normal)
    for Phi, T in _solve_rows(plan, X, y):
        stats.normal.add(Phi, T)
    stats.n_samples += X.shape[0]
    stats.x_min, stats.x_max = np.minimum(stats.x_min, lo), np.maximum(stats.x_max, hi)
    return stats


def _solve_rows(plan, X, Y):
    """The weighted design rows and targets of validated samples in the
    coordinates of the solve, a chunk of samples at a time."""
    ctx = plan.ctx
    layout = ctx.structure.column_layout if plan.maps else None
    step = chunk_samples(ctx.structure.rows_per_sample, ctx.n_params)
    for a in range(0, X.shape[0], step):
        sl = slice(a, a + step)
        Phi, T = ctx.rows(X[sl], Y[sl], basis=plan.basis)
        if plan.maps:
            Phi = layout.map_design(Phi, plan.maps)
        yield Phi, T


def _normal_residual(plan, X, Y, W):
    """``Phi^T (T - Phi W)`` over the samples, in the coordinates of the solve."""
    G = np.zeros_like(W)
    for Phi, T in _solve_rows(plan, X, Y):
        G += Phi.T @ (T - Phi @ W)
    return G


def fit_from_statistics(stats, *, data=None, warm=None, final=True):
    """Estimate the parameters from the statistics and store them.

    Parameters
    ----------
    stats : FitStatistics
        Of all the samples.
    data : (X, Y) or None
        The validated samples, where they are at hand (:meth:`fit`): plain
        least squares on normal equations is then refined by their exact
        residuals (see
        :func:`~._estimation.least_squares.ridge_from_normal_equations`).
    warm : dict or None
        The Bayesian mode stores its precisions there (and the two-stage fit
        of a wide design, plan ``"dual"``, its candidates,
        :func:`~._wide.fit_wide_bayesian`) and, where they are there, starts
        from them: a refit of the same samples with other row weights
        (``output_weights="noise"``).
    final : bool, default=True
        Whether this is the model the fit returns: its last step (the
        positive-definite inertia of the dynamics) runs. False for the fits
        of ``output_weights="noise"``, whose weights move again.

    Returns
    -------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        Fitted.
    """
    plan = stats.plan
    ctx, m = plan.ctx, stats.n_samples
    diag = Diagnostics(ctx)
    diag.warn_if_unexcited(stats.x_min, stats.x_max)
    diag.warn_if_underdetermined(m)
    if plan.solver == "dual":
        if data is None:
            raise ValueError(
                f"the Bayesian fit of {ctx.n_params} parameters runs in "
                "sample space and needs all the samples at hand; use fit."
            )
        W, info, converged = fit_wide_bayesian(ctx, stats, *data, warm=warm)
    else:
        residual = None
        if data is not None and stats.normal is not None:

            def residual(W):
                return _normal_residual(plan, *data, W)

        W, info, converged = ctx.mode.solve(
            ctx, stats, diag=diag, residual=residual, warm=warm
        )
    if not converged:
        warn_user(
            f"the evidence maximisation did not converge in max_iter="
            f"{ctx.mode.max_iter} iterations; increase max_iter.",
            ConvergenceWarning,
        )
    if plan.basis != ctx.basis:
        W = ctx.structure.from_fourier(W)
    return ctx.store(W, info, m, final)


def make_plan(ctx, X, *, n_samples=None, solver=None):
    """The solve basis and solver of a fit whose first samples are ``X``.

    The Bayesian and sparse modes work in Fourier coordinates (their
    groups and supports are defined there); so does plain least squares
    (``alpha=0``), whose solution does not depend on the basis but whose
    conditioning does: the Fourier design is orthogonal on the full
    circle, while the Bezier one of 6 joints is too ill-conditioned for a
    Cholesky factor. The coefficients are then mapped exactly to
    ``basis``. A ridge penalty (``alpha > 0`` or ``"auto"``) is a
    statement about the coefficients of ``basis`` itself, so it is solved
    there; so is the minimum-norm solution of a ``fit`` on fewer equations
    than parameters. Plain least squares from normal equations is solved
    in a basis orthonormal over the first samples' angles
    (:func:`~._estimation.least_squares.orthonormal_maps`).
    """
    structure, mode = ctx.structure, ctx.mode
    p = ctx.n_params
    rows = None if n_samples is None else n_samples * structure.rows_per_sample
    basis = mode.solve_basis(ctx.basis, rows, p)
    known = rows is not None
    solver = mode.solver(
        solver or ctx.solver,
        small=known and rows * p * 8 <= LSTSQ_MAX_BYTES,
        wide=known and p > wide_params() and structure.wide_bayesian,
    )
    return FitPlan(ctx, basis, solver, mode.maps(ctx, basis, solver, X))


def wide_params() -> int:
    """Most parameters whose normal equations fit in ``FIT_MAX_BYTES``: wider
    Bayesian fits on arrays take the two-stage sample-space path (plan
    ``"dual"``)."""
    return int(np.sqrt(FIT_MAX_BYTES / 8.0))


def chunk_samples(rows_per_sample: int, n_params: int) -> int:
    """Samples per chunk of the normal-equations accumulation of a model with
    ``rows_per_sample`` design rows per sample and ``n_params`` columns:
    ``CHUNK_BYTES`` of design, at least ``CHUNK_MIN_ROWS`` rows.

    Parameters
    ----------
    rows_per_sample : int
        Design rows per sample (the joints, for the Lagrangian structure).
    n_params : int
        Design columns.

    Returns
    -------
    n : int
        Samples per chunk (at least 1).
    """
    rows = max(CHUNK_BYTES // (8 * n_params), CHUNK_MIN_ROWS)
    return max(rows // rows_per_sample, 1)


def check_fit_size(plan, n_samples=None):
    """Refuse, before allocating, a fit whose arrays exceed ``FIT_MAX_BYTES``,
    saying how large they are and what fits instead.

    Parameters
    ----------
    plan : FitPlan
        The fit's plan (its solver, its model's context).
    n_samples : int or None
        Number of samples, where known (the design kept whole).
    """
    ctx, mode = plan.ctx, plan.ctx.mode
    p = ctx.n_params
    rps = ctx.structure.rows_per_sample
    name = ctx.name
    limit = FIT_MAX_BYTES / 2**30
    # samples whose design (three copies) fits in the limit
    m_max = int(FIT_MAX_BYTES // (3 * 8 * p * rps))
    determined = -(-p // rps)  # samples that determine every parameter
    lstsq_alt = (
        f"estimation='ridge' with solver='lstsq', which keeps the design "
        f"instead and fits it for at most {m_max} samples"
    )
    if m_max <= 0:
        lstsq_alt = "no solver of this package fits its design in the limit either"
    elif m_max < determined:
        lstsq_alt += (
            f" (fewer than the {determined} that determine every parameter: a "
            f"minimum-norm fit)"
        )
    if plan.solver == "dual":
        need = wide_bytes(p, rps, n_samples)
        if need > FIT_MAX_BYTES:
            raise ValueError(
                f"{name} with {mode.describe(ctx.solver)} and {p} parameters screens "
                f"its columns in sample space with {need / 2**30:.1f} GiB, more "
                f"than the limit of {limit:.0f} GiB; use fewer joints."
            )
        return
    if mode.needs_normal_equations(plan.solver):
        need = 8.0 * p * p
        if need > FIT_MAX_BYTES:
            how = mode.describe(ctx.solver)
            dual = (
                "fit (not fit_batches or fit_dask) with solver='auto', which runs "
                "it in sample space, or "
                if mode.sample_space and ctx.structure.wide_bayesian
                else ""
            )
            raise ValueError(
                f"{name} with {how} and {p} parameters needs {need / 2**30:.1f} "
                f"GiB of normal equations ({p} x {p} float64), more than the "
                f"limit of {limit:.0f} GiB; use {dual}fewer joints, or {lstsq_alt}."
            )
    if plan.solver == "lstsq" and n_samples is not None:
        need = 3 * 8.0 * n_samples * rps * p
        if need > FIT_MAX_BYTES:
            raise ValueError(
                f"{name} with solver='lstsq' keeps the design of {n_samples} "
                f"samples ({n_samples * rps} rows x {p} parameters): "
                f"{need / 2**30:.1f} GiB with its copies, more than the limit of "
                f"{limit:.0f} GiB; use at most {m_max} samples"
                + (
                    f", or solver='normal' ({8.0 * p * p / 2**30:.1f} GiB of "
                    "normal equations, any number of samples)"
                    if 8.0 * p * p <= FIT_MAX_BYTES
                    else ""
                )
                + "."
            )
