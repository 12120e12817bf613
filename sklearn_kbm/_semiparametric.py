"""A physics model plus a KBM model of what it misses (semi-parametric).

Where the kinematics are known (a URDF), rigid-body identification is the
physical limit of the rigid-body part; what it cannot represent (friction
beyond its terms, elasticity, cables, sensor offsets) is where learning pays.
:class:`SemiParametricRegressor` fits the physics model first and a KBM model
(by default the Lagrangian structure with friction, Bayesian mode) to the
torques the physics leaves unexplained; it predicts their sum, with the
residual model's standard deviation. The learners never import Pinocchio:
the physics model is given (e.g.
:class:`~sklearn_kbm.baselines.RigidBodyRegressor`).
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context, clone
from sklearn.utils._param_validation import HasMethods
from sklearn.utils.validation import check_is_fitted, validate_data

from ._dynamics import KBMInverseDynamics

__all__ = ["SemiParametricRegressor"]


class SemiParametricRegressor(RegressorMixin, BaseEstimator):
    """Physics model plus a KBM model of its residual torques.

    ``tau(x) = physics(x) + residual(x)``: ``physics`` is fitted to the
    torques, then ``residual`` to ``y - physics.predict(X)`` on the same
    samples. With a rigid-body identification as ``physics``, the KBM model
    learns friction, elasticity and whatever else the rigid-body model lacks;
    the sum is exact wherever the residual lies in the KBM model's span: a
    KBM model spans every rigid-body torque of a revolute arm (so it also
    corrects identified inertial parameters) and its friction terms, but not,
    for instance, torques linear in the joint angles.

    Parameters
    ----------
    physics : estimator
        A regressor with ``fit`` and ``predict`` on ``X = [q, qd, qdd]``
        (e.g. :class:`~sklearn_kbm.baselines.RigidBodyRegressor`); cloned.
    residual : estimator or None, default=None
        The model of the residual torques; None:
        ``KBMInverseDynamics(structure="lagrangian", estimation="bayesian",
        basis="fourier", friction=True, positive_inertia="off")``: the
        residual's inertia matrix is a correction, which need not be positive
        definite. Cloned.

    Attributes
    ----------
    physics_ : estimator
        The fitted physics model.
    residual_ : estimator
        The fitted residual model.
    n_features_in_ : int
        ``3 * n_joints``.

    See Also
    --------
    KBMInverseDynamics : The residual model by default.

    Examples
    --------
    A rigid-body identification without friction, and the friction it
    misses learned by the residual model:

    >>> from sklearn_kbm import SemiParametricRegressor
    >>> from sklearn_kbm.baselines import RigidBodyRegressor
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> robot = load_robot("puma560", n_joints=2, friction=True)
    >>> X, y = make_inverse_dynamics(robot, 300, random_state=0)
    >>> model = SemiParametricRegressor(RigidBodyRegressor(robot=robot)).fit(X, y)
    >>> Xt, yt = make_inverse_dynamics(robot, 100, random_state=1)
    >>> bool(abs(model.predict(Xt) - yt).max() < 1e-8)
    True
    """

    _parameter_constraints: dict = {
        "physics": [HasMethods(["fit", "predict"])],
        "residual": [HasMethods(["fit", "predict"]), None],
    }

    def __init__(self, physics, *, residual=None):
        self.physics = physics
        self.residual = residual

    def _residual_model(self):
        if self.residual is None:
            return KBMInverseDynamics(
                structure="lagrangian",
                estimation="bayesian",
                basis="fourier",
                friction=True,
                positive_inertia="off",
            )
        return clone(self.residual)

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y):
        """Fit the physics model, then the residual model to what it leaves.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``.
        y : array-like of shape (n_samples, n_joints)
            Joint torques.

        Returns
        -------
        self : SemiParametricRegressor
            The fitted model.
        """
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True)
        self.physics_ = clone(self.physics).fit(X, y)
        self.residual_ = self._residual_model().fit(X, self._left(X, y))
        return self

    def _left(self, X, y):
        """The torques ``y`` that the physics model leaves unexplained."""
        return y - np.reshape(self.physics_.predict(X), np.shape(y))

    def partial_fit(self, X, y):
        """Adapt the residual model online (the physics model stays fixed).

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``, in time order.
        y : array-like of shape (n_samples, n_joints)
            Joint torques.

        Returns
        -------
        self : SemiParametricRegressor
            The adapted model.
        """
        check_is_fitted(self)
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True, reset=False)
        self.residual_.partial_fit(X, self._left(X, y))
        return self

    def predict(self, X, return_std=False):
        """Torques of the physics model plus those of the residual model.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``.
        return_std : bool, default=False
            Also return the residual model's predictive standard deviation
            (the physics model's parameters taken as known).

        Returns
        -------
        y : ndarray of shape (n_samples, n_joints)
            Predicted torques.
        y_std : ndarray of shape (n_samples, n_joints)
            Their standard deviations; only if ``return_std``.
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        base = self.physics_.predict(X)
        if not return_std:
            return base + np.reshape(self.residual_.predict(X), np.shape(base))
        r, std = self.residual_.predict(X, return_std=True)
        return base + np.reshape(r, np.shape(base)), np.reshape(std, np.shape(base))

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        return tags
