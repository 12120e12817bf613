"""FIGAROH rows of the benchmarks (FIGAROH is an optional dependency of the
benchmarks only: ``pip install "sklearn_kbm[figaroh]"``; imported lazily).

Three things:

- :func:`tx40_figaroh`: FIGAROH's Stäubli TX40 identification (the example of
  ``figaroh-examples``: its conversion of the motor-side log with the coupled
  wrist and the offsets of joints 2 and 3, median + 100 Hz Butterworth on the
  positions, gradient velocities and accelerations, 20 border samples cut,
  decimation by 10, base parameters by FIGAROH's double QR, weighted least
  squares), run through FIGAROH's own ``BaseIdentification`` on the first
  70 % of the log and scored on the last 30 % against the 5 kHz joint torque.
  ``coupling=True`` adds the example's wrist-coupling rotor inertia and
  friction (``Iam6``, ``fvm6``, ``fsm6``), which the example defines but
  FIGAROH 1.0.2's ``BaseIdentification.initialize`` never adds.
- the conversion it identifies on, as ``X = [q, qd, qdd]`` and ``y`` (joint
  torques) rows, so that the package's models train and test on the same
  samples (:func:`tx40_shared_split`).
- :func:`figaroh_log_row`: FIGAROH's identification (regressor, base
  parameters, weighted least squares) as a method of ``kbm-bench --log``: it
  takes rows ``[q, qd, qdd]`` already estimated and returns predictions.

The glue code is written here from the facts of the example (no code is
copied from it); every numerical step is FIGAROH's.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from sklearn_kbm.datasets import Robot
from sklearn_kbm.experiments import (
    FigarohIdentification,
    figaroh_config,
    figaroh_quiet,
)

#: The TX40's reduction ratios (FIGAROH's example configuration)
TX40_RATIOS = (32.0, 32.0, 45.0, -48.0, 45.0, 32.0)
TX40_RATE = 5000.0

_TX40_REFERENCE = dict(
    fv=[8.05, 5.53, 1.97, 1.11, 1.86, 0.65],
    fs=[7.14, 8.26, 6.34, 2.48, 3.03, 0.282],
    ia=[0.362, 0.362, 0.0988, 0.0313, 0.0468, 0.0105],
    off=[0.392, 1.37, 0.326, -0.102, -0.0288, 0.127],
)


def _write_config(path, **kw):
    Path(path).write_text(figaroh_config(**kw))


def _robot(urdf_path, joints=None):
    """A Pinocchio ``RobotWrapper`` of the URDF's kinematics and inertias (no
    meshes: FIGAROH's identification needs only ``model``, ``data``, ``q0``
    and ``v0``); the joints not in ``joints`` (e.g. a gripper's fingers)
    locked at zero, their bodies fixed to their parents."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf_path))
    if joints is not None:
        locked = [
            i for i in range(1, model.njoints) if model.names[i] not in set(joints)
        ]
        if locked:
            model = pin.buildReducedModel(model, locked, pin.neutral(model))
    return pin.RobotWrapper(model)


def tx40_transmission():
    """``R`` with ``q_motor = R q`` (the wrist: motor 6 turns with joint 5)."""
    R = np.diag(TX40_RATIOS)
    R[5, 4] = TX40_RATIOS[5]
    return R


def _tx40_class():
    """FIGAROH's ``BaseIdentification`` with the TX40 example's data steps."""
    from figaroh.identification.base_identification import BaseIdentification

    class TX40(BaseIdentification):
        """The TX40 example's steps, on the arrays given (``motor_q``,
        ``motor_tau``) and optionally with the coupled wrist's terms."""

        coupling = False
        motor_q = None
        motor_tau = None

        def __init__(self, robot, config_file):
            super().__init__(robot, config_file)
            cfg = self.identif_config
            names = cfg["active_joints"]
            jid = [self.model.getJointId(j) for j in names]
            cfg["act_Jid"] = jid
            cfg["act_J"] = [self.model.joints[i] for i in jid]
            cfg["act_idxq"] = [self.model.joints[i].idx_q for i in jid]
            cfg["act_idxv"] = [self.model.joints[i].idx_v for i in jid]
            cfg["idx_act_joints"] = [i - 1 for i in jid]
            # the example's filter: Butterworth order 4 at the configured
            # cut-off (and FIGAROH's default median window, 5 samples)
            self.filter_config = {
                "differentiation_method": "gradient",
                "filter_params": {
                    "nbutter": 4,
                    "f_butter": cfg.get("cut_off_frequency_butterworth", 100.0),
                    "f_sample": 1 / cfg["ts"],
                },
            }

        def _compute_validation_metrics(self):
            # FIGAROH's report of the fit on its own training data (no
            # validation file): skipped, the benchmark scores the test part
            return None

        def load_trajectory_data(self, data_source=None):
            n = self.motor_q.shape[0]
            ts = self.identif_config["ts"]
            return {
                "timestamps": np.linspace(0, n * ts, n).reshape(-1, 1),
                "positions": self.motor_q.copy(),
                "velocities": None,
                "accelerations": None,
                "torques": self.motor_tau.copy(),
            }

        def process_kinematics_data(self, filter_config=None):
            # motor -> joint: q = R^-1 q_m, then the offsets of joints 2, 3
            q = np.linalg.solve(tx40_transmission(), self.raw_data["positions"].T).T
            q[:, 1] -= np.pi / 2
            q[:, 2] += np.pi / 2
            self.raw_data["positions"] = q
            self.filter_kinematics_data(self.filter_config)

        def process_torque_data(self, **kwargs):
            # joint torques tau = R^T tau_m; the 5 * order border samples cut
            # at both ends of the torques and of the kinematics
            tau = self.raw_data["torques"] @ tx40_transmission()
            nb = 5 * self.filter_config["filter_params"]["nbutter"]
            for key in ("timestamps", "positions", "velocities", "accelerations"):
                self.processed_data[key] = self.processed_data[key][nb:-nb]
            self.processed_data["torques"] = tau[nb:-nb]
            return self.processed_data["torques"]

        def initialize_standard_parameters(self):
            super().initialize_standard_parameters()
            if self.coupling:
                cfg = self.identif_config
                for key in ("Iam6", "fvm6", "fsm6"):
                    self.standard_parameter[key] = float(cfg[key])
                self.dynamic_regressor = coupling_columns(
                    self.dynamic_regressor,
                    self.processed_data["velocities"],
                    self.processed_data["accelerations"],
                )

    return TX40


def coupling_columns(W, qd, qdd):
    """The example's three wrist-coupling columns appended to FIGAROH's
    joint-major regressor ``W`` (rows: every sample of joint 1, then joint 2,
    ...): motor 6's rotor inertia and viscous friction reach joint 5 through
    joint 6's acceleration and velocity and joint 6 through joint 5's, and its
    Coulomb friction both with the sign of ``qd5 + qd6``."""
    N = qd.shape[0]
    extra = np.zeros((W.shape[0], 3))
    sign = np.sign(qd[:, 4] + qd[:, 5])
    extra[4 * N : 5 * N] = np.c_[qdd[:, 5], qd[:, 5], sign]
    extra[5 * N : 6 * N] = np.c_[qdd[:, 4], qd[:, 4], sign]
    return np.c_[W, extra]


def _read_tx40(log_dir):
    log_dir = Path(log_dir)
    qm = np.loadtxt(log_dir / "pos_read_data.csv", delimiter=",", skiprows=1)
    taum = np.loadtxt(log_dir / "curr_data.csv", delimiter=",", skiprows=1)
    return qm, taum


def _tx40_ident(log_dir, rows, *, coupling, wls, tmp):
    """FIGAROH's TX40 identification object, initialised on the raw rows
    ``rows`` (a slice) of the log."""
    TX40 = _tx40_class()
    cfg = os.path.join(tmp, "tx40.yaml")
    _write_config(
        cfg,
        name="staubli_tx40",
        joints=[f"joint_{i}" for i in range(1, 7)],
        ratios=TX40_RATIOS,
        rate=TX40_RATE,
        cutoff=100.0,
        wls=wls,
        coupled=coupling,
        reference=_TX40_REFERENCE,
    )
    qm, taum = _read_tx40(log_dir)
    ident = TX40(_robot(Path(log_dir) / "tx40_mdh_modified.urdf"), cfg)
    ident.coupling = coupling
    ident.motor_q, ident.motor_tau = qm[rows], taum[rows]
    return ident


def predict_base(ident, q, qd, qdd):
    """Torques ``(n, n_joints)`` of FIGAROH's identified base parameters at new
    states (full-configuration arrays), through FIGAROH's regressor, its
    eliminated columns and its base columns."""
    from figaroh.tools.regressor import build_regressor_basic, build_regressor_reduced

    W = build_regressor_basic(ident.robot, q, qd, qdd, ident.identif_config)
    if getattr(ident, "coupling", False):
        W = coupling_columns(W, qd, qdd)
    Wb = build_regressor_reduced(W, ident._idx_eliminated)[:, ident._base_indices]
    n = q.shape[0]
    tau = Wb @ ident.phi_base
    idx = ident.identif_config["act_idxv"]
    return np.stack([tau[i * n : (i + 1) * n] for i in idx], axis=1)


def nmse(pred, y):
    """Per joint: MSE / variance of the measured torque."""
    return np.mean((pred - y) ** 2, axis=0) / np.var(y, axis=0)


def tx40_figaroh(
    log_dir, *, coupling=False, wls=True, train_fraction=0.7, decimation=10
):
    """FIGAROH's TX40 example identified on the first ``train_fraction`` of the
    log and scored on the rest.

    Each part goes through the example's pipeline alone (FIGAROH's
    ``initialize(truncate=...)``: filtering never crosses the split); the
    training part is identified (``solve(decimate=True, wls=wls)``), the test
    part's filtered 5 kHz states give the predictions, scored against its
    5 kHz joint torques (``R^T tau_m``, border samples cut).

    Returns
    -------
    result : dict
        ``nmse_per_joint``, ``nmse``, ``n_base`` (base parameters),
        ``train`` and ``test``: ``(X, y)`` of the conversion
        (``X = [q, qd, qdd]`` at 5 kHz; training part also decimated:
        ``train_decimated``), ``ident`` (FIGAROH's object).
    """
    n_raw = _read_tx40(log_dir)[0].shape[0]
    cut = int(round(train_fraction * n_raw))
    with tempfile.TemporaryDirectory() as tmp, figaroh_quiet():
        train = _tx40_ident(log_dir, slice(0, cut), coupling=coupling, wls=wls, tmp=tmp)
        train.initialize()
        train.solve(
            decimate=True,
            decimation_factor=decimation,
            plotting=False,
            save_results=False,
            wls=wls,
        )
        test = _tx40_ident(
            log_dir, slice(cut, None), coupling=coupling, wls=wls, tmp=tmp
        )
        test.process_data()
    d = test.processed_data
    pred = predict_base(train, d["positions"], d["velocities"], d["accelerations"])
    per = nmse(pred, d["torques"])
    return dict(
        nmse_per_joint=per.tolist(),
        nmse=float(per.mean()),
        n_base=len(train.phi_base),
        params_base=list(train.params_base),
        train=_rows(train.processed_data),
        train_decimated=_decimated_rows(train.processed_data, decimation),
        test=_rows(d),
        pred=pred,
        ident=train,
    )


def _rows(d):
    X = np.hstack([d["positions"], d["velocities"], d["accelerations"]])
    return X, np.asarray(d["torques"])


def _decimated_rows(d, factor):
    """The rows FIGAROH identifies on: every signal through
    ``scipy.signal.decimate(..., zero_phase=True)`` as its ``solve`` does with
    the torques and the regressor's columns."""
    from scipy import signal

    X, y = _rows(d)
    dec = lambda a: signal.decimate(a, q=factor, axis=0, zero_phase=True)  # noqa: E731
    return dec(X), dec(y)


class _CoupledWrist(FigarohIdentification):
    """FIGAROH's identification with the TX40 example's wrist-coupling
    columns (``Iam6``, ``fvm6``, ``fsm6``)."""

    coupled = True

    def _extra_columns(self, W, qd, qdd):
        return coupling_columns(W, qd, qdd)

    def _extra_parameters(self, ident):
        for key in ("Iam6", "fvm6", "fsm6"):
            ident.standard_parameter[key] = float(ident.identif_config[key])


def figaroh_log_row(
    X_train,
    y_train,
    X_test,
    urdf_path,
    *,
    joints=None,
    wls=True,
    coupling=None,
):
    """FIGAROH's identification on rows ``[q, qd, qdd]`` (the package's
    :class:`~sklearn_kbm.experiments.FigarohIdentification`, the method
    ``figaroh`` of ``kbm-bench --log``): its regressor (rigid body, joint
    viscous and Coulomb friction, rotor inertia and a torque offset per
    joint), its zero-column elimination, its base parameters (double QR) and
    its weighted least squares; predictions at ``X_test``.

    Parameters
    ----------
    X_train : ndarray of shape (n_train, 3 * n_joints)
        ``[q, qd, qdd]`` of the URDF's joints, in the URDF's joint order.
    y_train : ndarray of shape (n_train, n_joints)
        Measured joint torques.
    X_test : ndarray of shape (n_test, 3 * n_joints)
    urdf_path : str or path-like
        The arm's URDF (its revolute joints, no free-flyer).
    joints : sequence of str or None, default=None
        The joints of the columns, in the URDF's order; the others (a
        gripper's fingers) are locked at zero. None: every joint of the URDF.
    wls : bool, default=True
        FIGAROH's weighted least squares after the ordinary one.
    coupling : "tx40" or None, default=None
        Add the TX40 example's wrist-coupling columns.

    Returns
    -------
    y_pred : ndarray of shape (n_test, n_joints)
    """
    model = _robot(urdf_path, joints).model
    robot = Robot(model, name=model.name or "arm", end_frame=None)
    cls = _CoupledWrist if coupling == "tx40" else FigarohIdentification
    est = cls(robot=robot, wls=wls).fit(X_train, y_train)
    return est.predict(X_test)
