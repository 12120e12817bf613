"""Savitzky-Golay derivatives of measured logs: ``X = [q, qd, qdd]``, ``y`` and
trajectory ``groups``, and the choice of the filter's window.

The accelerations (and the velocities, where missing) come from a zero-phase
Savitzky-Golay derivative filter applied to each trajectory on its own (never
across a boundary), on a uniform time grid (an irregular one is resampled
first), with the filter's edges trimmed. ``groups`` keeps each sample's
trajectory, so that ``GroupKFold`` never tests on a trajectory it trained on:
neighbouring samples of a 1 kHz log are nearly the same sample, and random
splits of them leak.
"""

from __future__ import annotations

import warnings

import numpy as np

from ._delays import MAX_DELAY_SECONDS, align, estimate_velocity_delay
from ._grid import IRREGULAR_DT, WINDOW_SECONDS, _uniform, _window  # noqa: F401
from ._joint_log import JointLog

__all__ = ["inverse_dynamics_from_log", "noise_std"]

#: ``window="auto"``: candidate windows (geometric, from the shortest the
#: filter allows), their longest in seconds, and the samples the choice uses.
AUTO_CANDIDATES = 16
AUTO_MAX_SECONDS = 1.0
AUTO_SAMPLES = 200_000


def noise_std(x) -> np.ndarray:
    """Standard deviation of white noise on a smooth, densely sampled signal.

    From the fourth differences along the rows: their noise part has variance
    ``70 sigma^2``, while a smooth signal's part is of the order of its fourth
    derivative times ``dt^4``; robust to outliers (median absolute deviation).

    Parameters
    ----------
    x : array-like of shape (n_samples, n_columns)
        Samples on a uniform time grid.

    Returns
    -------
    sigma : ndarray of shape (n_columns,)
        The noise's standard deviation per column.
    """
    d4 = np.diff(np.asarray(x, dtype=float), n=4, axis=0)
    return 1.4826 * np.median(np.abs(d4), axis=0) / np.sqrt(70.0)


