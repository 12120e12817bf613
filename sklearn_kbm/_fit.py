"""The one fit path of every KBM estimator, from samples to stored coefficients.

A fit is a sum over samples. Whatever gathers the samples (``fit`` on an
array, ``fit_batches`` on an iterable of blocks, ``fit_dask`` on a cluster),
it runs the same three functions:

1. :func:`begin_fit` - validate the first samples, set the model up (its
   structure object, the row weights from a statistic of the targets), check
   the estimation mode and choose a :class:`FitPlan` (solve basis, solver);
2. :func:`sample_statistics` - the :class:`FitStatistics` of some samples:
   their normal equations (merged over chunks, blocks or workers), or the
   weighted design itself where the mode solves from it;
3. :func:`fit_from_statistics` - the estimation mode on the statistics, the
   coefficients mapped to the model's basis and stored.

What differs between the models (design rows, layout, coefficient shapes)
lives in their structure object (:mod:`._structures`); how parameters are
estimated from a design or its statistics lives in :mod:`._estimation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.exceptions import ConvergenceWarning

from ._diagnostics import Diagnostics
from ._estimation._linalg import symmetrize_upper
from ._estimation.evidence import evidence_per_output
from ._estimation.least_squares import (
    NormalEquations,
    orthonormal_maps,
    ridge_from_normal_equations,
    solve_least_squares,
)
from ._estimation.matching_pursuit import pursuit_per_output
from ._warnings import warn_user
from ._wide import fit_wide_bayesian, screening_samples, wide_bytes

__all__ = [
    "LSTSQ_MAX_BYTES",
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
class FitPlan:
    """What a fit decides once, from its first samples.

    Attributes
    ----------
    basis : {"bezier", "fourier"}
        Basis of the solve (the coefficients are mapped to the model's).
    solver : {"lstsq", "normal", "dual"}
        ``"lstsq"``: the design is kept; ``"normal"``: normal equations;
        ``"dual"``: the Bayesian mode on a design too wide for its normal
        equations (:mod:`._wide`).
    maps : dict or None
        Per-joint orthonormal maps of plain least squares on normal equations.
    """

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
        The fit's plan.
    """
    estimator._validate_params()
    if not whole and estimator._weights_from_noise():
        raise ValueError(
            "output_weights='noise' refits the model with the noise of each "
            "joint, which needs all the samples at hand; use fit, or pass the "
            "output_weights_ of a fit with output_weights='noise' (on a subset "
            "of the samples) as output_weights."
        )
    X, Y = estimator._validate_Xy(X, y, reset=True)
    if y_range is None:
        y_range = (np.min(Y, axis=0), np.max(Y, axis=0))
    estimator._setup(X, Y, y_range=y_range)
    estimator._check_mode_parameters()
    n_samples = X.shape[0] if whole else None
    plan = make_plan(estimator, X, n_samples=n_samples, solver=solver)
    check_fit_size(estimator, plan, n_samples)
    return X, Y, plan


def sample_statistics(estimator, plan, X, y, *, out=None, validate=True):
    """The fit statistics of some samples (added into ``out`` if given).

    Parameters
    ----------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        Set up by :func:`begin_fit`.
    plan : FitPlan
        The fit's plan.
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
    if validate:
        X, y = estimator._validate_Xy(X, y, reset=False)
    Z = estimator._structure.excitation_inputs(X)
    lo, hi = Z.min(axis=0), Z.max(axis=0)
    if plan.solver in ("dual", "lstsq") and out is not None:
        raise ValueError("statistics that keep the design cannot be merged.")
    if plan.solver == "dual":  # the design of the screening samples is kept
        idx = screening_samples(X.shape[0], estimator._structure.rows_per_sample)
        Phi, T = estimator._weighted_rows(X[idx], y[idx], basis=plan.basis)
        return FitStatistics(plan, X.shape[0], lo, hi, None, (Phi, T))
    if plan.solver == "lstsq":  # the design is kept
        Phi, T = estimator._weighted_rows(X, y, basis=plan.basis)
        normal = None
        if estimator.estimation == "bayesian":
            normal = NormalEquations(estimator.n_params_, T.shape[1]).add(Phi, T)
        return FitStatistics(plan, X.shape[0], lo, hi, normal, (Phi, T))
    stats = out
    if stats is None:
        normal = NormalEquations(estimator.n_params_, estimator._structure.n_columns)
        stats = FitStatistics(plan, 0, lo, hi, normal)
    for Phi, T in _solve_rows(estimator, plan, X, y):
        stats.normal.add(Phi, T)
    stats.n_samples += X.shape[0]
    stats.x_min, stats.x_max = np.minimum(stats.x_min, lo), np.maximum(stats.x_max, hi)
    return stats


def _solve_rows(estimator, plan, X, Y):
    """The weighted design rows and targets of validated samples in the
    coordinates of the solve, a chunk of samples at a time."""
    layout = estimator._structure.column_layout if plan.maps else None
    step = chunk_samples(estimator)
    for a in range(0, X.shape[0], step):
        sl = slice(a, a + step)
        Phi, T = estimator._weighted_rows(X[sl], Y[sl], basis=plan.basis)
        if plan.maps:
            Phi = layout.map_design(Phi, plan.maps)
        yield Phi, T


def _normal_residual(estimator, plan, X, Y, W):
    """``Phi^T (T - Phi W)`` over the samples, in the coordinates of the solve."""
    G = np.zeros_like(W)
    for Phi, T in _solve_rows(estimator, plan, X, Y):
        G += Phi.T @ (T - Phi @ W)
    return G


def fit_from_statistics(estimator, stats, *, data=None, warm=None, final=True):
    """Estimate the parameters from the statistics and store them.

    Parameters
    ----------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        Set up by :func:`begin_fit`.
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
        Whether this is the model the fit returns: its ``_finish_batch``
        step (the positive-definite inertia of the dynamics) runs. False for
        the fits of ``output_weights="noise"``, whose weights move again.

    Returns
    -------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        Fitted.
    """
    diag = Diagnostics(estimator)
    diag.warn_if_unexcited(stats.x_min, stats.x_max)
    m, plan = stats.n_samples, stats.plan
    diag.warn_if_underdetermined(m)
    structure = estimator._structure
    if plan.solver == "dual":
        if data is None:
            raise ValueError(
                f"the Bayesian fit of {estimator.n_params_} parameters runs in "
                "sample space and needs all the samples at hand; use fit."
            )
        W, info, converged = fit_wide_bayesian(estimator, stats, *data, warm=warm)
        _warn_unconverged(estimator, converged)
    elif stats.normal is None:  # ridge on the design
        report = {}
        W, alpha = solve_least_squares(
            *stats.design, estimator._check_alpha(), report=report
        )
        diag.warn_if_rank_deficient(m, plan.basis, **report)
        info = {"alpha_": alpha, "n_iter_": 1}
    elif estimator.estimation == "ridge":
        residual = None
        if data is not None:

            def residual(W):
                return _normal_residual(estimator, plan, *data, W)

        W, alpha, rank, null = ridge_from_normal_equations(
            stats.normal,
            estimator._check_alpha(),
            layout=structure.column_layout,
            maps=plan.maps,
            residual=residual,
        )
        if alpha == 0.0:
            diag.warn_if_rank_deficient(m, plan.basis, rank, null)
        info = {"alpha_": alpha, "n_iter_": 1}
    else:
        A = symmetrize_upper(stats.normal.A)
        if estimator.estimation == "bayesian":
            W, info, converged = evidence_per_output(
                A,
                stats.normal,
                structure.column_layout.groups(estimator.prior_groups),
                max_iter=estimator.max_iter,
                tol=estimator.tol,
                design=stats.design,
                starts=None if warm is None else warm.get("starts"),
            )
            if warm is not None:
                warm["starts"] = list(
                    zip(np.atleast_1d(info["alpha_"]), np.atleast_2d(info["lambda_"]))
                )
            _warn_unconverged(estimator, converged)
        else:
            estimator._check_max_terms(stats.normal.n_rows, m)
            W, info = pursuit_per_output(
                A,
                stats.normal,
                max_terms=estimator.max_terms,
                criterion=estimator.criterion,
            )
    if plan.basis != estimator.basis:
        W = structure.from_fourier(W)
    estimator._store_batch(W, info, m)
    return estimator._finish_batch() if final else estimator


def _warn_unconverged(estimator, converged):
    if not converged:
        warn_user(
            f"the evidence maximisation did not converge in max_iter="
            f"{estimator.max_iter} iterations; increase max_iter.",
            ConvergenceWarning,
        )


def make_plan(estimator, X, *, n_samples=None, solver=None):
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
    structure = estimator._structure
    p, rows_per_sample = estimator.n_params_, structure.rows_per_sample
    rows = None if n_samples is None else n_samples * rows_per_sample
    basis = "fourier"
    if estimator.estimation == "ridge" and (
        not estimator._plain_least_squares or (rows is not None and rows < p)
    ):
        basis = estimator.basis
    solver = solver or estimator.solver
    if estimator.estimation == "sparse":  # the pursuit runs on normal equations
        solver = "normal"
    elif (
        estimator.estimation == "bayesian"
        and solver == "auto"
        and rows is not None
        and p > wide_params()
        and structure.wide_bayesian
    ):
        solver = "dual"
    elif solver == "auto":
        small = rows is not None and rows * p * 8 <= LSTSQ_MAX_BYTES
        solver = "lstsq" if small else "normal"
    maps = None
    if solver == "normal" and estimator._plain_least_squares and basis == "fourier":
        maps = orthonormal_maps(structure.column_layout, *structure.joint_angles(X))
    return FitPlan(basis, solver, maps)


def wide_params() -> int:
    """Most parameters whose normal equations fit in ``FIT_MAX_BYTES``: wider
    Bayesian fits on arrays take the two-stage sample-space path (plan
    ``"dual"``)."""
    return int(np.sqrt(FIT_MAX_BYTES / 8.0))


def chunk_samples(estimator) -> int:
    """Samples per chunk of the normal-equations accumulation of a set-up
    estimator (``CHUNK_BYTES`` of design, at least ``CHUNK_MIN_ROWS`` rows)."""
    rps = estimator._structure.rows_per_sample
    rows = max(CHUNK_BYTES // (8 * estimator.n_params_), CHUNK_MIN_ROWS)
    return max(rows // rps, 1)


def check_fit_size(estimator, plan, n_samples=None):
    """Refuse, before allocating, a fit whose arrays exceed ``FIT_MAX_BYTES``,
    saying how large they are and what fits instead.

    Parameters
    ----------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        Set up (its parameter count known).
    plan : FitPlan
        The fit's plan (its solver).
    n_samples : int or None
        Number of samples, where known (the design kept whole).
    """
    p = estimator.n_params_
    rps = estimator._structure.rows_per_sample
    name = type(estimator).__name__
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
                f"{name} with estimation='bayesian' and {p} parameters screens "
                f"its columns in sample space with {need / 2**30:.1f} GiB, more "
                f"than the limit of {limit:.0f} GiB; use fewer joints."
            )
        return
    if plan.solver == "normal" or estimator.estimation != "ridge":
        need = 8.0 * p * p
        if need > FIT_MAX_BYTES:
            how = (
                f"estimation={estimator.estimation!r}"
                if estimator.estimation != "ridge"
                else "estimation='ridge' on normal equations"
                + (
                    f" (solver={estimator.solver!r})"
                    if estimator.solver == "normal"
                    else " (chosen for this fit)"
                )
            )
            dual = (
                "fit (not fit_batches or fit_dask) with solver='auto', which runs "
                "it in sample space, or "
                if estimator.estimation == "bayesian"
                and estimator._structure.wide_bayesian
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
