"""The paper's figure-eight trajectory (eq. (10)) by inverse kinematics."""

from __future__ import annotations

import numpy as np

__all__ = ["figure_eight", "figure_eight_point"]


def figure_eight_point(alpha, *, origin=(0.0, 0.0, 0.0), scale=1.0):
    """Eq. (10): ``x(alpha) = s (0.4 sin a, -0.5, 0.4 cos(a/2) + 0.2) + origin``
    (``s = scale``, 1 in the paper), with its first and second derivatives
    with respect to ``alpha``."""
    a = np.asarray(alpha, dtype=float)
    o = np.asarray(origin, dtype=float)
    x = (
        scale
        * np.stack(
            [0.4 * np.sin(a), np.full_like(a, -0.5), 0.4 * np.cos(a / 2) + 0.2], -1
        )
        + o
    )
    dx = scale * np.stack([0.4 * np.cos(a), np.zeros_like(a), -0.2 * np.sin(a / 2)], -1)
    ddx = scale * np.stack(
        [-0.4 * np.sin(a), np.zeros_like(a), -0.1 * np.cos(a / 2)], -1
    )
    return x, dx, ddx


def figure_eight(
    robot,
    *,
    n_samples: int = 42,
    duration: float = 10.0,
    frame: str | None = None,
    origin=None,
    q_init=None,
    wrist_amplitude: float = 0.5,
    n_dense: int = 40,
    ik_joints=(0, 1, 2),
    scale: float = 1.0,
    wrist_center=None,
):
    """Joint trajectory that makes ``frame`` trace the paper's figure-eight.

    ``alpha`` runs equidistantly from ``-2 pi`` to ``2 pi`` over ``duration``
    seconds; the point ``x(alpha)`` of eq. (10) is reached by the first three
    joints (damped Gauss-Newton inverse kinematics, continued along a dense time
    grid of ``n_dense`` steps between samples; ``ik_joints`` picks other
    three). The other joints follow a motion of their own,
    ``q_j(t) = c_j + wrist_amplitude * sin(2 pi t / duration)``:
    for the 4-joint PUMA 560 joint 4 turns about the axis through the wrist
    centre, so it moves the dynamics but not the traced point. Velocities and
    accelerations are exact: ``qd = J^-1 (xd - J_w qd_w)`` and
    ``qdd = J^-1 (xdd - Jd qd - J_w qdd_w)``.

    Parameters
    ----------
    robot : Robot
        At least 3 joints.
    n_samples : int, default=42
        Number of samples, equidistant in time.
    duration : float, default=10.0
        Duration (seconds) of one pass of the curve.
    frame : str, optional
        Traced frame; default ``"link4"`` (the wrist centre) for the PUMA 560,
        else the robot's end frame.
    origin : array-like of shape (3,), optional
        Where the curve's origin lies in the world: for the PUMA 560 the
        shoulder, ``(0, 0, d1)`` (the MATLAB toolbox's PUMA has ``d1 = 0``).
    q_init : array-like of shape (3,), optional
        Initial guess (radians) of the three ``ik_joints`` at
        ``alpha = -2 pi``; default ``(-pi/2, -0.3, 0.6)`` for the PUMA 560,
        else ``(0, 0.3, 0.6)``.
    wrist_amplitude : float, default=0.5
        Amplitude (radians) of the sinusoidal motion of the joints after the
        third.
    n_dense : int, default=40
        Inverse-kinematics steps per interval between two samples (the
        solution is continued along this dense grid, so that it stays on one
        branch).
    ik_joints : sequence of 3 int, default=(0, 1, 2)
        The joints (0-based) that place the traced point: e.g. ``(0, 1, 3)``
        for the Panda, whose third joint turns the upper arm about itself.
    scale : float, default=1.0
        Size of the curve relative to the paper's (0.8 m wide and high), for
        an arm of shorter reach.
    wrist_center : array-like of shape (n_joints - 3,) or None, default=None
        The centres ``c_j`` of the other joints' motion (radians); None:
        zeros.

    Returns
    -------
    t : ndarray of shape (n_samples,)
        Sample times (seconds), from 0 to ``duration``.
    X : ndarray of shape (n_samples, 3 n)
        ``[q, qd, qdd]`` (radians, radians per second, radians per second
        squared).
    y : ndarray of shape (n_samples, n)
        Torques of the robot (N m; with its payload, if it has one).
    """
    pin = robot._pin
    model, data = robot.model, robot.data
    n = robot.n_joints
    if n < 3:
        raise ValueError(
            f"figure_eight needs a robot with >= 3 joints; {robot.name} has {n}."
        )
    is_puma = robot.name == "puma560"
    if frame is None:
        frame = "link4" if is_puma and model.existFrame("link4") else robot.end_frame
    fid = robot.frame_id(frame)
    if origin is None:
        if is_puma:
            from ._puma import load_puma560_data

            origin = (0.0, 0.0, load_puma560_data()["links"][0]["d"])
        else:
            origin = (0.0, 0.0, 0.0)
    if q_init is None:
        q_init = (-np.pi / 2, -0.3, 0.6) if is_puma else (0.0, 0.3, 0.6)
    w = 2 * np.pi / duration
    ik = [int(j) for j in ik_joints]
    if len(ik) != 3 or len(set(ik)) != 3 or not all(0 <= j < n for j in ik):
        raise ValueError(
            f"ik_joints must be 3 distinct joints of the {n}; got {ik_joints!r}"
        )
    free = [j for j in range(n) if j not in ik]
    center = np.zeros(n - 3) if wrist_center is None else np.asarray(wrist_center)
    if center.shape != (n - 3,):
        raise ValueError(
            f"wrist_center must have {n - 3} values (the joints not in "
            f"ik_joints); got shape {center.shape}"
        )

    def wrist(t):
        k = n - 3
        s, c = np.sin(w * t), np.cos(w * t)
        amp = wrist_amplitude * np.ones(k)
        return center + amp * s, amp * w * c, -amp * w**2 * s

    def position_and_jacobian(q):
        qc = robot.config(q)
        pin.framesForwardKinematics(model, data, qc)
        p = data.oMf[fid].translation.copy()
        J = pin.computeFrameJacobian(model, data, qc, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        return p, J

    def solve_ik(target, q):
        for _ in range(100):
            p, J = position_and_jacobian(q)
            err = target - p
            if np.linalg.norm(err) < 1e-13:
                break
            Ja = J[:, ik]
            dq = np.linalg.solve(Ja.T @ Ja + 1e-12 * np.eye(3), Ja.T @ err)
            q = q.copy()
            q[ik] += dq
        else:
            if np.linalg.norm(err) > 1e-9:
                raise RuntimeError(
                    f"figure_eight: inverse kinematics did not converge (error "
                    f"{np.linalg.norm(err):.2e} m); the curve may be out of reach."
                )
        return q

    t_samples = np.linspace(0.0, duration, int(n_samples))
    t_dense = np.linspace(0.0, duration, (int(n_samples) - 1) * n_dense + 1)
    alpha_of = lambda t: -2 * np.pi + 4 * np.pi * t / duration  # noqa: E731
    dalpha = 4 * np.pi / duration
    q = np.zeros(n)
    q[ik] = q_init
    Q = np.empty((len(t_samples), n))
    k = 0
    for i, t in enumerate(t_dense):
        q[free] = wrist(t)[0]
        x, _, _ = figure_eight_point(alpha_of(t), origin=origin, scale=scale)
        q = solve_ik(x, q)
        if i % n_dense == 0:
            Q[k] = q
            k += 1
    Qd = np.empty_like(Q)
    Qdd = np.empty_like(Q)
    for i, t in enumerate(t_samples):
        _, dx, ddx = figure_eight_point(alpha_of(t), origin=origin, scale=scale)
        xd, xdd = dx * dalpha, ddx * dalpha**2
        qw, qdw, qddw = wrist(t)
        _, J = position_and_jacobian(Q[i])
        Ja, Jw = J[:, ik], J[:, free]
        qd = np.empty(n)
        qd[free] = qdw
        qd[ik] = np.linalg.solve(Ja, xd - Jw @ qdw)
        qc = robot.config(Q[i])
        pin.forwardKinematics(model, data, qc, qd, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        jdqd = pin.getFrameClassicalAcceleration(
            model, data, fid, pin.LOCAL_WORLD_ALIGNED
        ).linear
        qdd = np.empty(n)
        qdd[free] = qddw
        qdd[ik] = np.linalg.solve(Ja, xdd - jdqd - Jw @ qddw)
        Qd[i], Qdd[i] = qd, qdd
    X = np.hstack([Q, Qd, Qdd])
    return t_samples, X, robot.inverse_dynamics(X)
