"""Noisy inverse dynamics: every KBM estimation mode against GPR and the oracle.

The 4-joint PUMA 560, 5 % noise (the paper's model: sigma = 0.05 x range of
each torque), training on +-45 deg, noise-free tests on +-45 deg
(interpolation) and +-90 deg (extrapolation, a 16x larger region). GPR is given
its best configuration: one GPR per joint (its own ARD length scales and noise
level), restarts of the optimiser, the same samples as KBM. Reports nMSE (mean
over joints), the worst joint's RMSE / sigma, the coverage of 95 % intervals on
noisy test torques (interpolation, every joint) and fit times.

Run: ``python benchmarks/bench_noisy.py [--sizes 250 500 1000 2000] [--out FILE]``.
"""

import argparse
import json
import os
import time
import warnings

import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.baselines import RigidBodyRegressor, make_gpr
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions

KBM = {
    f"kbm-{s}-{mode}": dict(
        structure=s,
        basis="fourier",
        **({"alpha": "auto"} if mode == "ridge" else {}),
        estimation=mode,
    )
    for s in ("paper", "lagrangian")
    for mode in ("ridge", "bayesian", "sparse")
}


def make(name, robot, restarts):
    if name in KBM:
        return KBMInverseDynamics(**KBM[name])
    if name == "gpr":
        return make_gpr(
            3 * robot.n_joints,
            per_output=True,
            n_restarts_optimizer=restarts,
            random_state=0,
        )
    return RigidBodyRegressor(robot=robot)


def _write(path, rows, keep_old):
    """Write ``rows``; with ``keep_old`` keep the file's other (method, m) rows."""
    if keep_old and os.path.exists(path):
        with open(path) as fh:
            old = json.load(fh)
        new = {(r["method"], r["n_train"]) for r in rows}
        rows = [r for r in old["rows"] if (r["method"], r["n_train"]) not in new] + rows
        meta = old.get("meta", {})
    else:
        meta = {}
    meta["last_uptime"] = os.popen("uptime").read().strip()
    with open(path, "w") as fh:
        json.dump(dict(rows=rows, meta=meta), fh, indent=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 2000])
    ap.add_argument("--gpr-restarts", type=int, default=2)
    ap.add_argument(
        "--gpr-max", type=int, default=2000, help="largest GPR training set"
    )
    ap.add_argument("--out", default="benchmarks/results/noisy.json")
    ap.add_argument(
        "--methods",
        nargs="+",
        default=None,
        help="run only these methods; rows of the others are kept from --out",
    )
    args = ap.parse_args()
    print(f"uptime: {os.popen('uptime').read().strip()}")
    robot = load_robot("puma560", n_joints=4)
    train, test = paper_regions(4)
    rng = np.random.default_rng(7)
    Xi, yi = make_inverse_dynamics(robot, 2000, q_range=train, random_state=101)
    Xe, ye = make_inverse_dynamics(robot, 2000, q_range=test, random_state=102)
    rows = []
    header = (
        f"{'method':>22} {'m':>5} {'nMSE int':>9} {'nMSE ext':>9} "
        f"{'worst RMSE/s ext':>16} {'cov95 int (min-max)':>20} {'fit s':>7}"
    )
    print(header)
    for m in args.sizes:
        X, y = make_inverse_dynamics(
            robot, m, q_range=train, noise=0.05, random_state=m
        )
        # the noise model's sigma: 5 % of the range of the noise-free training
        # torques (the same seed draws the same X first); the range of the
        # noisy ones is 4-13 % wider and would add more noise to the test
        # torques than the training torques have
        _, y_clean = make_inverse_dynamics(robot, m, q_range=train, random_state=m)
        sigma = 0.05 * (y_clean.max(axis=0) - y_clean.min(axis=0))
        yi_noisy = yi + rng.normal(size=yi.shape) * sigma
        names = [*KBM, "gpr", "rigid-body"]
        for name in names if args.methods is None else args.methods:
            if name == "gpr" and m > args.gpr_max:
                continue
            model = make(name, robot, args.gpr_restarts)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                t0 = time.perf_counter()
                model.fit(X, y)
                fit_s = time.perf_counter() - t0
            has_std = name == "gpr" or "bayesian" in name
            res = dict(method=name, n_train=m, fit_seconds=fit_s, warnings=len(caught))
            for key, (Xt, yt) in dict(interp=(Xi, yi), extrap=(Xe, ye)).items():
                if has_std:
                    pred, std = model.predict(Xt, return_std=True)
                else:
                    pred = model.predict(Xt)
                mse = np.mean((pred - yt) ** 2, axis=0)
                res[f"nmse_{key}"] = float(np.mean(mse / np.var(yt, axis=0)))
                res[f"rmse_over_sigma_{key}"] = (np.sqrt(mse) / sigma).tolist()
                if has_std:
                    noisy = yi_noisy if key == "interp" else None
                    if noisy is not None:
                        std_tot = std
                        cov = np.mean(np.abs(noisy - pred) <= 1.96 * std_tot, axis=0)
                        res["coverage95_interp"] = cov.tolist()
                    res[f"mean_std_{key}"] = np.mean(std, axis=0).tolist()
            rows.append(res)
            cov = res.get("coverage95_interp")
            cov_s = f"{min(cov):.3f}-{max(cov):.3f}" if cov else "-"
            print(
                f"{name:>22} {m:>5} {res['nmse_interp']:9.2e} {res['nmse_extrap']:9.2e} "
                f"{max(res['rmse_over_sigma_extrap']):16.2f} {cov_s:>20} {fit_s:7.1f}",
                flush=True,
            )
            if args.methods is not None:
                _write(args.out, rows, keep_old=True)
    _write(args.out, rows, keep_old=args.methods is not None)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
