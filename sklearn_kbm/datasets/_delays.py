"""Time alignment of a log's signals: delays of the logged positions behind
the torques and of the logged velocities behind the positions.

A joint log's columns share one time stamp, but the sensors behind them need
not: a velocity estimated in the drive by a backward difference and a filter
is older than the position it came from, and a torque from a spring's
deflection may be read before the encoder. A model fitted on misaligned
columns learns the misalignment as noise. The velocity's delay can be
measured without any model (the positions' zero-phase derivative is the
velocity at the positions' time); the positions' delay behind the torques
needs a model of the torques, so it is chosen on held-out trajectories.
"""

from __future__ import annotations

import numpy as np

from ._grid import _uniform, _window

__all__ = ["estimate_velocity_delay"]

#: Largest delay :func:`estimate_velocity_delay` considers, in seconds.
MAX_DELAY_SECONDS = 0.1

#: :func:`estimate_velocity_delay` reads at most this many samples (whole
#: trajectories in order, the last one cut) and searches a grid of at most
#: ``2 * GRID_STEPS + 1`` delays before refining between neighbours.
ESTIMATE_SAMPLES = 200_000
GRID_STEPS = 50


def _spline(x):
    """The cubic spline through the rows of ``x``, in units of samples."""
    from scipy.interpolate import make_interp_spline

    n = x.shape[0]
    return make_interp_spline(np.arange(n), x, k=min(3, n - 1), axis=0)


def _shifted(x, shift):
    """``x`` at fractional sample positions ``i + shift`` (a cubic spline
    through the samples, no extrapolation: rows outside become NaN)."""
    n = x.shape[0]
    if shift == 0:
        return x.copy()
    where = np.arange(n) + float(shift)
    out = np.full_like(x, np.nan, dtype=float)
    inside = (where >= 0) & (where <= n - 1)
    out[inside] = _spline(x)(where[inside])
    return out


def align(q, qd, tau, dt, position_delay, velocity_delay):
    """One trajectory's ``q, qd, tau`` on the torques' time: the positions
    read ``position_delay`` seconds later, the velocities ``position_delay +
    velocity_delay`` later (cubic spline); the rows where a shifted signal
    would be extrapolated are dropped. Returns the three and the number of
    rows dropped."""
    a = position_delay / dt
    b = a + (velocity_delay / dt if qd is not None else 0.0)
    if a == 0 and b == 0:
        return q, qd, tau, 0
    q = _shifted(q, a)
    qd = None if qd is None else _shifted(qd, b)
    ok = ~np.isnan(q[:, 0])
    if qd is not None:
        ok &= ~np.isnan(qd[:, 0])
    rows = np.flatnonzero(ok)
    keep = slice(rows[0], rows[-1] + 1) if rows.size else slice(0, 0)
    dropped = q.shape[0] - rows.size
    return q[keep], None if qd is None else qd[keep], tau[keep], int(dropped)


def estimate_velocity_delay(
    log, *, window=None, polyorder: int = 3, max_delay: float = MAX_DELAY_SECONDS
):
    """How much later than the positions a log's velocities are, in seconds.

    Per trajectory, the zero-phase Savitzky-Golay derivative of the positions
    is the velocity at the positions' time; the delay ``d`` is the one that
    makes the logged velocity read ``d`` seconds later (a cubic spline between
    samples) closest to it in the least-squares sense, pooled over joints and
    trajectories (the first 200,000 samples), searched up to ``max_delay``
    on a grid of steps of half a sample or ``max_delay / 50``, whichever is
    longer, and refined between the best point's neighbours. No model of the
    torques is involved.

    Parameters
    ----------
    log : JointLog
        A log with logged velocities (``log.qd`` not None).
    window : int or None, default=None
        Window of the positions' derivative filter in samples; None: about
        20 ms of samples at the log's rate (as in
        :func:`inverse_dynamics_from_log`).
    polyorder : int, default=3
        Degree of the filter's local polynomial.
    max_delay : float, default=0.1
        Largest delay considered, in seconds, either sign.

    Returns
    -------
    delay : float
        The velocities' delay behind the positions in seconds (negative: the
        velocities lead). Pass it as ``velocity_delay`` to
        :func:`inverse_dynamics_from_log`.
    per_joint : ndarray of shape (n_joints,)
        The same, each joint on its own: joints that disagree much suggest
        a delay that is not one number (or a joint that hardly moves).

    Examples
    --------
    A log whose velocities are those of 15 ms earlier:

    >>> import numpy as np
    >>> from sklearn_kbm.datasets import JointLog, estimate_velocity_delay
    >>> t = np.arange(0.0, 10.0, 0.01)
    >>> w = np.array([1.0, 1.7])
    >>> q = np.sin(w * t[:, None])
    >>> qd = w * np.cos(w * (t[:, None] - 0.015))
    >>> log = JointLog(t=t, q=q, qd=qd, tau=q)
    >>> delay, per_joint = estimate_velocity_delay(log, window=21)
    >>> print(f"{1e3 * delay:.2f} ms")
    15.00 ms
    """
    from scipy.optimize import minimize_scalar
    from scipy.signal import savgol_filter

    if log.qd is None:
        raise ValueError(
            "the log has no velocities: there is no velocity delay to estimate "
            "(the velocities come from the positions and share their time)."
        )
    parts, total = [], 0
    for label in dict.fromkeys(log.trajectory.tolist()):
        if total >= ESTIMATE_SAMPLES:
            break
        q, qd, _, dt, _ = _uniform(log, label)
        q, qd = q[: ESTIMATE_SAMPLES - total], qd[: ESTIMATE_SAMPLES - total]
        w = _window(dt, window, polyorder)
        reach = int(np.ceil(max_delay / dt)) + 1
        if q.shape[0] < w + 2 * reach + 2:
            continue
        v = savgol_filter(q, w, polyorder, deriv=1, delta=dt, axis=0, mode="interp")
        edge = w // 2 + reach
        inner = np.arange(edge, v.shape[0] - edge)
        parts.append((v[inner], _spline(qd), inner, dt))
        total += q.shape[0]
    if not parts:
        raise ValueError(
            f"no trajectory is long enough to estimate a delay of up to "
            f"{max_delay} s with this filter's window."
        )

    def sse(delay):
        """Squared error per joint of the velocities read ``delay`` later."""
        return sum(
            np.sum((spline(inner + delay / dt) - v) ** 2, 0)
            for v, spline, inner, dt in parts
        )

    dt0 = parts[0][3]
    step = max(dt0 / 2, max_delay / GRID_STEPS)
    grid = np.linspace(-max_delay, max_delay, 2 * int(round(max_delay / step)) + 1)
    errs = np.array([sse(d) for d in grid])  # (n_grid, n_joints)

    def refine(k, col):
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        res = minimize_scalar(
            lambda d: float(np.sum(sse(d)[col])),
            bounds=(lo, hi),
            method="bounded",
            options=dict(xatol=1e-4 * dt0),
        )
        return float(res.x)

    pooled = refine(int(np.argmin(errs.sum(1))), slice(None))
    per_joint = np.array(
        [refine(int(np.argmin(errs[:, j])), j) for j in range(errs.shape[1])]
    )
    return pooled, per_joint
