"""Motor-side logs: positions and torques through the transmission to the joints."""

from __future__ import annotations

import numpy as np

from ._joint_log import JointLog

__all__ = ["joint_side_log"]


def _transmission(transmission, n: int) -> np.ndarray:
    R = np.asarray(transmission, dtype=float)
    if R.ndim == 1:
        R = np.diag(R)
    if R.shape != (n, n):
        raise ValueError(
            f"transmission has shape {R.shape}; the log has {n} joints: give "
            f"{n} reduction ratios or the ({n}, {n}) matrix R with "
            "q_motor = R q_joint."
        )
    if np.linalg.matrix_rank(R) < n:
        raise ValueError(
            "transmission is singular: every joint needs a motor (R with "
            "q_motor = R q_joint must be invertible)."
        )
    return R


def joint_side_log(
    t,
    q_motor,
    tau_motor,
    transmission,
    *,
    offset=None,
    qd_motor=None,
    trajectory=None,
) -> JointLog:
    """The joint-side :class:`JointLog` of a log measured at the motors.

    An arm's drives log motor angles and motor torques; the model needs joint
    angles and joint torques. With the transmission ``R`` (``q_motor = R
    q_joint``: the reduction ratios on its diagonal, a coupled wrist off it)

        q = R^-1 q_motor + offset,   qd = R^-1 qd_motor,   tau = R^T tau_motor

    (the torques by the principle of virtual work: ``tau^T qd = tau_motor^T
    qd_motor``, the power is the same on both sides).

    Parameters
    ----------
    t : array-like of shape (n_samples,)
        Time stamps (seconds).
    q_motor : array-like of shape (n_samples, n_joints)
        Motor angles (radians).
    tau_motor : array-like of shape (n_samples, n_joints)
        Motor torques (N m), e.g. currents times the torque constants.
    transmission : array-like of shape (n_joints,) or (n_joints, n_joints)
        Reduction ratios (a negative one turns the joint the other way), or
        the matrix ``R`` with ``q_motor = R q_joint``.
    offset : array-like of shape (n_joints,), optional
        Added to the joint angles (the calibration between the motor zeros
        and the model's zero angles).
    qd_motor : array-like of shape (n_samples, n_joints), optional
        Motor velocities (radians per second), if logged.
    trajectory : array-like of shape (n_samples,), optional
        Trajectory label of each sample.

    Returns
    -------
    log : JointLog
        Joint angles, velocities (if given) and torques, checked as any log.

    Examples
    --------
    A wrist whose last motor also turns with the joint before it (``q_m6 =
    32 q5 + 32 q6``):

    >>> import numpy as np
    >>> from sklearn_kbm.datasets import joint_side_log
    >>> R = np.diag([45.0, 32.0])
    >>> R[1, 0] = 32.0
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> q = np.column_stack([np.sin(t), t])
    >>> tau = np.column_stack([np.cos(t), 1.0 + t])
    >>> motor_q = q @ R.T
    >>> motor_tau = np.linalg.solve(R.T, tau.T).T
    >>> log = joint_side_log(t, motor_q, motor_tau, R)
    >>> bool(np.allclose(log.q, q) and np.allclose(log.tau, tau))
    True
    """
    q_motor = np.atleast_2d(np.asarray(q_motor, dtype=float))
    n = q_motor.shape[1]
    R = _transmission(transmission, n)
    tau_motor = np.atleast_2d(np.asarray(tau_motor, dtype=float))
    if tau_motor.shape[1] != n:
        raise ValueError(
            f"tau_motor has {tau_motor.shape[1]} columns and q_motor has {n}: one "
            "column per motor."
        )
    q = np.linalg.solve(R, q_motor.T).T
    if offset is not None:
        q = q + np.broadcast_to(np.asarray(offset, dtype=float), (n,))
    qd = None
    if qd_motor is not None:
        qd = np.linalg.solve(R, np.atleast_2d(np.asarray(qd_motor, dtype=float)).T).T
    return JointLog(t=t, q=q, tau=tau_motor @ R, qd=qd, trajectory=trajectory)
