"""FIGAROH's dynamic identification as a method of ``kbm-bench --log``.

FIGAROH (``figaroh`` on PyPI, an optional dependency:
``pip install "sklearn_kbm[figaroh]"``) is a Pinocchio-based identification
toolbox. :class:`FigarohIdentification` runs its pipeline on rows
``[q, qd, qdd]`` that every other method of a log also gets: its regressor
(rigid body, a viscous and a Coulomb friction term, a rotor inertia and a
torque offset per joint), its elimination of the columns whose squared norm
is below ``zero_tolerance``, its base parameters (double QR) and its weighted
least squares (inverse residual variance per joint). Every numerical step is
FIGAROH's; this module only feeds it the rows and reads its base parameters
back. FIGAROH is imported inside :meth:`FigarohIdentification.fit` only.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from numbers import Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.utils._param_validation import Interval
from sklearn.utils.validation import check_is_fitted, validate_data

__all__ = ["FigarohIdentification", "figaroh_config"]

# FIGAROH 1.0's unified configuration (the only format its identification
# reads); the reference values of the standard parameters do not enter the
# least squares
_CONFIG = """\
robot:
  name: "{name}"
  properties:
    joints:
      active_joints: {joints}
    mechanics:
      reduction_ratios: {ratios}
      ratio_essential: 30.0
      friction_coefficients:
        viscous: {fv}
        static: {fs}
      actuator_inertias: {ia}
      joint_offsets: {off}
    coupling:
      has_coupled_wrist: {coupled}
      Iam6: 0.00964
      fvm6: 0.616
      fsm6: 1.95
tasks:
  identification:
    enabled: true
    problem:
      include_external_forces: false
      use_joint_torques: true
      wls: {wls}
      model_components:
        friction: {friction}
        joint_offset: {offset}
        actuator_inertia: {armature}
        static_regressor: true
        inertia_regressor: true
    signal_processing:
      sampling_frequency: {rate}
      cutoff_frequency: {cutoff}
      filter_type: "butterworth"
      filter_order: 4
