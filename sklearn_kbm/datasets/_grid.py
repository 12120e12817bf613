"""A log's trajectories on a uniform time grid, and the derivative filter's
window in samples: shared by the derivatives and the delay estimate."""

from __future__ import annotations

import numpy as np

__all__ = ["IRREGULAR_DT", "WINDOW_SECONDS"]

#: Default length of the derivative filter's window, in seconds.
WINDOW_SECONDS = 0.02

#: Relative spread of the time steps beyond which a trajectory is resampled.
IRREGULAR_DT = 0.01


def _window(dt, window, polyorder):
    if window is None:
        window = int(round(WINDOW_SECONDS / dt))
    window = max(int(window), polyorder + 2)
    return window + 1 - window % 2  # odd


def _uniform(log, label):
    """One trajectory's ``q, qd, tau`` on a uniform time grid, its step and
    whether it was resampled."""
    rows = np.flatnonzero(log.trajectory == label)
    t = log.t[rows]
    steps = np.diff(t)
    if steps.size == 0 or np.any(steps <= 0):
        bad = rows[1:][steps <= 0]
        where = f" at row {int(bad[0])}" if bad.size else ""
        raise ValueError(
            f"time does not increase within trajectory {label!r}{where}: sort "
            "the log by time, or label its trajectories."
        )
    q, tau = log.q[rows], log.tau[rows]
    qd = None if log.qd is None else log.qd[rows]
    dt = float(np.median(steps))
    if np.ptp(steps) <= IRREGULAR_DT * dt:
        return q, qd, tau, dt, False
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)

    def on_grid(a):
        return np.column_stack([np.interp(grid, t, c) for c in a.T])

    return on_grid(q), None if qd is None else on_grid(qd), on_grid(tau), dt, True
