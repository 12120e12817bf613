"""The fit of a :class:`~sklearn_kbm.KBMChainDynamics` after validation:
the geometry's multistart search, its refinement on all rows, the
consistent solve (and the geometry's descent under it), and the Laplace
uncertainty."""

from __future__ import annotations

from functools import partial

import numpy as np
from sklearn.exceptions import ConvergenceWarning

from .._warnings import warn_user
from .fit import canonical_geometry, levenberg_marquardt, multistart, wrap_angles
from .newton_euler import gravity_vector, split_geometry
from .refine import consistent_geometry
from .snap import snap_geometry

__all__ = ["COMPROMISE", "EXACT_COST", "ChainSearchMixin"]

#: A start whose cost is below this share of the targets' energy is exact.
EXACT_COST = 1e-20
#: A consistent cost above the unconstrained one by more than this share
#: starts the descent of the geometry under the consistent cost.
COMPROMISE = 1e-3


class ChainSearchMixin:
    """``_search`` and ``_set_uncertainty``: what ``fit`` runs on validated
    rows."""

    def _search(self, X, Y, rows, gen):
        """The multistart on ``rows``, the refinement on all rows."""
        n, m = self.n_joints_, len(X)
        screen = self._problem(X[rows], Y[rows])
        (theta, _, _, _), self.start_costs_ = multistart(
            screen,
            self.n_starts,
            gen,
            max_iter=self.max_iter,
            length=self.length_scale,
            exact=EXACT_COST,
            n_jobs=self.n_jobs,
        )
        costs = self.start_costs_
        best = costs.min()
        if best >= EXACT_COST and (costs <= 1.001 * best).sum() < 2:
            warn_user(
                f"the geometry search's lowest cost ({best:.3g} of the targets' "
                f"energy) was reached by one of {costs.size} starts only; the "
                "global minimum may have been missed: raise n_starts (or read "
                "start_costs_).",
                ConvergenceWarning,
            )
        full = self._problem(X, Y) if len(rows) < m else screen
        theta, coef, cost, self.n_iter_ = levenberg_marquardt(
            full, theta, max_iter=self.max_iter
        )
        if self.physical:
            theta = canonical_geometry(full, theta, max_iter=self.max_iter)
        theta = wrap_angles(theta)
        coef, r, _, self.rank_ = full.solve(theta)
        self.unconstrained_cost_ = float(r @ r) / full.norm2 if full.norm2 > 0 else 0.0
        theta, coef, r = self._returned(full, theta)
        self.snapped_ = np.zeros(theta.size, bool)
        if self.snap_geometry:
            theta, coef, r, self.snapped_, free = snap_geometry(
                full,
                theta,
                coef,
                r,
                partial(self._returned, full),
                max_iter=self.max_iter,
            )
            # the snapped values are the model's: its uncertainty, the
            # adaptation's basis and the payload's refinement keep them
            full.free = free
        self.geometry_, self.coef_ = theta, coef
        self._set_links()
        beta, gamma, self.dh_ = split_geometry(theta, n)
        self.gravity_vector_ = gravity_vector(beta, gamma, self.gravity_magnitude)
        self.cost_ = float(r @ r) / full.norm2 if full.norm2 > 0 else 0.0
        self._set_uncertainty(full, r)
        self._init_adaptation(full)

    def _returned(self, full, theta):
        """The fit returned from a geometry: the minimum-norm parameters, or
        with ``physical`` the consistent ones and, where they compromise
        the fit, the geometry's descent under them."""
        if not self.physical:
            coef, r, _, _ = full.solve(theta)
            return theta, coef, r
        coef, r = self._physical(full, theta)
        # (the noise prior's own price is far smaller: 2e-4 of the cost
        # on a 6-joint UR5 at 5 % noise, where the search's geometry cost
        # 7.5e-3 more and the descent took it back)
        limit = (1 + COMPROMISE) * self.unconstrained_cost_ * full.norm2
        if float(r @ r) > limit:
            theta, coef, r, _ = consistent_geometry(
                full,
                theta,
                lambda t: self._physical(full, t),
                max_iter=self.max_iter,
                floor=self.unconstrained_cost_ * full.norm2,
            )
            theta = wrap_angles(theta)
        return theta, coef, r

    def _set_uncertainty(self, problem, r):
        """The noise per joint and the Laplace covariance of all parameters."""
        n, m = self.n_joints_, problem.n_samples
        # over the identifiable directions of (geometry, linear) at the
        # solution, scaled by the weighted residual variance
        self._cov_root, dof = problem.laplace_root(self.geometry_, self.coef_, r)
        R = r.reshape(m, n) / self.output_weights_
        per_joint = max(m - dof / n, 1.0)
        self.noise_std_ = np.sqrt((R**2).sum(axis=0) / per_joint)
