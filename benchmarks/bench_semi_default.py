"""The default semi-parametric model against its physics part alone (issue 40).

``SemiParametricRegressor(RigidBodyRegressor(panda, friction=True))`` with every
default (its KBM residual gated on the last 20 % of the training rows,
``gate="auto"``) on the measured Panda log: 2000 training rows drawn from the
first 70 % of the time (kept in time order), Savitzky-Golay window 21, tested
on the last 30 %; nMSE per joint (MSE / variance of the test torques).

Run: ``python benchmarks/bench_semi_default.py --panda ../shared/data/real/panda_gaz2019.npz``
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np


def main(argv=None):
    from sklearn_kbm import SemiParametricRegressor
    from sklearn_kbm.baselines import RigidBodyRegressor
    from sklearn_kbm.datasets import (
        inverse_dynamics_from_log,
        load_robot,
        read_joint_log,
    )

    ap = argparse.ArgumentParser()
    ap.add_argument("--panda", required=True)
    ap.add_argument("--out", default="benchmarks/results/semi_default.json")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    X, y, _, _ = inverse_dynamics_from_log(read_joint_log(args.panda), window=21)
    cut = int(0.7 * len(X))
    idx = np.sort(np.random.default_rng(0).choice(cut, 2000, replace=False))
    Xtr, ytr, Xte, yte = X[idx], y[idx], X[cut:], y[cut:]
    robot = load_robot("panda")
    out = {"uptime": os.popen("uptime").read().strip()}
    for name, model in [
        ("physics", RigidBodyRegressor(robot=robot, friction=True)),
        (
            "semi default",
            SemiParametricRegressor(RigidBodyRegressor(robot=robot, friction=True)),
        ),
    ]:
        t0 = time.perf_counter()
        model.fit(Xtr, ytr)
        fit_s = time.perf_counter() - t0
        e = np.mean((model.predict(Xte) - yte) ** 2, 0) / np.var(yte, 0)
        out[name] = dict(
            mean=float(e.mean()),
            per_joint=[round(float(v), 4) for v in e],
            fit_s=round(fit_s, 1),
            gate=None if not hasattr(model, "gate_") else model.gate_.round(4).tolist(),
        )
        print(name, out[name], flush=True)
    Path(args.out).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
