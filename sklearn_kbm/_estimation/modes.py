"""The estimation modes as objects, one per value of ``estimation=``.

A KBM fit picks its mode once (:func:`make_mode`, from the estimator's
parameters) and then asks it, never the string, what to do:

* the basis and the solver of the solve (:meth:`EstimationMode.plan`);
* whether it needs normal equations, for the memory check
  (:meth:`EstimationMode.needs_normal_equations`);
* the coefficients from the fit's statistics (:meth:`EstimationMode.solve`).

The modes work on arrays and on the fit's context (:class:`~.._fit.FitContext`:
the structure, the row callback); the array algorithms are in the modules
beside this one.
"""

from __future__ import annotations

import numpy as np

from ._linalg import symmetrize_upper
from .least_squares import (
    orthonormal_maps,
    ridge_from_normal_equations,
    solve_least_squares,
)
from .matching_pursuit import pursuit_per_output
from .per_output import evidence_per_output

__all__ = ["Bayesian", "EstimationMode", "Ridge", "Sparse", "make_mode"]


class EstimationMode:
    """What every mode answers (the defaults: a Fourier solve on normal
    equations, no posterior).

    Attributes
    ----------
    name : str
        The value of ``estimation=``.
    posterior : bool
        The fit gives a Gaussian posterior (``return_std``, ``noise_std_``).
    minimum_norm : bool
        Fewer equations than parameters give a minimum-norm solution (and a
        warning); the other modes regularise.
    keeps_normal_with_design : bool
        A fit that keeps the design also accumulates its normal equations.
    sample_space : bool
        Designs too wide for their normal equations can be fitted in sample
        space (the two-stage Bayesian fit).
    """

    name = ""
    posterior = False
    minimum_norm = False
    keeps_normal_with_design = False
    sample_space = False

    def check(self, layout, n_params: int) -> None:
        """Cross-parameter checks against the model's column layout."""

    def solve_basis(self, model_basis: str, rows: int | None, n_params: int) -> str:
        """Basis of the solve (the coefficients are mapped to the model's)."""
        return "fourier"

    def solver(self, requested: str, *, small: bool, wide: bool) -> str:
        """The solver for ``requested`` (``"auto"``, ``"lstsq"``, ``"normal"``).

        ``small``: all the samples are at hand and their design fits in
        memory; ``wide``: they are at hand, their normal equations would not
        fit, and the structure can fit in sample space.
        """
        if requested == "auto":
            return "lstsq" if small else "normal"
        return requested

    def describe(self, solver: str) -> str:
        """The mode and solver, as an error message names them."""
        return f"estimation={self.name!r}"

    def needs_normal_equations(self, solver: str) -> bool:
        """Whether the fit forms the ``p x p`` normal equations."""
        return True

    def maps(self, ctx, basis: str, solver: str, X):
        """Per-joint orthonormal maps of the solve (plain least squares on
        normal equations only)."""
        return None

    def solve(self, ctx, stats, *, diag, residual=None, warm=None):
        """Coefficients (in the solve's basis), fitted attributes, converged."""
        raise NotImplementedError


