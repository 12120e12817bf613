"""One hour of a 6-joint arm at 1 kHz: from the log file to a validated model.

A simulated log stands in for a measured one (issue 24's "whole path" goal):
the 6-joint PUMA 560 of the Robotics Toolbox with its friction (viscous and
Coulomb), ``--trajectories`` sum-of-sines trajectories of ``--minutes`` /
``--trajectories`` each, sampled at 1 kHz, with what a real log has: encoder
positions quantised to 2^20 counts per turn, velocities with noise
(``--qd-noise`` rad/s), torques with noise (``--noise`` x the range of each
joint's torques), no accelerations. The log is written the way a user would
have it: a CSV file in :func:`sklearn_kbm.datasets.read_joint_log`'s layout
(or ``--format npz``), one trajectory after the other, a trajectory at a time.

The path, each step timed (wall clock) with its peak memory (the resident
set's high-water mark, reset before each step, minus the resident set at its
start):

1. ``read_joint_log`` of the file;
2. ``inverse_dynamics_from_log``: accelerations by the Savitzky-Golay
   derivative of the logged velocities, per trajectory, edges trimmed;
3. the last ``--test-trajectories`` trajectories test (every
   ``--test-every``-th sample), ``--n-train`` random samples of the others
   train: disjoint trajectories (a 6-joint model's few thousand well-spread
   samples determine it; an hour of 1 kHz rows would be days of normal
   equations, see the user guide's "Many logs, many machines");
4. ``KBMInverseDynamics(structure="lagrangian", estimation="bayesian",
   basis="fourier", friction=True).fit``;
5. ``predict(return_std=True)`` on the test samples.

Reported: nMSE per joint (MSE / variance of the test torques) against the
logged (noisy) torques and against the true ones (Pinocchio's RNEA and the
robot's friction at the true states), the coverage of the 95 % intervals
against the logged torques, and the errors of the filtered velocities and
accelerations against the true ones.

Run: ``python benchmarks/bench_log_hour.py --out benchmarks/results/log_hour.json``
(``--minutes 2 --trajectories 4 --n-train 300`` for a check in seconds).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

COUNTS_PER_TURN = 2**20
HARMONICS = 5


def _rss_mib(field="VmRSS"):
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


class Step:
    """Wall time and peak resident memory above the start of one step."""

    def __init__(self, name, record):
        self.name, self.record = name, record

    def __enter__(self):
        try:  # reset the high-water mark (Linux)
            Path("/proc/self/clear_refs").write_text("5")
        except OSError:
            pass
        self.rss0 = _rss_mib()
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        seconds = time.perf_counter() - self.t0
        peak = _rss_mib("VmHWM") - self.rss0
        self.record[self.name] = {"seconds": seconds, "peak_mib_above_start": peak}
        print(f"  {self.name}: {seconds:.1f} s, peak {peak:.0f} MiB above its start")


def sum_of_sines(t, n_joints, rng, amplitude):
    """Angles, velocities and accelerations of a random periodic trajectory:
    ``HARMONICS`` harmonics of a base frequency in [0.05, 0.15] Hz per joint,
    the amplitudes scaled so that each joint stays within ``amplitude`` of
    its centre."""
    f0 = rng.uniform(0.05, 0.15)
    k = np.arange(1, HARMONICS + 1)
    a = rng.normal(size=(n_joints, HARMONICS)) / k  # decaying spectrum
    a *= amplitude / np.abs(a).sum(1, keepdims=True)
    phi = rng.uniform(0, 2 * np.pi, size=(n_joints, HARMONICS))
    c = rng.uniform(-0.3, 0.3, size=n_joints)
    w = 2 * np.pi * f0 * k  # (H,)
    arg = w[None, None, :] * t[:, None, None] + phi[None]  # (T, n, H)
    q = c + (a * np.sin(arg)).sum(-1)
    qd = (a * w * np.cos(arg)).sum(-1)
    qdd = -(a * w**2 * np.sin(arg)).sum(-1)
    return q, qd, qdd


def simulate(path, robot, *, minutes, trajectories, noise, qd_noise, fmt, seed):
    """Write the log to ``path`` a trajectory at a time; return the torque
    noise's standard deviation per joint and the samples per trajectory (the
    true states are replayed from ``seed`` where needed)."""
    rng = np.random.default_rng(seed)
    n = robot.n_joints
    per = int(round(minutes * 60 * 1000 / trajectories))
    t = np.arange(per) * 1e-3
    # the noise level needs each joint's torque range: from a probe
    # trajectory of its own generator
    probe = np.random.default_rng(seed + 1)
    q, qd, qdd = sum_of_sines(t[::10], n, probe, 0.8)
    scale = noise * np.ptp(robot.inverse_dynamics(np.hstack([q, qd, qdd])), axis=0)
    header = (
        ["t", "trajectory"]
        + [f"q{j}" for j in range(n)]
        + [f"qd{j}" for j in range(n)]
        + [f"tau{j}" for j in range(n)]
    )
    parts = {"t": [], "trajectory": [], "q": [], "qd": [], "tau": []}
    with open(path, "w") as f:
        if fmt == "csv":
            f.write(",".join(header) + "\n")
        for r in range(trajectories):
            q, qd, qdd = sum_of_sines(t, n, rng, 0.8)
            tau = robot.inverse_dynamics(np.hstack([q, qd, qdd]))
            step = 2 * np.pi / COUNTS_PER_TURN
            q_log = np.round(q / step) * step
            qd_log = qd + qd_noise * rng.normal(size=qd.shape)
            tau_log = tau + scale * rng.normal(size=tau.shape)
            if fmt == "csv":
                block = np.column_stack([t, np.full(per, r), q_log, qd_log, tau_log])
                np.savetxt(f, block, delimiter=",", fmt="%.10g")
            else:
                for k, v in zip(
                    parts, (t, np.full(per, r), q_log, qd_log, tau_log), strict=True
                ):
                    parts[k].append(v)
    if fmt == "npz":
        np.savez(path, **{k: np.concatenate(v) for k, v in parts.items()})
    return scale, per


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--trajectories", type=int, default=60)
    parser.add_argument("--test-trajectories", type=int, default=10)
    parser.add_argument("--test-every", type=int, default=20)
    parser.add_argument("--n-train", type=int, default=5000)
    parser.add_argument("--noise", type=float, default=0.02)
    parser.add_argument("--qd-noise", type=float, default=2e-3)
    parser.add_argument("--format", choices=("csv", "npz"), default="csv")
    parser.add_argument(
        "--window",
        type=lambda s: s if s == "auto" else int(s),
        default=None,
        help="filter window in samples, or auto (None: 20 ms)",
    )
    parser.add_argument(
        "--sweep",
        type=lambda s: [int(w) for w in s.split(",") if w],
        default=[21, 51, 101, 201],
        help="filter windows whose derivative errors are reported",
    )
    parser.add_argument("--dir", default=None, help="where the log is written")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)

    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import (
        inverse_dynamics_from_log,
        load_robot,
        read_joint_log,
    )

    robot = load_robot("puma560", friction=True)
    n = robot.n_joints
    folder = Path(args.dir or tempfile.mkdtemp())
    path = folder / f"hour_log.{args.format}"
    result = {
        "config": vars(args),
        "robot": f"puma560, {n} joints, toolbox friction",
        "load_before": os.getloadavg(),
        "steps": {},
    }
    steps = result["steps"]
    print(f"load average before: {result['load_before']}")
    with Step("simulate and write (not part of the path)", steps):
        scale, per = simulate(
            path,
            robot,
            minutes=args.minutes,
            trajectories=args.trajectories,
            noise=args.noise,
            qd_noise=args.qd_noise,
            fmt=args.format,
            seed=args.seed,
        )
    size = path.stat().st_size
    result["file_mib"] = size / 2**20
    result["samples"] = per * args.trajectories
    print(f"  {path.name}: {size / 2**20:.0f} MiB, {per * args.trajectories} rows")

    with Step("read_joint_log", steps):
        log = read_joint_log(path)
    with Step("inverse_dynamics_from_log", steps):
        X, y, groups, report = inverse_dynamics_from_log(log, window=args.window)
    result["filter_report"] = {k: v for k, v in report.items() if k != "resampled"}
    result["filter_report"]["resampled"] = len(report["resampled"])
    result["window_sweep"] = []
    for w in args.sweep:  # the filter alone: errors of qd, qdd on the test rows
        Xw, _, gw, rw = inverse_dynamics_from_log(log, window=w)
        rows = np.flatnonzero(np.isin(gw, np.unique(gw)[-args.test_trajectories :]))
        rows = rows[:: args.test_every]
        true = _true_states(gw, rows, per, n, args.seed, rw["window"][0])
        result["window_sweep"].append(
            dict(window=rw["window"][0], **_derivative_errors(Xw[rows], true, n))
        )
        print(f"  window {rw['window'][0]}: {result['window_sweep'][-1]}")
        del Xw
    del log

    # the truth at the filtered samples: q is the logged (quantised) angle,
    # within 3e-6 rad of the true one; qd and qdd true from the generator
    test_labels = np.unique(groups)[-args.test_trajectories :]
    is_test = np.isin(groups, test_labels)
    rng = np.random.default_rng(args.seed + 2)
    train = rng.choice(np.flatnonzero(~is_test), size=args.n_train, replace=False)
    test = np.flatnonzero(is_test)[:: args.test_every]
    Xtr, ytr, Xte, yte = X[train], y[train], X[test], y[test]
    Xtrue = _true_states(groups, test, per, n, args.seed, report["window"][0])
    del X, y
    truth = robot.inverse_dynamics(Xtrue)
    result["derivative_rmse"] = _derivative_errors(Xte, Xtrue, n)

    model = KBMInverseDynamics(
        structure="lagrangian", estimation="bayesian", basis="fourier", friction=True
    )
    with Step("fit", steps):
        model.fit(Xtr, ytr)
    with Step("predict", steps):
        mean, std = model.predict(Xte, return_std=True)

    def nmse(ref):
        return ((mean - ref) ** 2).mean(0) / ref.var(0)

    result["n_train"], result["n_test"] = int(len(train)), int(len(test))
    result["nmse_logged"] = nmse(yte).tolist()
    result["nmse_true"] = nmse(truth).tolist()
    result["coverage95"] = (np.abs(mean - yte) <= 1.96 * std).mean(0).tolist()
    result["rmse_over_sigma_true"] = (
        np.sqrt(((mean - truth) ** 2).mean(0)) / scale
    ).tolist()
    result["positive_inertia"] = str(model.inertia_certificate_.status)
    result["load_after"] = os.getloadavg()
    path.unlink()
    print(json.dumps({k: v for k, v in result.items() if k != "config"}, indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1))


def _derivative_errors(X, true, n):
    """RMS errors of the filtered velocities and accelerations (over joints
    and rows), and the RMS of the true accelerations for scale."""

    def rms(a):
        return float(np.sqrt(np.mean(a**2)))

    return {
        "qd_rmse": rms(X[:, n : 2 * n] - true[:, n : 2 * n]),
        "qdd_rmse": rms(X[:, 2 * n :] - true[:, 2 * n :]),
        "qdd_rms": rms(true[:, 2 * n :]),
    }


def _true_states(groups, rows, per, n, seed, window):
    """The generator's exact ``[q, qd, qdd]`` at the filtered ``rows`` (the
    generator is replayed; a trimmed trajectory starts ``window // 2``
    samples in)."""
    rng = np.random.default_rng(seed)
    t = np.arange(per) * 1e-3
    out = np.empty((rows.size, 3 * n))
    labels = groups[rows]
    first = {g: int(np.flatnonzero(groups == g)[0]) for g in np.unique(labels)}
    for r in range(int(labels.max()) + 1):
        q, qd, qdd = sum_of_sines(t, n, rng, 0.8)
        rng.normal(size=q.shape)  # the velocity and torque noise of that pass
        rng.normal(size=q.shape)
        mine = labels == r
        if mine.any():
            k = rows[mine] - first[r] + window // 2
            out[mine] = np.hstack([q[k], qd[k], qdd[k]])
    return out


if __name__ == "__main__":
    main()
