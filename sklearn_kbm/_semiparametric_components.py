"""The physical components of a semi-parametric model: those of its physics
model plus the gated ones of its residual model, where both give them."""

from __future__ import annotations

import numpy as np
from sklearn.utils.validation import check_is_fitted

from ._forward_dynamics import ForwardDynamicsMixin

__all__ = ["SumComponentsMixin"]


class SumComponentsMixin(ForwardDynamicsMixin):
    """``inertia_matrix``, ``gravity``, ``coriolis``, ``friction_torque`` (and
    through them ``forward_dynamics``, the energies and ``simulate``) of
    ``physics_ + gate_ * residual_``, the sum :meth:`predict` gives: joint
    ``j``'s torque is ``physics_j + c_j residual_j``, so row ``j`` of each
    component is the physics' row plus ``c_j`` times the residual's.
    Standard deviations are the residual model's times ``interval_scale_``
    (the physics model's parameters taken as known, as in :meth:`predict`)."""

    def _check_q(self, q, what="q"):
        check_is_fitted(self)
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        n = self.n_features_in_ // 3
        if q.ndim != 2 or q.shape[1] != n:
            raise ValueError(f"{what} has shape {q.shape}; the model has {n} joints.")
        return q

    def _require(self, term):
        self._models_with("inertia_matrix")

    def _models_with(self, name):
        check_is_fitted(self)
        models = (self.physics_, self.residual_)
        lacking = [type(m).__name__ for m in models if not hasattr(m, name)]
        if lacking:
            raise ValueError(
                f"{name} of the semi-parametric model is its physics model's "
                f"plus its residual model's; {' and '.join(lacking)} has none."
            )
        return models

    def _sum(self, name, args, return_std, rows=None, *, optional=False):
        """``physics.name(*args) + gate * residual.name(*args)``; ``optional``:
        a model fitted without the term (friction) contributes zeros."""
        physics, residual = self._models_with(name)
        gate = self.gate_ if rows is None else rows

        def part(model, **kw):
            try:
                return getattr(model, name)(*args, **kw)
            except ValueError:
                if not optional or "without" not in _fitted_terms(model, name):
                    raise
                zero = np.zeros_like(args[0])
                return (zero, zero) if kw else zero

        base = part(physics)
        if not return_std:
            return base + gate * part(residual)
        if self.interval_scale_ is None:
            raise ValueError(
                f"return_std=True needs a residual model with standard "
                f"deviations; {type(residual).__name__} has none."
            )
        r, std = part(residual, return_std=True)
        return base + gate * r, self.interval_scale_ * std

    def inertia_matrix(self, q) -> np.ndarray:
        """``M(q)`` of the sum: the physics' plus the gated residual's.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints)
            Joint angles (radians).

        Returns
        -------
        M : ndarray of shape (n_samples, n_joints, n_joints)
            Row ``j`` scaled by the gate ``c_j`` in the residual's part
            (symmetric where the gates are equal).
        """
        q = self._check_q(q)
        return self._sum("inertia_matrix", (q,), False, rows=self.gate_[:, None])

    def gravity(self, q, return_std=False):
        """Gravity torques of the sum.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints)
            Joint angles (radians).
        return_std : bool, default=False
            Also return their standard deviations (the residual model's).

        Returns
        -------
        g : ndarray of shape (n_samples, n_joints)
            Gravity torques (N m).
        g_std : ndarray of the same shape
            Only if ``return_std``.
        """
        return self._sum("gravity", (self._check_q(q),), return_std)

    def coriolis(self, q, qd, return_std=False):
        """Velocity-product torques ``C(q, qd) qd`` of the sum.

        Parameters
        ----------
        q, qd : array-like of shape (n_samples, n_joints)
            Joint angles (radians) and velocities (radians per second).
        return_std : bool, default=False
            Also return their standard deviations (the residual model's).

        Returns
        -------
        c : ndarray of shape (n_samples, n_joints)
            Centripetal and Coriolis torques (N m).
        c_std : ndarray of the same shape
            Only if ``return_std``.
        """
        args = (self._check_q(q), self._check_q(qd, "qd"))
        return self._sum("coriolis", args, return_std)

    def friction_torque(self, qd, return_std=False):
        """Friction torques of the sum.

        Parameters
        ----------
        qd : array-like of shape (n_samples, n_joints)
            Joint velocities (radians per second).
        return_std : bool, default=False
            Also return their standard deviations (the residual model's).

        Returns
        -------
        f : ndarray of shape (n_samples, n_joints)
            Friction torques (N m).
        f_std : ndarray of the same shape
            Only if ``return_std``.
        """
        qd = self._check_q(qd, "qd")
        return self._sum("friction_torque", (qd,), return_std, optional=True)

    def _potential(self, q):
        physics, residual = self._models_with("potential_energy")
        if np.ptp(self.gate_) > 0:
            raise ValueError(
                f"the gated sum has no potential: its joints weigh the residual "
                f"model by different gates {np.round(self.gate_, 3)}, and their "
                f"gravity torques are then no gradient."
            )
        c = float(self.gate_[0])
        return physics.potential_energy(q) + c * residual.potential_energy(q)


def _fitted_terms(model, name):
    """``"without"`` where ``model`` was fitted without the term ``name``
    needs (its error says so), else ``""``."""
    try:
        getattr(model, name)(np.zeros((1, model.n_features_in_ // 3)))
    except ValueError as exc:
        return "without" if "friction" in str(exc) else ""
    return ""
