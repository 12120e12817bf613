"""``serial_chain_columns=True`` against the full Lagrangian layout at 5 % noise.

The same samples for both (the paper's set-up: training on +-45 deg, 5 %
noise, noise-free tests of 1000 samples on +-45 deg and +-90 deg), the
Bayesian mode in the Fourier basis, the positive-definite projection off so
that the two fits differ only by their columns. Rows: arm, joints, samples,
test nMSE of both in both regions, fit times. Written to
``benchmarks/results/serial_chain.json``. The 7-joint rows come from
``bench_seven_joints.py --methods kbm-chain``.

    python benchmarks/bench_serial_chain.py
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

ARMS = (("puma560", 4), ("ur5", 4), ("panda", 4), ("puma560", 5), ("ur5", 5))


def main(argv=None):
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import (
        add_paper_noise,
        load_robot,
        make_inverse_dynamics,
        paper_regions,
    )

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="300,1000")
    ap.add_argument("--noise", type=float, default=0.05)
    ap.add_argument("--out", default="benchmarks/results/serial_chain.json")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    rows = []
    for name, n in ARMS:
        robot = load_robot(name, n_joints=n)
        train, test = paper_regions(n)
        tests = [
            make_inverse_dynamics(robot, 1000, q_range=r, random_state=5 + k)
            for k, r in enumerate((train, test))
        ]
        for m in (int(s) for s in args.sizes.split(",")):
            X, y0 = make_inverse_dynamics(robot, m, q_range=train, random_state=1)
            y = add_paper_noise(y0, args.noise, np.random.default_rng(2))
            row = dict(robot=name, n_joints=n, n_train=m, noise=args.noise)
            for chain in (False, True):
                model = KBMInverseDynamics(
                    structure="lagrangian",
                    basis="fourier",
                    estimation="bayesian",
                    serial_chain_columns=chain,
                    positive_inertia="off",
                )
                t0 = time.perf_counter()
                model.fit(X, y)
                fit_s = time.perf_counter() - t0
                nmse = [
                    float(
                        np.mean(
                            np.mean((model.predict(Xt) - yt) ** 2, 0) / np.var(yt, 0)
                        )
                    )
                    for Xt, yt in tests
                ]
                row["chain" if chain else "full"] = dict(
                    n_params=int(model.n_params_),
                    fit_s=round(fit_s, 2),
                    nmse_interpolation=nmse[0],
                    nmse_extrapolation=nmse[1],
                )
            row["uptime"] = os.popen("uptime").read().strip()
            rows.append(row)
            f, c = row["full"], row["chain"]
            print(
                f"{name} {n} joints, {m}: full ({f['n_params']}) "
                f"{f['nmse_interpolation']:.3e} / {f['nmse_extrapolation']:.3e} "
                f"in {f['fit_s']} s; chain ({c['n_params']}) "
                f"{c['nmse_interpolation']:.3e} / {c['nmse_extrapolation']:.3e} "
                f"in {c['fit_s']} s",
                flush=True,
            )
            Path(args.out).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
