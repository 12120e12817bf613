"""The learned physical parts of a fitted factored chain.

``M(q)``, the gravity torques ``g(q)``, the velocity-product torques
``C(q, qd) qd`` and the friction torques of a
:class:`~sklearn_kbm.KBMChainDynamics`: its Newton-Euler recursion with the
learned geometry and inertial parameters, run with the terms switched off
that a part does not hold, and its geometry-free columns (armature,
friction) times their coefficients.
"""

from __future__ import annotations

import numpy as np
from sklearn.utils.validation import check_is_fitted

from .._forward_dynamics import ForwardDynamicsMixin
from .fit import ChainProblem
from .newton_euler import chain_frames, chain_torques

__all__ = ["ChainComponentsMixin"]


class ChainComponentsMixin(ForwardDynamicsMixin):
    """``inertia_matrix``, ``gravity``, ``coriolis`` and ``friction_torque``
    of a fitted :class:`~sklearn_kbm.KBMChainDynamics`, and the shared
    ``forward_dynamics``, ``kinetic_energy``, ``potential_energy`` and
    ``simulate`` (:class:`~sklearn_kbm._forward_dynamics.ForwardDynamicsMixin`)."""

    def _check_q(self, q, what="q"):
        return self._angles(q, what)[0]

    def _require(self, term):
        """The chain has every term: inertia, gravity, velocity products."""

    def _potential(self, q):
        """``V(q) = -sum_k g . (m_k o_k + R_k h_k)`` in the frame of joint 0
        (zero with every link's centre of mass at the base's origin)."""
        n = self.n_joints_
        R, p = chain_frames(self.geometry_, q)
        params = self.coef_[: 10 * n].reshape(n, 10)
        moment = params[:, 0, None] * p + np.einsum("nkij,kj->nki", R, params[:, 1:4])
        return -np.einsum("i,nki->n", self.gravity_vector_, moment)

    def _rigid(self, q, qd, qdd, gravity=True):
        n = self.n_joints_
        return chain_torques(
            self.geometry_,
            q,
            qd,
            qdd,
            inertial=self.coef_[: 10 * n],
            g=self.gravity_magnitude if gravity else 0.0,
        )

    def _angles(self, Q, what="q"):
        check_is_fitted(self)
        Q = np.asarray(Q, dtype=np.float64)
        single = Q.ndim == 1
        Q = np.atleast_2d(Q)
        if Q.ndim != 2 or Q.shape[1] != self.n_joints_:
            raise ValueError(
                f"{what} has shape {np.shape(Q)}; the model has {self.n_joints_} "
                f"joints: give ({self.n_joints_},) or (n_samples, {self.n_joints_})."
            )
        return Q, single

    def inertia_matrix(self, q) -> np.ndarray:
        """The learned inertia matrix ``M(q)``, armature included.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (rad).

        Returns
        -------
        M : ndarray of shape (n_samples, n_joints, n_joints) or (n_joints, n_joints)
            Symmetric; ``M(q) qdd`` is the torque of the accelerations.
        """
        Q, single = self._angles(q)
        m, n = Q.shape
        eye = np.eye(n)
        Qr = np.repeat(Q, n, axis=0)
        E = np.tile(eye, (m, 1))
        cols = self._rigid(Qr, np.zeros_like(Qr), E, gravity=False).reshape(m, n, n)
        M = np.swapaxes(cols, 1, 2)  # column j is the torque of qdd = e_j
        if self.armature:
            J = np.diag(self.coef_[10 * n : 11 * n])
            R = self.transmission_
            M = M + (J if R is None else R.T @ J @ R)[None]
        return M[0] if single else M

    def gravity(self, q, return_std=False):
        """The learned gravity torques ``g(q)`` (no friction).

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (rad).
        return_std : bool, default=False
            Also return their standard deviations from the parameters'
            uncertainty (Laplace, as in :meth:`predict`, without the noise).

        Returns
        -------
        g : ndarray of shape (n_samples, n_joints) or (n_joints,)
            The torques that hold the arm still at ``q`` (N m).
        g_std : ndarray of the same shape
            Only if ``return_std``.
        """
        Q, single = self._angles(q)
        z = np.zeros_like(Q)
        tau = self._rigid(Q, z, z)
        return self._with_std(tau, Q, z, single, return_std, gravity=True)

    def coriolis(self, q, qd, return_std=False):
        """The learned velocity-product torques ``C(q, qd) qd`` (no friction).

        Parameters
        ----------
        q, qd : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (rad) and velocities (rad/s).
        return_std : bool, default=False
            Also return their standard deviations (as :meth:`gravity`).

        Returns
        -------
        c : ndarray of shape (n_samples, n_joints) or (n_joints,)
            Centripetal and Coriolis torques (N m).
        c_std : ndarray of the same shape
            Only if ``return_std``.
        """
        Q, single = self._angles(q)
        Qd, _ = self._angles(qd, "qd")
        tau = self._rigid(Q, Qd, np.zeros_like(Q), gravity=False)
        return self._with_std(tau, Q, Qd, single, return_std, gravity=False)

    def _with_std(self, tau, Q, Qd, single, return_std, *, gravity):
        """``tau`` (the rigid-body torques at ``qdd = 0``), and with
        ``return_std`` their standard deviations: the rows of the model
        linearised in every parameter (geometry and inertial), with the
        friction and armature columns zero, through the Laplace covariance."""
        if not return_std:
            return tau[0] if single else tau
        z = np.zeros_like(Q)
        w = self.output_weights_
        problem = ChainProblem(
            Q,
            Qd,
            z,
            np.zeros_like(tau),
            w,
            np.zeros_like(self._extra(Qd, z)),
            g=self.gravity_magnitude if gravity else 0.0,
            rcond=self.rcond,
        )
        G = np.concatenate(
            [
                problem.torque_jacobian(
                    self.geometry_, self.coef_[: 10 * self.n_joints_]
                ),
                problem.design(self.geometry_),
            ],
            axis=1,
        )
        std = np.sqrt(((G @ self._cov_root) ** 2).sum(axis=1)).reshape(tau.shape) / w
        return (tau[0], std[0]) if single else (tau, std)

    def friction_torque(self, qd, return_std=False):
        """The learned friction torques at velocities ``qd``.

        The name matches :meth:`sklearn_kbm.KBMInverseDynamics.friction_torque`
        and :meth:`sklearn_kbm.datasets.Robot.friction_torque`.

        Parameters
        ----------
        qd : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint velocities (rad/s).
        return_std : bool, default=False
            Also return their standard deviations from the parameters'
            uncertainty (Laplace, as in :meth:`predict`, without the noise).

        Returns
        -------
        f : ndarray of shape (n_samples, n_joints) or (n_joints,)
            Viscous, Coulomb and Stribeck torques at the joints (N m); with a
            ``transmission``, the motors' friction ``R^T f(R qd)``.
        f_std : ndarray of the same shape
            Only if ``return_std``.

        Examples
        --------
        >>> from sklearn_kbm import KBMChainDynamics
        >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
        >>> robot = load_robot("puma560", n_joints=2, friction=True)
        >>> X, y = make_inverse_dynamics(robot, 100, random_state=0)
        >>> model = KBMChainDynamics(friction=True, random_state=0).fit(X, y)
        >>> qd = [[0.5, -0.2]]
        >>> err = model.friction_torque(qd) - robot.friction_torque(qd)
        >>> bool(abs(err).max() < 1e-8)
        True
        """
        if not self.friction:
            check_is_fitted(self)
            raise ValueError("the model was fitted with friction=False.")
        Qd, single = self._angles(qd, what="qd")
        E = self._extra(Qd, np.zeros_like(Qd))
        if self.armature:  # the armature columns (of qdd = 0) hold no friction
            E = E[:, :, self.n_joints_ :]
        n_friction = E.shape[2]
        f = E @ self.coef_[-n_friction:]
        if not return_std:
            return f[0] if single else f
        # rows of the linearised model: zero on the geometry and the inertial
        # parameters, the friction columns on their coefficients
        std = np.sqrt(((E @ self._cov_root[-n_friction:]) ** 2).sum(axis=-1))
        if single:
            return f[0], std[0]
        return f, std
