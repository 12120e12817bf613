"""ChainRLSEvaluator: one sample of a fitted chain, adapted by recursive
least squares at control rate."""

from __future__ import annotations

import numpy as np

__all__ = ["ChainRLSEvaluator"]


class ChainRLSEvaluator:
    """Torques of a fitted :class:`~sklearn_kbm.KBMChainDynamics` that adapt
    to measured samples, one at a time.

    The chain's torques are ``tau = Phi(q, qd, qdd) x``: Pinocchio's joint
    torque regressor of the exported model (the links' ten parameters each,
    in the learned frames) beside the joint terms' columns. ``rls_step``
    runs one step of recursive least squares on ``x`` with forgetting,
    within the directions the fit determined (``rls_basis_``), from the
    model's state (``coef_``, ``rls_covariance_``): the same recursion as
    :meth:`KBMChainDynamics.partial_fit`, one sample per call. A snapshot:
    it does not change the estimator.

    Parameters
    ----------
    model : KBMChainDynamics
        A fitted model whose links have a rigid-body form (``physical=True``).
    forgetting_factor : float, default=1.0
        ``lambda`` in (0, 1] per step.
    inflation : float, default=1.0
        Factor on the model's covariance at the start (above 1: trust the
        fit less, adapt faster; on top of the model's ``rls_inflation``).

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm import KBMChainDynamics
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> X, y = make_inverse_dynamics(load_robot("ur5", n_joints=2), 60, random_state=0)
    >>> model = KBMChainDynamics(random_state=0).fit(X, y)
    >>> ev = model.adaptive_predictor(forgetting_factor=0.99)
    >>> q, qd, qdd = X[0, :2], X[0, 2:4], X[0, 4:]
    >>> bool(np.allclose(ev(q, qd, qdd), model.predict(X[:1])[0]))
    True
    >>> residual = ev.rls_step(q, qd, qdd, y[0])   # tau - prediction before
    """

    def __init__(self, model, *, forgetting_factor=1.0, inflation=1.0):
        if not 0 < forgetting_factor <= 1:
            raise ValueError(
                f"forgetting_factor must be in (0, 1]; got {forgetting_factor!r}."
            )
        if not inflation > 0:
            raise ValueError(f"inflation must be > 0; got {inflation!r}.")
        self._arm = model.to_pinocchio()
        # the regressor holds the links only: armature and friction are the
        # joint terms' columns
        self._arm.armature = np.zeros(model.n_joints_)
        self._data = self._arm.createData()
        self._extra = model._extra
        self.n_joints = model.n_joints_
        self.forgetting_factor = float(forgetting_factor)
        self.coef = model.coef_.copy()
        self.basis = model.rls_basis_
        self.covariance = inflation * model._rls_start().copy()
        self.weights = model.output_weights_.copy()
        self.n_steps = 0

    def __getstate__(self):
        state = self.__dict__.copy()
        del state["_data"]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._data = self._arm.createData()

    def _row(self, q, qd, qdd):
        import pinocchio as pin

        links = pin.computeJointTorqueRegressor(self._arm, self._data, q, qd, qdd)
        extra = self._extra(qd[None], qdd[None])[0]
        return np.concatenate([links, extra], axis=1)

    def __call__(self, q, qd, qdd):
        """Joint torques of one sample with the current parameters.

        Parameters
        ----------
        q, qd, qdd : ndarray of shape (n_joints,)
            Float arrays. Not validated.

        Returns
        -------
        tau : ndarray of shape (n_joints,)
        """
        return self._row(q, qd, qdd) @ self.coef

    def rls_step(self, q, qd, qdd, tau):
        """One recursive-least-squares step from a measured sample.

        Parameters
        ----------
        q, qd, qdd, tau : ndarray of shape (n_joints,)
            The sample and its measured torques.

        Returns
        -------
        residual : ndarray of shape (n_joints,)
            ``tau`` less the prediction before the step (the innovation).
        """
        Phi = self._row(q, qd, qdd)
        residual = tau - Phi @ self.coef
        A = Phi * self.weights[:, None]
        Az = A @ self.basis
        P = self.covariance / self.forgetting_factor
        PA = P @ Az.T
        S = np.eye(self.n_joints) + Az @ PA
        G = np.linalg.solve(S, PA.T).T
        self.coef = self.coef + self.basis @ (G @ (residual * self.weights))
        P = P - G @ PA.T
        self.covariance = 0.5 * (P + P.T)
        self.n_steps += 1
        return residual
