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

A residual model fitted to a short log can add more variance than signal: its
evidence counts correlated rows as independent. ``gate="validation"`` checks
it on a later stretch of the training rows, as a test on new motion would:
physics and residual are fitted on the first rows, and on the last
``validation_fraction`` (whole trajectories where ``groups`` are given)
each joint's residual torque gets the least-squares
factor ``c_j`` in ``[0, 1]`` of ``y_j - physics_j`` on ``residual_j``, and its
standard deviation the factor ``s_j`` that makes the mean squared
standardised error of the gated prediction 1 there. Both models are then
refitted on all rows; ``tau_j = physics_j + c_j residual_j`` with standard
deviation ``s_j std_j``.
"""

from __future__ import annotations

import inspect
from numbers import Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context, clone
from sklearn.utils._param_validation import HasMethods, Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ._dynamics import KBMInverseDynamics
from ._semiparametric_components import SumComponentsMixin
from ._warnings import warn_user

__all__ = ["MIN_VALIDATION_ROWS", "SemiParametricRegressor"]

#: ``gate="validation"`` needs at least this many rows on each side of the split.
MIN_VALIDATION_ROWS = 10


class SemiParametricRegressor(SumComponentsMixin, RegressorMixin, BaseEstimator):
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
    gate : {"auto", "validation"} or None, default="auto"
        None: the prediction is ``physics + residual`` with the residual
        model's standard deviation (which can be worse than the physics
        alone: 0.080 against 0.058 on a measured Panda log, user guide).
        ``"auto"``: ``"validation"`` where the rows allow it (at least
        ``MIN_VALIDATION_ROWS`` on each side of the split), else None with a
        warning. ``"validation"``: each joint's residual
        torque is scaled by ``gate_[j]`` in ``[0, 1]`` and its standard
        deviation by ``interval_scale_[j]``, both measured on the last
        ``validation_fraction`` of the training rows with models fitted on
        the rows before them (user guide, "Your robot's log"). Pass the rows
        in time order (by trajectory, then time), or their trajectories as
        ``groups`` to :meth:`fit`, so that the check is on motion the fit has
        not seen; :meth:`fit` takes about twice as long.
    validation_fraction : float, default=0.2
        Share of the training rows, the last ones, that ``gate="validation"``
        holds out; with ``groups``, the last trajectories that hold at least
        this share.

    Attributes
    ----------
    physics_ : estimator
        The fitted physics model.
    residual_ : estimator
        The fitted residual model.
    gate_ : ndarray of shape (n_joints,)
        Factor of each joint's residual torque: ones without ``gate``.
    interval_scale_ : ndarray of shape (n_joints,) or None
        Factor of each joint's standard deviation: ones without ``gate``;
        None where the residual model has no ``return_std``.
    validation_mse_ : dict or None
        ``gate="validation"``: the mean squared error per joint on the held-out
        rows of the physics model alone (``"physics"``), of the physics plus
        the residual (``"sum"``) and of the gated sum (``"gated"``).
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
        "gate": [StrOptions({"auto", "validation"}), None],
        "validation_fraction": [Interval(Real, 0, 1, closed="neither")],
    }

    def __init__(self, physics, *, residual=None, gate="auto", validation_fraction=0.2):
        self.physics = physics
        self.residual = residual
        self.gate = gate
        self.validation_fraction = validation_fraction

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

    def _has_std(self):
        predict = self._residual_model().predict
        return "return_std" in inspect.signature(predict).parameters

    @_fit_context(prefer_skip_nested_validation=False)
    def fit(self, X, y, groups=None):
        """Fit the physics model, then the residual model to what it leaves.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``.
        y : array-like of shape (n_samples, n_joints)
            Joint torques.
        groups : array-like of shape (n_samples,) or None, default=None
            Trajectory of each row (e.g. from
            :func:`~sklearn_kbm.datasets.inverse_dynamics_from_log`). With
            ``gate="validation"`` the held-out rows are whole trajectories:
            the last ones in order of first appearance, as few as hold
            ``validation_fraction`` of the rows. Not used without a gate.

        Returns
        -------
        self : SemiParametricRegressor
            The fitted model.
        """
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True)
        n_out = 1 if y.ndim == 1 else y.shape[1]
        self.gate_ = np.ones(n_out)
        self.interval_scale_ = np.ones(n_out) if self._has_std() else None
        self.validation_mse_ = None
        if self.gate is not None:
            try:
                held = _held_out(self.validation_fraction, X.shape[0], groups)
            except ValueError as exc:
                if self.gate == "validation":
                    raise
                warn_user(
                    f"the residual model is not gated (gate='auto'): {exc}",
                    UserWarning,
                )
            else:
                self._fit_gate(X, y, held)
        self.physics_ = clone(self.physics).fit(X, y)
        self.residual_ = self._residual_model().fit(X, _left(self.physics_, X, y))
        return self

    def _fit_gate(self, X, y, b):
        """``gate_``, ``interval_scale_`` and ``validation_mse_`` from models
        fitted on the rows outside the held-out mask ``b``."""
        a = ~b
        n_val = int(b.sum())
        physics = clone(self.physics).fit(X[a], y[a])
        residual = self._residual_model().fit(X[a], _left(physics, X[a], y[a]))
        r = _left(physics, X[b], y[b]).reshape(n_val, -1)
        p, std = None, None
        if self._has_std():
            try:
                p, std = residual.predict(X[b], return_std=True)
                std = np.reshape(std, r.shape)
            except ValueError:  # e.g. a ridge KBM model: no intervals
                p, std = None, None
        if p is None:
            p = residual.predict(X[b])
        p = np.reshape(p, r.shape)
        pp = np.sum(p**2, axis=0)
        c = np.clip(np.sum(r * p, axis=0) / np.where(pp > 0, pp, 1.0), 0.0, 1.0)
        err = r - c * p
        self.gate_ = c
        self.validation_mse_ = {
            "physics": np.mean(r**2, axis=0),
            "sum": np.mean((r - p) ** 2, axis=0),
            "gated": np.mean(err**2, axis=0),
        }
        self.interval_scale_ = None
        if std is not None:
            tiny = np.finfo(float).tiny
            self.interval_scale_ = np.sqrt(
                np.mean((err / np.maximum(std, tiny)) ** 2, 0)
            )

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
        self.residual_.partial_fit(X, _left(self.physics_, X, y))
        return self

    def predict(self, X, return_std=False):
        """Torques of the physics model plus those of the residual model.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``.
        return_std : bool, default=False
            Also return the residual model's predictive standard deviation
            (the physics model's parameters taken as known), times
            ``interval_scale_``.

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
        gate = self.gate_.reshape(np.shape(base)[1:])
        if not return_std:
            r = self.residual_.predict(X)
            return base + gate * np.reshape(r, np.shape(base))
        if self.interval_scale_ is None:
            raise ValueError(
                f"predict(return_std=True) needs a residual model with "
                f"standard deviations; {type(self.residual_).__name__} has none."
            )
        r, std = self.residual_.predict(X, return_std=True)
        scale = self.interval_scale_.reshape(gate.shape)
        return (
            base + gate * np.reshape(r, np.shape(base)),
            scale * np.reshape(std, np.shape(base)),
        )

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        return tags


def last_groups(groups, fraction, *, keep=0):
    """The last groups, in order of first appearance, that hold ``fraction``
    of the rows (at least one; at most all but ``keep``).

    Parameters
    ----------
    groups : array-like of shape (n_samples,)
        Trajectory label of each row.
    fraction : float
        Share of the rows to hold out.
    keep : int, default=0
        Groups that always stay in the training part.

    Returns
    -------
    held : ndarray
        The held-out labels, in order of first appearance.
    n_groups : int
        Number of groups.
    """
    groups = np.asarray(groups)
    labels, first, counts = np.unique(groups, return_index=True, return_counts=True)
    order = np.argsort(first)[::-1]  # the last group first
    n_held = np.searchsorted(np.cumsum(counts[order]), fraction * groups.size) + 1
    n_held = max(1, min(n_held, labels.size - keep))
    return labels[order[:n_held]][::-1], labels.size


def _held_out(fraction, m, groups):
    """Mask of the rows ``gate="validation"`` holds out: the last ``fraction``
    of them, or the last groups (in order of first appearance) that hold it."""
    b = np.zeros(m, dtype=bool)
    if groups is None:
        n_val = int(round(fraction * m))
        b[m - n_val :] = True
        where = f"holds out {n_val} of {m} rows (validation_fraction={fraction})"
    else:
        groups = np.asarray(groups)
        if groups.shape != (m,):
            raise ValueError(
                f"groups has shape {groups.shape}; it needs one trajectory id "
                f"per row, shape ({m},)."
            )
        held, n_groups = last_groups(groups, fraction)
        b = np.isin(groups, held)
        where = (
            f"holds out {int(b.sum())} of {m} rows in {held.size} of "
            f"{n_groups} trajectories (validation_fraction={fraction})"
        )
        if held.size == n_groups:
            raise ValueError(
                f"gate='validation' {where}, which leaves none to fit; pass "
                f"rows of more trajectories, a smaller validation_fraction or "
                f"no groups."
            )
    if min(b.sum(), m - b.sum()) < MIN_VALIDATION_ROWS:
        raise ValueError(
            f"gate='validation' {where} and needs at least "
            f"{MIN_VALIDATION_ROWS} on each side; pass more rows or another "
            f"validation_fraction."
        )
    return b


def _left(physics, X, y):
    """The torques ``y`` that the fitted ``physics`` model leaves unexplained."""
    return y - np.reshape(physics.predict(X), np.shape(y))
