"""The physical components of an identified rigid-body model: ``M(q)``,
gravity, Coriolis and friction torques, forward dynamics, energies and
rollouts, with the signatures of the learned models'."""

from __future__ import annotations

import numpy as np
from sklearn.utils.validation import check_is_fitted

from .._forward_dynamics import ForwardDynamicsMixin

__all__ = ["RigidBodyComponentsMixin"]


class RigidBodyComponentsMixin(ForwardDynamicsMixin):
    """Components of :class:`RigidBodyRegressor` from its regressor columns:
    the rigid-body columns (and the armature's) at ``qd = 0`` or ``qdd = 0``,
    the friction columns alone. The identified parameters are the
    minimum-norm ones on the identifiable subspace, so the components are
    those of that solution (unique wherever the data excite them)."""

    def _check_q(self, q, what="q"):
        check_is_fitted(self)
        q = np.asarray(q, dtype=np.float64)
        n = self.robot.n_joints
        if q.ndim != 2 or q.shape[1] != n:
            raise ValueError(
                f"{what} has shape {q.shape}; {self.robot.name} has {n} joints: "
                f"give (n_samples, {n})."
            )
        return q

    def _require(self, term):
        if term == "friction" and not self.friction:
            raise ValueError("the model was fitted with friction=False.")

    def _no_std(self, return_std):
        if return_std:
            raise ValueError(
                "return_std=True needs a model with parameter uncertainty; the "
                "least-squares identification has none (use "
                "SemiParametricRegressor or KBMChainDynamics for intervals)."
            )

    def _torque_parts(self, q, qd, qdd):
        """The rigid-body (with armature) and the friction torques."""
        cols = self._regressor(np.hstack([q, qd, qdd]))
        tau = cols @ self.coef_
        n_f = self._n_friction_columns(q.shape[1])
        if not n_f:
            return tau, np.zeros_like(tau)
        f = cols[:, :, -n_f:] @ self.coef_[-n_f:]
        return tau - f, f

    def inertia_matrix(self, q) -> np.ndarray:
        """The identified inertia matrix ``M(q)`` (armature included).

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints)
            Joint angles (radians).

        Returns
        -------
        M : ndarray of shape (n_samples, n_joints, n_joints)
            Column ``j`` is the torque of ``qdd = e_j`` less gravity.
        """
        q = self._check_q(q)
        m, n = q.shape
        Qr, E = np.repeat(q, n, axis=0), np.tile(np.eye(n), (m, 1))
        z = np.zeros_like(Qr)
        cols = self._torque_parts(Qr, z, E)[0] - self._torque_parts(Qr, z, z)[0]
        return np.swapaxes(cols.reshape(m, n, n), 1, 2)

    def gravity(self, q, return_std=False) -> np.ndarray:
        """The identified gravity torques ``g(q)``.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints)
            Joint angles (radians).
        return_std : bool, default=False
            Not available (raises): least squares gives no uncertainty.

        Returns
        -------
        g : ndarray of shape (n_samples, n_joints)
            Gravity torques (N m).
        """
        self._no_std(return_std)
        q = self._check_q(q)
        z = np.zeros_like(q)
        return self._torque_parts(q, z, z)[0]

    def coriolis(self, q, qd, return_std=False) -> np.ndarray:
        """The identified velocity-product torques ``C(q, qd) qd``.

        Parameters
        ----------
        q, qd : array-like of shape (n_samples, n_joints)
            Joint angles (radians) and velocities (radians per second).
        return_std : bool, default=False
            Not available (raises).

        Returns
        -------
        c : ndarray of shape (n_samples, n_joints)
            Centripetal and Coriolis torques (N m).
        """
        self._no_std(return_std)
        q, qd = self._check_q(q), self._check_q(qd, "qd")
        z = np.zeros_like(q)
        return self._torque_parts(q, qd, z)[0] - self._torque_parts(q, z, z)[0]

    def friction_torque(self, qd, return_std=False) -> np.ndarray:
        """The identified friction torques at velocities ``qd``.

        Parameters
        ----------
        qd : array-like of shape (n_samples, n_joints)
            Joint velocities (radians per second).
        return_std : bool, default=False
            Not available (raises).

        Returns
        -------
        f : ndarray of shape (n_samples, n_joints)
            Friction torques (N m); with a ``transmission``, the motors'
            friction at the joints.
        """
        self._no_std(return_std)
        self._require("friction")
        qd = self._check_q(qd, "qd")
        z = np.zeros_like(qd)
        return self._torque_parts(z, qd, z)[1]

    def _potential(self, q):
        """``V(q)`` of the identified inertial parameters (Pinocchio's
        potential-energy regressor, linear in them)."""
        import pinocchio as pin

        robot, n = self.robot, self.robot.n_joints
        rows = np.array(
            [
                pin.computePotentialEnergyRegressor(
                    robot.model, robot.data, robot.config(a)
                )
                for a in q
            ]
        )
        return rows @ self.coef_[: 10 * n]