"""


def _yaml_bool(value) -> str:
    return str(bool(value)).lower()


def figaroh_config(
    *,
    name: str,
    joints,
    ratios=None,
    rate: float = 1000.0,
    cutoff: float = 100.0,
    wls: bool = True,
    coupled: bool = False,
    friction: bool = True,
    armature: bool = True,
    offset: bool = True,
    reference: dict | None = None,
) -> str:
    """The text of a FIGAROH 1.0 identification configuration (YAML).

    Parameters
    ----------
    name : str
        The robot's name.
    joints : sequence of str
        The identified joints.
    ratios : sequence of float or None, default=None
        Reduction ratios (None: 1 per joint, torques at the joints).
    rate, cutoff : float, default=1000.0, 100.0
        Sampling and filter cut-off frequencies (Hz) of FIGAROH's own signal
        processing (not used on rows that are already filtered).
    wls, coupled, friction, armature, offset : bool
        Weighted least squares; the coupled wrist of FIGAROH's TX40 example;
        the friction, rotor-inertia and offset columns per joint.
    reference : dict or None, default=None
        Reference values ``fv``, ``fs``, ``ia``, ``off`` (lists per joint);
        None: zeros.

    Returns
    -------
    text : str
        The YAML text.

    Examples
    --------
    >>> from sklearn_kbm.experiments import figaroh_config
    >>> "wls: true" in figaroh_config(name="arm", joints=["j1", "j2"])
    True
    """
    joints = [str(j) for j in joints]
    n = len(joints)
    ref = reference or dict(fv=[0.0] * n, fs=[0.0] * n, ia=[0.0] * n, off=[0.0] * n)
    return _CONFIG.format(
        name=name,
        joints=joints,
        ratios=[float(r) for r in (ratios if ratios is not None else [1.0] * n)],
        rate=float(rate),
        cutoff=float(cutoff),
        wls=_yaml_bool(wls),
        coupled=_yaml_bool(coupled),
        friction=_yaml_bool(friction),
        armature=_yaml_bool(armature),
        offset=_yaml_bool(offset),
        **{k: [float(v) for v in ref[k]] for k in ("fv", "fs", "ia", "off")},
    ).replace("'", '"')


@contextlib.contextmanager
def figaroh_quiet():
    """FIGAROH's prints, log records and warnings kept off the terminal."""
    import logging
    import warnings

    logging.getLogger("figaroh").setLevel(logging.ERROR)
    with (
        contextlib.redirect_stdout(io.StringIO()),
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("ignore")
        yield


class FigarohIdentification(RegressorMixin, BaseEstimator):
    """FIGAROH's identification (base parameters, weighted least squares) as
    a regressor of joint torques.

    A peer of :class:`~sklearn_kbm.baselines.RigidBodyRegressor` run through
    the toolbox that identification users reach for: given the arm's
    kinematics (``robot``), it fits FIGAROH's regressor on rows
    ``[q, qd, qdd]`` and predicts with the identified base parameters.
    Needs ``figaroh`` (the ``figaroh`` extra).

    Parameters
    ----------
    robot : Robot
        The arm (:func:`~sklearn_kbm.datasets.load_robot`): its Pinocchio
        model gives FIGAROH the kinematics; its joints are the rows' joints.
    friction : bool, default=True
        A viscous and a Coulomb column per joint.
    armature : bool, default=True
        A rotor-inertia column per joint.
    offset : bool, default=True
        A torque offset per joint.
    wls : bool, default=True
        FIGAROH's weighted least squares (inverse residual variance per
        joint) after the ordinary one.
    zero_tolerance : float, default=1e-3
        FIGAROH's threshold of a column's squared norm below which the column
        is eliminated.

    Attributes
    ----------
    n_base_params_ : int
        Base parameters FIGAROH identified.
    phi_base_ : ndarray of shape (n_base_params,)
        Their values.
    n_features_in_ : int

    Examples
    --------
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> from sklearn_kbm.experiments import FigarohIdentification
    >>> robot = load_robot("puma560", n_joints=3)
    >>> X, y = make_inverse_dynamics(robot, 200, random_state=0)
    >>> model = FigarohIdentification(robot=robot).fit(X, y)
    >>> Xt, yt = make_inverse_dynamics(robot, 100, random_state=1)
    >>> bool(abs(model.predict(Xt) - yt).max() < 1e-9 * abs(yt).max())
    True
    """

    _parameter_constraints: dict = {
        "robot": "no_validation",
        "friction": ["boolean"],
        "armature": ["boolean"],
        "offset": ["boolean"],
        "wls": ["boolean"],
        "zero_tolerance": [Interval(Real, 0, None, closed="left")],
    }

    def __init__(
        self,
        robot=None,
        *,
        friction: bool = True,
        armature: bool = True,
        offset: bool = True,
        wls: bool = True,
        zero_tolerance: float = 1e-3,
    ):
        self.robot = robot
        self.friction = friction
        self.armature = armature
        self.offset = offset
        self.wls = wls
        self.zero_tolerance = zero_tolerance

    # hooks of a subclass with more columns (e.g. a coupled wrist)
    coupled = False

    def _extra_columns(self, W, qd, qdd):
        """More columns of FIGAROH's joint-major regressor ``W``."""
        return W

    def _extra_parameters(self, ident):
        """Reference values of the extra columns' parameters."""

    def _full(self, X):
        """``[q, qd, qdd]`` rows as FIGAROH's full configuration arrays."""
        model = self.robot.model
        n = model.nv
        q = np.empty((len(X), model.nq))
        for j in range(1, model.njoints):  # a loop over joints, not samples
            joint = model.joints[j]
            angle = X[:, joint.idx_v]
            if joint.nq == 1:
                q[:, joint.idx_q] = angle
            else:  # a continuous joint stores (cos, sin)
                q[:, joint.idx_q] = np.cos(angle)
                q[:, joint.idx_q + 1] = np.sin(angle)
        return q, X[:, n : 2 * n], X[:, 2 * n :]

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """Identify the base parameters on rows ``X = [q, qd, qdd]``.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]`` of the robot's joints (rad, rad/s, rad/s^2).
        y : array-like of shape (n_samples, n_joints)
            Joint torques.

        Returns
        -------
        self : FigarohIdentification
            The fitted model.
        """
        try:
            import pinocchio as pin
            from figaroh.identification.base_identification import (
                BaseIdentification,
            )
        except ImportError as exc:  # pragma: no cover - exercised without it
            raise ImportError(
                "FigarohIdentification needs FIGAROH: pip install "
                '"sklearn_kbm[figaroh]"'
            ) from exc
        if self.robot is None:
            raise ValueError(
                "FigarohIdentification needs robot= (the arm's kinematics)"
            )
        X, y = validate_data(self, X, y, multi_output=True, y_numeric=True)
        n = self.robot.n_joints
        if X.shape[1] != 3 * n:
            raise ValueError(
                f"X has {X.shape[1]} columns; {self.robot.name} has {n} joints, "
                f"so FIGAROH needs 3*{n} = {3 * n} columns [q, qd, qdd]"
            )
        y = y.reshape(len(X), -1)
        if y.shape[1] != n:
            raise ValueError(f"y has {y.shape[1]} columns; expected {n} joint torques")
        model = self.robot.model

        class Rows(BaseIdentification):
            def load_trajectory_data(self, data_source=None):  # pragma: no cover
                raise NotImplementedError

            def _compute_validation_metrics(self):
                return None

        with tempfile.TemporaryDirectory() as tmp, figaroh_quiet():
            cfg = os.path.join(tmp, "arm.yaml")
            with open(cfg, "w") as f:
                f.write(
                    figaroh_config(
                        name=model.name or "arm",
                        joints=self.robot.joint_names,
                        wls=self.wls,
                        coupled=self.coupled,
                        friction=self.friction,
                        armature=self.armature,
                        offset=self.offset,
                    )
                )
            ident = Rows(pin.RobotWrapper(model), cfg)
            c = ident.identif_config
            jid = list(range(1, model.njoints))
            c["act_Jid"] = jid
            c["act_J"] = [model.joints[i] for i in jid]
            c["act_idxq"] = [model.joints[i].idx_q for i in jid]
            c["act_idxv"] = [model.joints[i].idx_v for i in jid]
            c["idx_act_joints"] = [i - 1 for i in jid]
            ident.coupling = self.coupled
            q, qd, qdd = self._full(X)
            ident.processed_data = {
                "positions": q,
                "velocities": qd,
                "accelerations": qdd,
                "torques": y,
            }
            ident.num_samples = len(X)
            ident.calculate_full_regressor()
            ident.initialize_standard_parameters()
            self._extra_parameters(ident)
            ident.dynamic_regressor = self._extra_columns(
                ident.dynamic_regressor, qd, qdd
            )
            ident.solve(
                decimate=False,
                zero_tolerance=self.zero_tolerance,
                plotting=False,
                wls=self.wls,
            )
        # FIGAROH's configuration less its Pinocchio joint objects (rebuilt
        # from the robot's model: they do not pickle)
        self._config = {k: v for k, v in c.items() if k != "act_J"}
        self._eliminated = list(ident._idx_eliminated)
        self._base = list(ident._base_indices)
        self.phi_base_ = np.asarray(ident.phi_base, float).ravel()
        self.n_base_params_ = int(self.phi_base_.size)
        return self

    def predict(self, X):
        """Joint torques of the identified base parameters.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``.

        Returns
        -------
        y : ndarray of shape (n_samples, n_joints)
            Joint torques.
        """
        import pinocchio as pin
        from figaroh.tools.regressor import (
            build_regressor_basic,
            build_regressor_reduced,
        )

        check_is_fitted(self, "phi_base_")
        X = validate_data(self, X, reset=False)
        q, qd, qdd = self._full(X)
        model = self.robot.model
        config = dict(self._config)
        config["act_J"] = [model.joints[i] for i in config["act_Jid"]]
        with figaroh_quiet():
            W = build_regressor_basic(pin.RobotWrapper(model), q, qd, qdd, config)
        W = self._extra_columns(W, qd, qdd)
        Wb = build_regressor_reduced(W, self._eliminated)[:, self._base]
        tau = Wb @ self.phi_base_
        m = len(X)
        return np.stack(
            [tau[i * m : (i + 1) * m] for i in self._config["act_idxv"]], axis=1
        )
