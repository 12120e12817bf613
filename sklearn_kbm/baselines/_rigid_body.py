"""RigidBodyRegressor: classical identification of the inertial parameters."""

from __future__ import annotations

from numbers import Real

import numpy as np
from scipy import linalg
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from .._friction import check_transmission, friction_terms, stribeck_factor
from .._joint_arrays import range_weights
from ._rigid_body_components import RigidBodyComponentsMixin

__all__ = ["RigidBodyRegressor"]


class RigidBodyRegressor(RigidBodyComponentsMixin, RegressorMixin, BaseEstimator):
    """Least-squares identification with Pinocchio's joint-torque regressor.

    Knows the kinematics (the robot's model) and learns only the 10 inertial
    parameters per link (``m, m c, I`` in Pinocchio's order), optionally joint
    friction (viscous ``qd_i`` and a Coulomb level per direction) and armature
    (``qdd_i``): ``tau = Y(q, qd, qdd) pi``. The parameters of a serial arm are
    not all identifiable; the fit is the minimum-norm solution on the
    identifiable (base-parameter) subspace, of dimension ``rank_``, so
    predictions are unique. This is the physics oracle: the floor on samples
    for any method that does not know the kinematics.

    Parameters
    ----------
    robot : Robot
        From :func:`sklearn_kbm.datasets.load_robot` (its inertias are not used).
    friction : bool, default=False
        Also identify joint friction: a viscous coefficient and a Coulomb
        level for each direction of motion per joint.
    armature : bool, default=False
        Also identify an armature (rotor inertia) per joint, a term
        ``a_i qdd_i``.
    transmission : array-like of shape (n_joints,) or (n_joints, n_joints), default=None
        The motors' transmission ``R`` (``q_motor = R q``; reduction ratios
        alone for a diagonal one). Given, friction and armature act at the
        motors, on ``qd_motor = R qd``, and reach the joints through ``R^T``:
        ``R^T (J R qdd + f(R qd))`` with a rotor inertia ``J_k`` and a
        friction ``f_k`` per motor. A coupled wrist (a motor that turns with
        two joints) makes its motor's friction act on both joints, with the
        sign of the motor's velocity, which joint-side friction cannot
        represent. Diagonal, it spans the same model as None.
    stribeck_velocity : float or None, default=None
        With ``friction``, two more levels per joint (per motor with a
        ``transmission``), ``d+- [u > 0 / u < 0] exp(-(u / v_s)^2)``: the
        break-away excess of the friction near standstill, as
        :class:`~sklearn_kbm.KBMInverseDynamics` has it.
    rcond : float, default=1e-10
        Relative singular-value threshold of the identifiable subspace.
    output_weights : "auto" or None, default="auto"
        Torque row ``i`` is weighted by ``1 / (max - min)`` of the training
        torque ``i`` (as in :class:`~sklearn_kbm.KBMInverseDynamics`): the
        parameters are shared between joints, and without weights the noise of
        a large joint swamps a small one.

    Attributes
    ----------
    coef_ : ndarray of shape (n_params,)
        Minimum-norm parameters; ``coef_[10*k:10*k+10]`` belong to link ``k``.
    rank_ : int
        Number of identifiable parameter combinations (base parameters).
    n_params_ : int

    Examples
    --------
    >>> from sklearn_kbm.baselines import RigidBodyRegressor
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> robot = load_robot("puma560", n_joints=4)
    >>> X, y = make_inverse_dynamics(robot, 20, random_state=0)
    >>> oracle = RigidBodyRegressor(robot=robot).fit(X, y)
    >>> Xt, yt = make_inverse_dynamics(robot, 50, random_state=1)
    >>> bool(abs(oracle.predict(Xt) - yt).max() < 1e-9)
    True
    """

    _parameter_constraints: dict = {
        "robot": [object],
        "friction": ["boolean"],
        "armature": ["boolean"],
        "transmission": ["array-like", None],
        "stribeck_velocity": [Interval(Real, 0, None, closed="neither"), None],
        "rcond": [Interval(Real, 0, 1, closed="neither")],
        "output_weights": [StrOptions({"auto"}), None],
    }

    def __init__(
        self,
        *,
        robot=None,
        friction=False,
        armature=False,
        transmission=None,
        stribeck_velocity=None,
        rcond=1e-10,
        output_weights="auto",
    ):
        self.robot = robot
        self.friction = friction
        self.armature = armature
        self.transmission = transmission
        self.stribeck_velocity = stribeck_velocity
        self.rcond = rcond
        self.output_weights = output_weights

    def _regressor(self, X):
        import pinocchio as pin

        robot = self.robot
        n = robot.n_joints
        if X.shape[1] != 3 * n:
            raise ValueError(
                f"X has {X.shape[1]} columns; inverse dynamics of {robot.name} needs "
                f"3*n_joints = {3 * n} columns [q, qd, qdd]."
            )
        q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
        m = len(X)
        blocks = [np.empty((m, n, 10 * n))]
        model, data = robot.model, robot.data
        for s in range(m):
            blocks[0][s] = pin.computeJointTorqueRegressor(
                model, data, robot.config(q[s]), qd[s], qdd[s]
            )
        # column k of a motor's term u_k (m,) acts on joint i with R[k, i]
        R = self._transmission(n)
        if self.armature:
            blocks.append(R.T[None] * (qdd @ R.T)[:, None, :])
        if self.friction:
            qdm = qd @ R.T
            cols = [qdm, qdm > 0, qdm < 0]
            if self.stribeck_velocity is not None:
                g = stribeck_factor(qdm, self.stribeck_velocity)
                cols += [(qdm > 0) * g, (qdm < 0) * g]
            for u in cols:
                blocks.append(R.T[None] * u[:, None, :])
        return np.concatenate(blocks, axis=2)

    def _n_friction_columns(self, n):
        """The friction columns at the end of :meth:`_regressor`."""
        if not self.friction:
            return 0
        return n * (5 if self.stribeck_velocity is not None else 3)

    def _transmission(self, n):
        """``R`` (identity without a transmission)."""
        R = check_transmission(self.transmission, n, what=self.robot.name)
        return np.eye(n) if R is None else R

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """Identify the parameters from ``X = [q, qd, qdd]`` and torques ``y``.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``: joint angles (radians), velocities
            (radians per second) and accelerations (radians per second
            squared) of ``robot``'s joints.
        y : array-like of shape (n_samples, n_joints)
            Measured joint torques (N m); 1-D for a one-joint robot.

        Returns
        -------
        self : RigidBodyRegressor
            The fitted estimator.
        """
        if self.robot is None:
            raise ValueError("RigidBodyRegressor needs robot=load_robot(...).")
        friction_terms(bool(self.friction), stribeck_velocity=self.stribeck_velocity)
        X, y = validate_data(
            self, X, y, multi_output=True, y_numeric=True, dtype=np.float64
        )
        n = self.robot.n_joints
        self._y_1d = y.ndim == 1
        Y = y.reshape(len(y), -1)
        if Y.shape[1] != n:
            raise ValueError(
                f"y has {Y.shape[1]} columns; {self.robot.name} has {n} joints."
            )
        if self.output_weights == "auto":
            self.output_weights_ = range_weights(Y.min(axis=0), Y.max(axis=0))
        else:
            self.output_weights_ = np.ones(n)
        R = self._regressor(X) * self.output_weights_[None, :, None]
        A = R.reshape(-1, R.shape[2])
        self.coef_, _, self.rank_, _ = linalg.lstsq(
            A,
            (Y * self.output_weights_).reshape(-1),
            cond=self.rcond,
            lapack_driver="gelsd",
        )
        self.n_params_ = A.shape[1]
        return self

    def predict(self, X):
        """Torques ``Y(q, qd, qdd) coef_`` of the identified parameters.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]`` (radians, radians per second, radians per
            second squared).

        Returns
        -------
        y : ndarray of shape (n_samples, n_joints) or (n_samples,)
            Predicted joint torques (N m); 1-D when the model was fitted on a
            1-D ``y``.
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        out = self._regressor(X) @ self.coef_
        return out[:, 0] if self._y_1d else out

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags
