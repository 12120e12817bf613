"""A 1 kHz computed-torque loop with the learned model inside, adapting online."""

from __future__ import annotations

import time

import numpy as np

__all__ = ["closed_loop"]


def _reference(t, n):
    """Smooth joint references inside +-45 deg: sums of two sines per joint."""
    k = np.arange(1, n + 1)
    a, b = 0.45 / k**0.3, 0.2
    w1, w2 = 1.1 + 0.37 * k, 2.3 + 0.21 * k
    q = a * np.sin(w1 * t) + b * np.sin(w2 * t + k)
    qd = a * w1 * np.cos(w1 * t) + b * w2 * np.cos(w2 * t + k)
    qdd = -a * w1**2 * np.sin(w1 * t) - b * w2**2 * np.sin(w2 * t + k)
    return q, qd, qdd


def closed_loop(
    robot,
    tool,
    evaluator=None,
    *,
    duration=6.0,
    attach_at=3.0,
    dt=1e-3,
    bandwidth=20.0,
    adapt=False,
    learning_rate=0.3,
    true_model=False,
):
    """Simulate a PD + feed-forward controller on ``robot``, ``tool`` from ``attach_at``.

    The PD gains of joint ``j`` are ``M_jj w^2`` and ``2 M_jj w`` (``M_jj``
    the geometric mean of the diagonal inertias with and without tool at
    ``q = 0``, ``w = bandwidth`` in rad/s): one fixed gain for both loads (the
    tool multiplies the wrist's inertia by 60), stable at 1 kHz for both. The plant is
    Pinocchio's ABA (semi-implicit Euler at ``dt``); the
    feed-forward is ``evaluator(q_ref, qd_ref, qdd_ref)`` (a
    :class:`~sklearn_kbm.evaluators.TorqueEvaluator`), the true inverse dynamics of the
    current plant (``true_model=True``), or none (PD only). With
    ``adapt="rls"`` (an :class:`~sklearn_kbm.evaluators.RLSTorqueEvaluator`) or
    ``adapt="nlms"`` the evaluator takes one step per control step from the
    measured ``(q, qd, qdd, tau)`` (the joint-torque sensor of the paper's
    set-up, noise-free here).

    Parameters
    ----------
    robot : Robot
        The arm without the tool: the plant before ``attach_at``.
    tool : Robot
        The same arm with the tool attached (e.g. a payload): the plant from
        ``attach_at`` on.
    evaluator : TorqueEvaluator, optional
        Feed-forward model, called at the reference ``(q, qd, qdd)``; it is
        adapted in place when ``adapt`` is set. None: the true model or PD
        only (see ``true_model``).
    duration : float, default=6.0
        Simulated time (seconds).
    attach_at : float, default=3.0
        Time (seconds) at which the tool is attached.
    dt : float, default=1e-3
        Control and integration step (seconds).
    bandwidth : float, default=20.0
        The PD loop's bandwidth ``w`` (rad/s).
    adapt : {False, "rls", "nlms"}, default=False
        Online adaptation of ``evaluator`` at every step: by
        ``evaluator.rls_step`` (an :class:`~sklearn_kbm.evaluators.RLSTorqueEvaluator`)
        or by ``evaluator.nlms_step``; False: none.
    learning_rate : float, default=0.3
        The NLMS step's learning rate (``adapt="nlms"`` only).
    true_model : bool, default=False
        Without ``evaluator``: feed forward the current plant's exact inverse
        dynamics (RNEA) instead of nothing.

    Returns
    -------
    result : dict
        ``t`` (the step times, seconds), ``error`` (joint tracking error
        ``q_ref - q`` in radians, (steps, n)), and ``work_median_s`` and
        ``work_p99_s``, the median and 99th percentile wall time (seconds)
        of the controller's work per step (model evaluation and adaptation;
        the plant excluded).
    """
    import pinocchio as pin

    n = robot.n_joints
    Mjj = np.sqrt(
        np.diag(robot.inertia_matrix(np.zeros((1, n)))[0])
        * np.diag(tool.inertia_matrix(np.zeros((1, n)))[0])
    )
    kp, kd = Mjj * bandwidth**2, 2.0 * Mjj * bandwidth
    steps = int(round(duration / dt))
    q, qd = _reference(0.0, n)[:2]
    q, qd = q.copy(), qd.copy()
    err = np.empty((steps, n))
    work = np.empty(steps)
    for i in range(steps):
        t = i * dt
        plant = tool if t >= attach_at else robot
        qr, qdr, qddr = _reference(t, n)
        t0 = time.perf_counter()
        if evaluator is not None:
            ff = evaluator(qr, qdr, qddr)
        elif true_model:
            ff = pin.rnea(plant.model, plant.data, plant.config(qr), qdr, qddr).copy()
        else:
            ff = np.zeros(n)
        tau = ff + kp * (qr - q) + kd * (qdr - qd)
        work[i] = time.perf_counter() - t0
        qdd = pin.aba(plant.model, plant.data, plant.config(q), qd, tau).copy()
        if adapt:
            t0 = time.perf_counter()
            if adapt == "rls":
                evaluator.rls_step(q, qd, qdd, tau)
            else:
                evaluator.nlms_step(q, qd, qdd, tau, learning_rate=learning_rate)
            work[i] += time.perf_counter() - t0
        qd = qd + dt * qdd
        q = q + dt * qd
        err[i] = qr - q
    return {
        "t": np.arange(steps) * dt,
        "error": err,
        "work_median_s": float(np.median(work)),
        "work_p99_s": float(np.percentile(work, 99)),
    }
