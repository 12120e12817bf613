"""Choose the positions' delay behind the torques on the training part of a log.

The logged velocities' delay behind the positions is measured without a model
(``velocity_delay="auto"``, :func:`sklearn_kbm.datasets.estimate_velocity_delay`);
the positions' delay behind the torques is not: for each candidate (in
samples of the log) the rigid-body identification with friction (and the
Stribeck levels of ``--stribeck-velocity``) is fitted on the same 2000
training rows ``bench_real_logs.py`` draws, less the validation part of
``stribeck_scan.py`` (the last training trajectories holding 20 % of them, or
the last 20 % in time), and the candidate with the least validation nMSE is
the one to pass as ``--position-delay``. The test part is not read for the
choice; its scores are printed after it, for the record (all test rows
together, and on the Baxter each test trajectory).

    python benchmarks/delay_scan.py --baxter ../shared/data/real/baxter_left_arm.npz \
        --stribeck-velocity 0.03
    python benchmarks/delay_scan.py --panda ../shared/data/real/panda_gaz2019.npz
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np
from bench_real_logs import (
    _physics,
    _split_baxter,
    _split_panda,
    _split_staubli,
    velocity_delay_arg,
)
from stribeck_scan import _validation_rows, score_candidate

from sklearn_kbm.experiments import log_kbm_params, log_method

#: candidate delays of the positions behind the torques, in samples of the log
CANDIDATES = (-2.0, -1.0, -0.5, 0.0, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    arm = ap.add_mutually_exclusive_group(required=True)
    arm.add_argument("--panda", help="the Panda log (.npz)")
    arm.add_argument("--baxter", help="the Baxter log (.npz)")
    arm.add_argument("--staubli", help="the folder of the TX40 data")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--stribeck-velocity", type=float, default=None)
    ap.add_argument(
        "--velocity-delay",
        type=velocity_delay_arg,
        default="auto",
        help="seconds, or 'auto' (default)",
    )
    ap.add_argument(
        "--candidates",
        default=None,
        help="comma-separated delays in samples of the log (default "
        + ",".join(f"{c:g}" for c in CANDIDATES)
        + ")",
    )
    ap.add_argument(
        "--model",
        default="rigid-body",
        help="the model that chooses: rigid-body (default) or a kbm-bench --log "
        "method without kinematics (gpr, kbm-factored, ...)",
    )
    ap.add_argument(
        "--no-test",
        action="store_true",
        help="validation only (skips the fit on every training row)",
    )
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    name = next(k for k in ("panda", "baxter", "staubli") if getattr(args, k))
    path = getattr(args, name)
    split, window, dt = {
        "panda": (_split_panda, 21, 1e-3),
        "baxter": (_split_baxter, 21, 1e-2),
        "staubli": (_split_staubli, 201, 2e-4),
    }[name]
    urdf = str(Path(path) / "tx40_mdh_modified.urdf") if name == "staubli" else None
    vd = args.velocity_delay
    rows = []
    # first: the log as it is (no delays), for the record
    candidates = (
        CANDIDATES
        if args.candidates is None
        else [float(c) for c in args.candidates.split(",") if c]
    )
    for k, vd_k in [(0.0, 0.0)] + [(k, vd) for k in candidates]:
        data, report = split(path, window, position_delay=k * dt, velocity_delay=vd_k)
        Xtr, ytr = data["train"]
        tests = data["tests"]
        pick = np.sort(np.random.default_rng(0).choice(len(Xtr), args.n, replace=False))
        X, y = Xtr[pick], ytr[pick]
        groups = data.get("train_groups")
        val_rows = _validation_rows(len(X), None if groups is None else groups[pick])

        def make(vs=args.stribeck_velocity, n_joints=y.shape[1]):
            if args.model == "rigid-body":
                return _physics(name, urdf, vs)
            params = log_kbm_params(coulomb_velocity=0.03, stribeck_velocity=vs)
            return log_method(args.model, n_joints, kbm_params=params)

        if args.no_test:
            row = score_candidate(make, X, y, val_rows)
        else:
            Xt, yt = next(iter(tests.values()))  # all test rows
            row = score_candidate(make, X, y, val_rows, Xt, yt, tests=tests)
        row |= dict(
            aligned=vd_k != 0.0 or k != 0.0,
            position_delay_samples=k,
            position_delay=k * dt,
            velocity_delay=report.get("velocity_delay"),
            velocity_delay_per_joint=report.get("velocity_delay_per_joint"),
        )
        rows.append(row)
        print(
            f"position delay {k:+.2f} samples: validation {row['validation_nmse']:.4f}"
            f"   (test {row.get('test_nmse', float('nan')):.4f}; velocity delay "
            f"{1e3 * (report.get('velocity_delay') or 0):.2f} ms)",
            flush=True,
        )
    best = min(rows[1:], key=lambda r: r["validation_nmse"])
    print(f"chosen by validation: position delay {best['position_delay']} s")
    suffix = "" if args.model == "rigid-body" else f"_{args.model}"
    out = Path(args.out or f"benchmarks/results/delay_scan_{name}{suffix}.json")
    meta = dict(
        uptime=os.popen("uptime").read().strip(),
        commit=os.popen("git rev-parse --short HEAD").read().strip(),
        stribeck_velocity=args.stribeck_velocity,
        n=args.n,
        model=args.model,
    )
    out.write_text(json.dumps({"rows": rows, "chosen": best, **meta}, indent=1))


if __name__ == "__main__":
    main()
