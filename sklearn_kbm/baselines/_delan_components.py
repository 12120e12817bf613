"""The physical components of a fitted :class:`DeLaNRegressor` (its networks'
``M``, ``dV/dq``, Coriolis and friction), with the signatures of every torque
model's; forward dynamics, energies and rollouts from the shared mixin."""

from __future__ import annotations

import numpy as np
from sklearn.utils.validation import check_is_fitted

from .._forward_dynamics import ForwardDynamicsMixin

__all__ = ["DeLaNComponentsMixin"]


def _no_std(return_std):
    if return_std:
        raise ValueError(
            "DeLaNRegressor has no uncertainty: use return_std=False (the "
            "network is a point estimate)."
        )


class DeLaNComponentsMixin(ForwardDynamicsMixin):
    """Components of the networks (``self._call`` evaluates them)."""

    def _check_q(self, Q, what="q"):
        check_is_fitted(self)
        Q = np.asarray(Q, dtype=np.float64)
        if Q.ndim != 2 or Q.shape[1] != self.n_joints_ or not np.isfinite(Q).all():
            raise ValueError(
                f"{what} has shape {np.shape(Q)}; the model has {self.n_joints_} "
                f"joints: give finite ({self.n_joints_},) or "
                f"(n_samples, {self.n_joints_})."
            )
        return Q

    def _angles(self, Q, what="q"):
        single = np.ndim(Q) == 1
        return self._check_q(np.atleast_2d(np.asarray(Q, dtype=np.float64)), what), (
            single
        )

    def _require(self, term):
        """The network has every term."""

    def _potential(self, q):
        return self._call("potential", q)

    def inertia_matrix(self, q) -> np.ndarray:
        """The learned inertia matrix ``M(q) = L(q) L(q)^T``.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (rad).

        Returns
        -------
        M : ndarray of shape (n_samples, n_joints, n_joints) or (n_joints, n_joints)
            Symmetric positive definite.
        """
        q, single = self._angles(q)
        M = self._call("mass", q)
        return M[0] if single else M

    def gravity(self, q, return_std: bool = False) -> np.ndarray:
        """The learned gravity torques ``g(q) = dV/dq``.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (rad).

        return_std : bool, default=False
            Not available: the network gives no uncertainty (raises).

        Returns
        -------
        g : ndarray of shape (n_samples, n_joints) or (n_joints,)
            Torques that hold the arm still at ``q`` (N m), friction aside.
        """
        _no_std(return_std)
        q, single = self._angles(q)
        g = self._call("gravity", q)
        return g[0] if single else g

    def coriolis(self, q, qd, return_std: bool = False) -> np.ndarray:
        """The learned velocity-product torques ``C(q, qd) qd``.

        ``dM/dt qd - d/dq (qd^T M(q) qd / 2)`` of the learned ``M``.

        Parameters
        ----------
        q, qd : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (rad) and velocities (rad/s).
        return_std : bool, default=False
            Not available: the network gives no uncertainty (raises).

        Returns
        -------
        c : ndarray of shape (n_samples, n_joints) or (n_joints,)
            Centripetal and Coriolis torques (N m).
        """
        _no_std(return_std)
        (q, qd), single = self._states(q, qd, names=("q", "qd"))
        c = self._call("coriolis", q, qd)
        return c[0] if single else c

    def friction_torque(self, qd, return_std: bool = False) -> np.ndarray:
        """The learned friction torques ``b qd + c sign(qd)``.

        Parameters
        ----------
        qd : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint velocities (rad/s).
        return_std : bool, default=False
            Not available: the network gives no uncertainty (raises).

        Returns
        -------
        f : ndarray of shape (n_samples, n_joints) or (n_joints,)
            Viscous and Coulomb torques (N m).
        """
        _no_std(return_std)
        qd, single = self._angles(qd, "qd")
        if not self._config[3]:
            raise ValueError("the model was fitted with friction=False.")
        f = self._call("friction", qd)
        return f[0] if single else f