def _choose_window(signals, dt, polyorder, deriv):
    """The odd window whose estimated mean squared error of the ``deriv``-th
    derivative, summed over the columns, is smallest.

    For a candidate ``w``: the noise variance ``sigma^2 ||c_w||^2`` of its
    filter plus its squared bias, estimated against a shorter reference window
    (whose bias is negligible) as the mean square difference of the two
    estimates less the noise part of that difference,
    ``sigma^2 ||c_w - c_ref||^2``.
    ``signals``: one array per trajectory, on a uniform grid of step ``dt``.
    """
    from scipy.signal import savgol_coeffs, savgol_filter

    sigma2 = np.mean([noise_std(x) ** 2 for x in signals], axis=0)
    ref = _window(dt, polyorder + 2, polyorder)
    top = max(ref, min(min(len(x) for x in signals) // 4, int(AUTO_MAX_SECONDS / dt)))
    grid = sorted(
        {_window(dt, w, polyorder) for w in np.geomspace(ref, top, AUTO_CANDIDATES)}
    )
    edge = grid[-1] // 2
    signals = [x for x in signals if len(x) > 2 * edge]

    def estimate(x, w):
        a = savgol_filter(x, w, polyorder, deriv=deriv, delta=dt, axis=0, mode="interp")
        return a[edge : len(x) - edge]

    estimates = {w: [estimate(x, w) for x in signals] for w in grid}

    def risks(ref):
        c_ref = savgol_coeffs(ref, polyorder, deriv=deriv, delta=dt)
        out = []
        for w in grid:
            c = savgol_coeffs(w, polyorder, deriv=deriv, delta=dt)
            diff = np.zeros(max(w, ref))
            diff[(diff.size - w) // 2 :][:w] += c
            diff[(diff.size - ref) // 2 :][:ref] -= c_ref
            d = np.concatenate(
                [(a - r) ** 2 for a, r in zip(estimates[w], estimates[ref])]
            ).mean(axis=0)
            bias2 = np.maximum(0.0, d - sigma2 * np.sum(diff**2))
            out.append(float(np.sum(sigma2 * np.sum(c**2) + bias2)))
        return out

    def least(risk):
        # the shortest window within rounding of the least risk (noise-free logs)
        floor = min(risk)
        return next(i for i, r in enumerate(risk) if r <= floor * (1 + 1e-9) + 1e-300)

    # against the shortest window, then against a third of the first choice:
    # its bias is still small and its noise, which floors the estimates of
    # the squared biases, far smaller
    risk = risks(grid[0])
    ref = max([w for w in grid if 3 * w <= grid[least(risk)]], default=grid[0])
    if ref != grid[0]:
        risk = risks(ref)
    return grid[least(risk)], dict(
        noise_std=np.sqrt(sigma2).tolist(),
        candidates=grid,
        estimated_rmse=[float(np.sqrt(r / sigma2.size)) for r in risk],
        reference=ref,
    )


def inverse_dynamics_from_log(
    log: JointLog,
    *,
    window=None,
    polyorder: int = 3,
    trim: bool = True,
    every: int = 1,
    position_delay: float = 0.0,
    velocity_delay=0.0,
):
    """``X = [q, qd, qdd]``, torques ``y`` and trajectory ``groups`` of a log.

    Per trajectory: resampled onto a uniform time grid where its time steps
    vary by more than 1 %; accelerations by a zero-phase Savitzky-Golay
    derivative of the velocities (velocities and accelerations from the
    positions where no velocities were logged); the first and last
    ``window // 2`` samples trimmed, where the filter sees only one side.

    Parameters
    ----------
    log : JointLog
        The measured log (see :func:`read_joint_log`).
    window : int, None or "auto", default=None
        Filter window in samples (odd, at least ``polyorder + 2``); None:
        about 20 ms of samples at the log's rate; ``"auto"``: the window
        whose estimated mean squared error of the accelerations is least
        (below), on the first 200,000 samples.
    polyorder : int, default=3
        Degree of the filter's local polynomial: a trajectory that is such a
        polynomial in time is differentiated exactly.
    trim : bool, default=True
        Drop the samples within half a window of a trajectory's ends.
    every : int, default=1
        Keep every ``every``-th sample after filtering (a 1 kHz log holds
        far more samples than information).
    position_delay : float, default=0.0
        How much later than the torques the positions are logged, in
        seconds: the row of time ``t`` gets the positions logged at ``t +
        position_delay`` (a cubic spline between samples; rows that would
        need samples beyond a trajectory's ends are dropped). No model-free
        estimate exists: choose it by the torque model's error on held-out
        trajectories (the user guide's "Your robot's log").
    velocity_delay : float or "auto", default=0.0
        How much later than the positions the logged velocities are, in
        seconds (a drive's filtered velocity is older than its position);
        the velocities are read ``position_delay + velocity_delay`` later.
        ``"auto"``: :func:`estimate_velocity_delay`'s measurement. Ignored
        without logged velocities (those from the positions share their time).

    Notes
    -----
    ``window="auto"`` estimates each joint's noise :math:`\\sigma` on the
    differentiated signal (the velocities, or the positions where none were
    logged) from its fourth differences (:func:`noise_std`), and for 16
    windows from the shortest to 1 s (or a quarter of the shortest
    trajectory) the mean squared error of the accelerations: the filter's
    noise variance :math:`\\sigma^2 \\lVert c_w \\rVert^2` plus its squared bias,
    the mean square difference to a shorter reference window's estimate less
    the noise part of that difference (the reference: the shortest window,
    then the longest candidate within a third of the first choice, whose
    noise floors the bias estimates far less). Slow trajectories with noisy velocities
    want long windows (0.2 s and more at 1 kHz), fast clean ones short
    windows; the report's ``window_choice`` gives the noise, the candidates
    and their estimated RMS errors.

    Returns
    -------
    X : ndarray of shape (n_samples_out, 3 * n_joints)
        ``[q, qd, qdd]``.
    y : ndarray of shape (n_samples_out, n_joints)
        Joint torques.
    groups : ndarray of shape (n_samples_out,)
        Trajectory label of each sample, for ``GroupKFold`` and
        ``cross_val_score(..., groups=groups)``.
    report : dict
        What was done: ``rate_hz``, ``window``, ``polyorder``,
        ``velocities`` (``"logged"`` or ``"from positions"``), ``resampled``
        (trajectory labels), ``trimmed`` and ``kept`` sample counts,
        ``n_trajectories``, ``position_delay`` and ``velocity_delay`` (seconds)
        and the rows ``dropped_by_delays``; with ``velocity_delay="auto"`` also
        ``velocity_delay_per_joint``; with ``window="auto"`` also ``window_choice``
        (``noise_std`` per joint, ``candidates``, their ``estimated_rmse``,
        the ``reference`` window, the ``chosen`` window, its ``seconds``,
        ``samples_used``).
    """
    from scipy.signal import savgol_filter

    if int(every) < 1:
        raise ValueError(f"every must be a positive integer; got {every}.")
    still = np.ptp(log.q, axis=0) == 0
    if still.any():
        raise ValueError(
            f"joint {int(np.flatnonzero(still)[0])} never moves in this log: no "
            "model can learn its terms; drop the joint (and its torque) or log a "
            "trajectory that moves it."
        )
    peak = float(np.abs(log.tau).max())
    if peak > 1e4 or peak < 1e-3:
        warnings.warn(
            f"the largest torque of the log is {peak:.3g}: an arm's joint torques "
            "are usually between 1e-3 and 1e4 N m; check the units (mN m, motor "
            "side without the reduction ratio?).",
            UserWarning,
            stacklevel=2,
        )
    labels = list(dict.fromkeys(log.trajectory.tolist()))  # in order of appearance
    position_delay, velocity_delay, per_joint = _delays(
        log, position_delay, velocity_delay, window, polyorder
    )
    dropped = 0
    choice = None
    if isinstance(window, str):
        if window != "auto":
            raise ValueError(
                f"window is an odd integer, None or 'auto'; got {window!r}."
            )
        seconds, choice = _auto_window(log, labels, polyorder)
    parts, report_resampled, dts = [], [], []
    trimmed = 0
    for label in labels:
        q, qd, tau, dt, resampled = _uniform(log, label)
        if resampled:
            report_resampled.append(label)
        q, qd, tau, lost = align(q, qd, tau, dt, position_delay, velocity_delay)
        dropped += lost
        w = _window(dt, window if choice is None else seconds / dt, polyorder)
        if q.shape[0] < w + (w - 1 if trim else 0):
            raise ValueError(
                f"trajectory {label!r} has {q.shape[0]} samples; the derivative "
                f"filter needs at least {w + (w - 1 if trim else 0)} (a window of "
                f"{w}{' and its trimmed edges' if trim else ''})."
            )
        kw = dict(window_length=w, polyorder=polyorder, delta=dt, axis=0, mode="interp")
        if qd is None:
            qd = savgol_filter(q, deriv=1, **kw)
            qdd = savgol_filter(q, deriv=2, **kw)
        else:
            qdd = savgol_filter(qd, deriv=1, **kw)
        start, stop = (w // 2, q.shape[0] - w // 2) if trim else (0, q.shape[0])
        keep = slice(start, stop, int(every))
        trimmed += 2 * (w // 2) if trim else 0
        block = np.hstack([q[keep], qd[keep], qdd[keep]])
        parts.append((block, tau[keep], np.full(len(block), label)))
        dts.append((dt, w))
    X = np.concatenate([p[0] for p in parts])
    y = np.concatenate([p[1] for p in parts])
    groups = np.concatenate([p[2] for p in parts])
    rate = 1.0 / float(np.median([d for d, _ in dts]))
    report = dict(
        rate_hz=rate,
        window=sorted({w for _, w in dts}),
        polyorder=polyorder,
        velocities="logged" if log.qd is not None else "from positions",
        resampled=report_resampled,
        trimmed=trimmed,
        kept=int(X.shape[0]),
        n_trajectories=len(labels),
        position_delay=position_delay,
        velocity_delay=velocity_delay,
        dropped_by_delays=dropped,
    )
    if per_joint is not None:
        report["velocity_delay_per_joint"] = per_joint.tolist()
    if choice is not None:
        report["window_choice"] = choice
    return X, y, groups, report


def _delays(log, position_delay, velocity_delay, window, polyorder):
    """The two delays in seconds (``"auto"`` measured) and the per-joint
    measurement (None unless measured)."""
    per_joint = None
    if isinstance(velocity_delay, str):
        if velocity_delay != "auto":
            raise ValueError(
                f"velocity_delay is a number of seconds or 'auto'; got {velocity_delay!r}."
            )
        if log.qd is None:
            raise ValueError(
                "velocity_delay='auto' needs logged velocities; this log has none "
                "(its velocities come from the positions and share their time)."
            )
        velocity_delay, per_joint = estimate_velocity_delay(
            log,
            window=window if not isinstance(window, str) else None,
            polyorder=polyorder,
        )
    delays = dict(position_delay=position_delay, velocity_delay=velocity_delay)
    for name, value in delays.items():
        value = float(value)
        if not np.isfinite(value) or abs(value) > MAX_DELAY_SECONDS * 10:
            raise ValueError(
                f"{name} is {value!r} s; expected a finite delay of at most "
                f"{MAX_DELAY_SECONDS * 10} s (a few samples of a logging chain)."
            )
    if log.qd is None:
        velocity_delay = 0.0
    return float(position_delay), float(velocity_delay), per_joint


def _auto_window(log, labels, polyorder):
    """The filter's length in seconds chosen by :func:`_choose_window` on the
    first ``AUTO_SAMPLES`` samples of the log (whole trajectories, the last
    one cut), and the report of the choice."""
    signals, total, dt0 = [], 0, None
    for label in labels:
        q, qd, _, dt, _ = _uniform(log, label)
        dt0 = dt if dt0 is None else dt0
        if abs(dt - dt0) > IRREGULAR_DT * dt0:
            continue  # another rate: the choice is in seconds, made at the first
        x = q if qd is None else qd
        signals.append(x[: AUTO_SAMPLES - total])
        total += len(signals[-1])
        if total >= AUTO_SAMPLES:
            break
    w, choice = _choose_window(
        signals, dt0, polyorder, deriv=2 if log.qd is None else 1
    )
    choice.update(chosen=w, seconds=w * dt0, samples_used=total)
    return w * dt0, choice
