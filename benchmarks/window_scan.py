"""Choose the derivative filter's window on the training part of a measured log.

The accelerations of a log come from a Savitzky-Golay derivative of the
logged velocities; its window trades noise for lag-free bandwidth, and no
rule from the sample rate alone knows the arm. For each candidate window the
log is filtered again, the same 2000 training rows ``bench_real_logs.py``
draws are taken, and the rigid-body identification with friction (and the
Stribeck levels, where given) is fitted on them less a validation part: the
last training trajectories that hold 20 % of the rows (or the last 20 % in
time). The window with the smallest validation nMSE is the one to pass as
``--window``; the test part is not read for the choice, and its scores are
printed after it, for the record. The torques are never filtered, so every
window is scored against the same measured torques.

    python benchmarks/window_scan.py --baxter ../shared/data/real/baxter_left_arm.npz
"""

from __future__ import annotations

import argparse
import json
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

CANDIDATES = {
    "baxter": (7, 11, 15, 21, 31, 41),
    "panda": (11, 21, 31, 51, 81),
    "staubli": (51, 101, 201, 401),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    arm = ap.add_mutually_exclusive_group(required=True)
    arm.add_argument("--staubli", help="the folder of the TX40 data")
    arm.add_argument("--baxter", help="the Baxter log (.npz)")
    arm.add_argument("--panda", help="the Panda log (.npz)")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--stribeck-velocity", type=float, default=None)
    ap.add_argument("--position-delay", type=float, default=0.0)
    ap.add_argument(
        "--velocity-delay",
        type=velocity_delay_arg,
        default=0.0,
        help="seconds or 'auto'",
    )
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    delays = dict(
        position_delay=args.position_delay, velocity_delay=args.velocity_delay
    )
    name, path = next((k, v) for k, v in vars(args).items() if v and k in CANDIDATES)
    split = {"staubli": _split_staubli, "baxter": _split_baxter, "panda": _split_panda}
    urdf = str(Path(path) / "tx40_mdh_modified.urdf") if name == "staubli" else None
    rows = []
    for window in CANDIDATES[name]:
        data, report = split[name](path, window, **delays)
        Xtr, ytr = data["train"]
        Xt, yt = next(iter(data["tests"].values()))  # all test rows
        pick = np.sort(np.random.default_rng(0).choice(len(Xtr), args.n, replace=False))
        X, y = Xtr[pick], ytr[pick]
        groups = data.get("train_groups")
        val = _validation_rows(len(X), None if groups is None else groups[pick])
        row = score_candidate(
            lambda: _physics(name, urdf, args.stribeck_velocity), X, y, val, Xt, yt
        )
        rows.append(dict(window=window, **row))
        print(
            f"window {window:>4}: validation {row['validation_nmse']:.4f}   "
            f"(test {row['test_nmse']:.4f})",
            flush=True,
        )
    best = min(rows, key=lambda r: r["validation_nmse"])
    print(f"chosen by validation: window = {best['window']}")
    out = Path(args.out or f"benchmarks/results/window_scan_{name}.json")
    out.write_text(
        json.dumps(
            {
                "stribeck_velocity": args.stribeck_velocity,
                **delays,
                "rows": rows,
                "chosen": best,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
