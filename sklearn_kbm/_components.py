"""The learned physical components of an inverse-dynamics model.

``M(q)``, the gravity torques ``h(q)``, the Coriolis and centrifugal torques
``C(q, qd) qd`` and friction, each with its posterior standard deviation in
the Bayesian mode: the parts of the fitted torque model at ``qdd = 0`` (or the
inertia coefficients alone), computed by the model's structure object.
"""

from __future__ import annotations

import numpy as np
from sklearn.utils.validation import check_array, check_is_fitted

__all__ = ["DynamicsComponentsMixin"]


class DynamicsComponentsMixin:
    """``inertia_matrix``, ``gravity``, ``coriolis`` and ``friction_torque``
    of a fitted :class:`~sklearn_kbm.KBMInverseDynamics`."""

    def _check_q(self, q, what="q"):
        check_is_fitted(self)
        q = check_array(q, dtype=np.float64, input_name=what)
        if q.shape[1] != self.n_joints_:
            raise ValueError(
                f"{what} has {q.shape[1]} columns; the model has {self.n_joints_} joints."
            )
        return q

    def _require(self, term):
        if term not in self.terms_:
            raise ValueError(f"the model was fitted without the {term!r} term.")

    def inertia_matrix(self, q) -> np.ndarray:
        """Learned joint-space inertia matrix ``M(q)``.

        (No ``return_std``: the ``n x n`` entries are correlated, and a
        standard deviation per entry would not describe that; the torque
        standard deviations of :meth:`predict` carry the uncertainty.)

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints)
            Joint angles (radians).

        Returns
        -------
        M : ndarray of shape (n_samples, n_joints, n_joints)
            The inertia matrix at each ``q`` (kg m^2 for revolute joints);
            symmetric by construction in the Lagrangian structure.
        """
        q = self._check_q(q)
        self._require("inertia")
        return self._structure.inertia_matrix(q, self.coef_)

    def gravity(self, q, return_std=False):
        """Learned gravity torques ``h(q)``.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints)
            Joint angles (radians).
        return_std : bool, default=False
            Also return the posterior standard deviation of each torque (the
            parameter uncertainty; no sensor noise). Bayesian mode only.

        Returns
        -------
        h : ndarray of shape (n_samples, n_joints)
            Learned gravity torques ``h(q)`` [N m].
        h_std : ndarray of shape (n_samples, n_joints)
            Their standard deviations; only if ``return_std``.
        """
        q = self._check_q(q)
        self._require("gravity")
        return self._component(q, np.zeros_like(q), ("gravity",), return_std)

    def coriolis(self, q, qd, return_std=False):
        """Learned centripetal and Coriolis torques, the vector ``C(q, qd) qd``.

        The torques, not the matrix ``C(q, qd)`` (the Robotics Toolbox's
        ``coriolis`` returns the matrix; Pinocchio's ``computeCoriolisMatrix``
        too, and its ``nonLinearEffects`` adds gravity): the Lagrangian
        structure determines ``C qd`` uniquely, while ``C`` itself is defined
        only up to terms with ``N qd = 0``.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints)
            Joint angles (radians).
        qd : array-like of shape (n_samples, n_joints)
            Joint velocities (radians per second).
        return_std : bool, default=False
            Also return the posterior standard deviation (Bayesian mode).

        Returns
        -------
        c : ndarray of shape (n_samples, n_joints)
            Learned Coriolis and centrifugal torques ``C(q, qd) qd`` [N m].
        c_std : ndarray of shape (n_samples, n_joints)
            Their standard deviations; only if ``return_std``.
        """
        q = self._check_q(q)
        qd = self._check_q(qd, "qd")
        self._require("coriolis")
        return self._component(q, qd, ("coriolis",), return_std)

    def friction_torque(self, qd, return_std=False):
        """Learned friction torques at velocities ``qd``.

        The name matches :meth:`sklearn_kbm.datasets.Robot.friction_torque`
        (``friction`` is the parameter that chooses the friction terms).

        Parameters
        ----------
        qd : array-like of shape (n_samples, n_joints)
            Joint velocities (radians per second).
        return_std : bool, default=False
            Also return the posterior standard deviation (Bayesian mode).

        Returns
        -------
        f : ndarray of shape (n_samples, n_joints)
            Learned friction torques [N m], at the joints (with a
            ``transmission``, the motors' friction ``R^T f(R qd)``).
        f_std : ndarray of shape (n_samples, n_joints)
            Their standard deviations; only if ``return_std``.
        """
        qd = self._check_q(qd, "qd")
        terms = tuple(t for t in ("viscous", "coulomb", "stribeck") if t in self.terms_)
        if not terms:
            raise ValueError("the model was fitted with friction=False.")
        return self._component(np.zeros_like(qd), qd, terms, return_std)

    def _component(self, q, qd, terms, return_std=False):
        structure = self._structure
        if not return_std:
            return structure.component(q, qd, terms, self.coef_)
        posterior = self._require_posterior()
        value, rows = structure.component(q, qd, terms, self.coef_, return_design=True)
        return value, np.sqrt(structure.component_variance(posterior, rows))