class Ridge(EstimationMode):
    """Least squares with a ridge penalty ``alpha`` (``"auto"``: by GCV;
    candidates: the one GCV prefers; 0: plain least squares)."""

    name = "ridge"
    minimum_norm = True

    def __init__(self, alpha):
        if not isinstance(alpha, str) and np.ndim(alpha) > 0:
            a = np.asarray(alpha, dtype=float)
            if a.ndim != 1 or a.size == 0 or np.any(~np.isfinite(a)) or np.any(a < 0):
                raise ValueError(
                    f"alpha as candidates must be a non-empty 1-D array of "
                    f"non-negative finite values; got {alpha!r}."
                )
            alpha = a
        self.alpha = alpha
        self.plain = (
            not isinstance(alpha, str) and np.ndim(alpha) == 0 and float(alpha) == 0.0
        )

    def solve_basis(self, model_basis, rows, n_params):
        # a penalty is a statement about the model's own coefficients, and so
        # is the minimum-norm solution of fewer equations than parameters;
        # plain least squares does not depend on the basis, but its
        # conditioning does (Fourier columns are orthogonal on the circle)
        if not self.plain or (rows is not None and rows < n_params):
            return model_basis
        return "fourier"

    def needs_normal_equations(self, solver):
        return solver == "normal"

    def describe(self, solver):
        how = "solver='normal'" if solver == "normal" else "chosen for this fit"
        return f"estimation='ridge' on normal equations ({how})"

    def maps(self, ctx, basis, solver, X):
        if solver == "normal" and self.plain and basis == "fourier":
            layout = ctx.structure.column_layout
            return orthonormal_maps(layout, *ctx.structure.joint_angles(X))
        return None

    def solve(self, ctx, stats, *, diag, residual=None, warm=None):
        m, plan = stats.n_samples, stats.plan
        if stats.normal is None:  # on the design
            report = {}
            W, alpha = solve_least_squares(*stats.design, self.alpha, report=report)
            diag.warn_if_rank_deficient(m, plan.basis, **report)
            return W, {"alpha_": alpha, "n_iter_": 1}, True
        W, alpha, rank, null = ridge_from_normal_equations(
            stats.normal,
            self.alpha,
            layout=ctx.structure.column_layout,
            maps=plan.maps,
            residual=residual,
        )
        if alpha == 0.0:
            diag.warn_if_rank_deficient(m, plan.basis, rank, null)
        return W, {"alpha_": alpha, "n_iter_": 1}, True


class Bayesian(EstimationMode):
    """Evidence maximisation with one prior precision per group of columns
    (``prior_groups``) and a noise precision per output."""

    name = "bayesian"
    posterior = True
    keeps_normal_with_design = True
    sample_space = True

    def __init__(self, prior_groups, max_iter, tol):
        self.prior_groups, self.max_iter, self.tol = prior_groups, max_iter, tol

    def check(self, layout, n_params):
        layout.groups(self.prior_groups)  # raises if nonsense

    def solver(self, requested, *, small, wide):
        if requested == "auto" and wide:
            return "dual"  # the two-stage fit in sample space (.._wide)
        return super().solver(requested, small=small, wide=wide)

    def needs_normal_equations(self, solver):
        return solver != "dual"

    def solve(self, ctx, stats, *, diag, residual=None, warm=None):
        A = symmetrize_upper(stats.normal.A)
        W, info, converged = evidence_per_output(
            A,
            stats.normal,
            ctx.structure.column_layout.groups(self.prior_groups),
            max_iter=self.max_iter,
            tol=self.tol,
            design=stats.design,
            starts=None if warm is None else warm.get("starts"),
        )
        if warm is not None:
            warm["starts"] = list(
                zip(np.atleast_1d(info["alpha_"]), np.atleast_2d(info["lambda_"]))
            )
        return W, info, converged


class Sparse(EstimationMode):
    """Orthogonal matching pursuit stopped by an information criterion (on
    normal equations)."""

    name = "sparse"

    def __init__(self, max_terms, criterion):
        self.max_terms, self.criterion = max_terms, criterion

    def solver(self, requested, *, small, wide):
        return "normal"  # the pursuit runs on normal equations

    def solve(self, ctx, stats, *, diag, residual=None, warm=None):
        rows, m = stats.normal.n_rows, stats.n_samples
        if self.max_terms is not None and self.max_terms > rows:
            raise ValueError(
                f"max_terms={self.max_terms} exceeds the {rows} equations of "
                f"the data ({m} samples x {ctx.structure.rows_per_sample} rows "
                f"each): a sparse model cannot have more terms than equations."
            )
        A = symmetrize_upper(stats.normal.A)
        W, info = pursuit_per_output(
            A, stats.normal, max_terms=self.max_terms, criterion=self.criterion
        )
        return W, info, True


def make_mode(estimator) -> EstimationMode:
    """The mode object of an estimator's ``estimation`` and its parameters."""
    name = estimator.estimation
    if name == "bayesian":
        return Bayesian(estimator.prior_groups, estimator.max_iter, estimator.tol)
    if name == "sparse":
        return Sparse(estimator.max_terms, estimator.criterion)
    return Ridge(estimator.alpha)
