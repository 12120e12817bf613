"""Seven-joint arms (Panda, xArm7 of example-robot-data): KBM against GPR per joint.

Simulated as in ``kbm-bench``, around the centre of each joint's range:
training on +-45 deg per joint, tests on +-45 deg (interpolation) and on
+-90 deg (extrapolation), 1000 noise-free test samples each; 5 % noise as in
the paper (sigma = 5 % of each joint's torque range). Methods:

- ``kbm``: ``KBMInverseDynamics(structure="lagrangian", estimation="bayesian",
  basis="fourier")``, the two-stage sample-space fit of 134,022 parameters;
- ``kbm-chain``: the same with ``serial_chain_columns=True``, 49,374 parameters (the
  columns a serial chain's inertia matrix can have);
- ``gpr``: one ARD GPR per joint (the project's ``make_gpr``, one optimiser
  restart), at the same samples, up to ``--gpr-cap`` samples (its fit time
  grows as n^3; the cap is marked in the table);
- ``kbm-factored``: :class:`~sklearn_kbm.KBMChainDynamics`, the chain kept as
  a product of joint factors (26 geometric and 70 inertial parameters at 7
  joints, plus armature), fitted by variable projection from random starts;
- ``rigid-body``: identification with the robot's kinematics (the oracle).

Every fit runs in its own process, so that its peak memory is its own. Each
row reports fit time, peak RSS, test nMSE (mean over joints of MSE / variance
of the noise-free test torques), per-joint nMSE, the worst joint's RMSE over
the noise sigma, and the coverage of the 95 % intervals on noisy test torques.
Results are appended to ``--out`` (JSON) after every fit.

Run: ``python benchmarks/bench_seven_joints.py --robots panda,xarm7
--sizes 1000,2000 --noise 0.05 --methods kbm,gpr``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import time
from pathlib import Path

import numpy as np


def regions(robot):
    from sklearn_kbm.experiments import seven_regions

    return seven_regions(robot)


def _run(name, method, n, noise, seed, save, rounds, group_share, queue):
    import warnings

    from sklearn_kbm.experiments import wide_fit_settings

    warnings.simplefilter("ignore")
    spent = {}
    # rounds, group_share: None is the package's default
    settings = wide_fit_settings(
        rounds=rounds, group_share=group_share, stage_seconds=spent
    )
    wide = settings.__enter__()  # for the whole of this (child) process
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import add_paper_noise, load_robot, make_inverse_dynamics
    from sklearn_kbm.experiments import make_method

    robot = load_robot(name)
    train, test = regions(robot)
    X, y0 = make_inverse_dynamics(robot, n, q_range=train, random_state=seed + n)
    sigma = noise * (y0.max(0) - y0.min(0))
    rng = np.random.default_rng(seed + n + 1)
    y = add_paper_noise(y0, noise, rng) if noise else y0
    if method in ("kbm", "kbm-chain"):
        model = KBMInverseDynamics(
            structure="lagrangian",
            estimation="bayesian",
            basis="fourier",
            serial_chain_columns=method == "kbm-chain",
        )
    else:
        model = make_method(method, robot, noise=noise)
    t0 = time.perf_counter()
    model.fit(X, y)
    fit_s = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    if save:
        import pickle

        Path(save).mkdir(parents=True, exist_ok=True)
        with open(Path(save) / f"{name}_{method}_{n}_{noise:g}.pkl", "wb") as f:
            pickle.dump(model, f)
    row = dict(
        robot=name,
        method=method,
        n_train=n,
        noise=noise,
        fit_s=round(fit_s, 1),
        peak_gib=round(peak, 2),
        uptime=os.popen("uptime").read().strip(),
    )
    if method in ("kbm", "kbm-chain"):
        row["n_params"] = int(model.n_params_)
        row["candidates"] = int(model._posterior[0].active.size)
        row["n_iter"] = int(model.n_iter_)
        row["rounds"] = wide["rounds"]
        row["group_share"] = wide["group_share"]
        row["screening_s"] = round(spent.get("screen", 0.0), 1)
        row["posterior_s"] = round(spent.get("posterior", 0.0), 1)
    if method == "kbm-factored":
        costs = model.start_costs_
        row["starts_run"] = int(costs.size)
        row["starts_within_1pct_of_best"] = int((costs <= 1.01 * costs.min()).sum())
        row["best_start_cost"] = float(costs.min())
        row["cost"] = float(model.cost_)
    for k, (region, r) in enumerate(
        (("interpolation", train), ("extrapolation", test))
    ):
        Xt, yt = make_inverse_dynamics(
            robot, 1000, q_range=r, random_state=seed + 7 + k
        )
        t0 = time.perf_counter()
        std = None
        if method in ("kbm", "kbm-chain", "gpr", "kbm-factored"):
            p, std = model.predict(Xt, return_std=True)
        else:
            p = model.predict(Xt)
        pred_s = time.perf_counter() - t0
        per = np.mean((p - yt) ** 2, 0) / np.var(yt, 0)
        res = dict(
            nmse=float(per.mean()),
            nmse_per_joint=per.tolist(),
            predict_s=round(pred_s, 1),
        )
        if noise:
            rmse = np.sqrt(np.mean((p - yt) ** 2, 0))
            res["worst_rmse_over_sigma"] = float(np.max(rmse / sigma))
            if std is not None:
                yn = add_paper_noise(yt, noise, np.random.default_rng(seed + 11 + k))
                cov = np.mean(np.abs(yn - p) <= 1.959964 * std, axis=0)
                res["coverage_per_joint"] = cov.round(3).tolist()
        row[region] = res
    queue.put(row)


def run_one(*args):
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_run, args=(*args, queue))
    proc.start()
    row = queue.get()
    proc.join()
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="panda,xarm7")
    ap.add_argument("--sizes", default="1000,2000")
    ap.add_argument("--noise", type=float, default=0.05)
    ap.add_argument("--methods", default="kbm,gpr")
    ap.add_argument("--gpr-cap", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="benchmarks/results/seven_joints.json")
    ap.add_argument("--save-models", default="", help="pickle each fitted model here")
    ap.add_argument(
        "--rounds",
        type=int,
        default=None,
        help="screening rounds of the KBM fit (default: the package's, WIDE_ROUNDS)",
    )
    ap.add_argument(
        "--group-share",
        type=float,
        default=None,
        help="fraction of each round's candidates taken as whole groups "
        "(default: the package's, WIDE_GROUP_SHARE)",
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    rows = json.loads(out.read_text()) if out.exists() else []
    for name in args.robots.split(","):
        for n in (int(s) for s in args.sizes.split(",")):
            for method in args.methods.split(","):
                if method == "gpr" and n > args.gpr_cap:
                    continue
                print(f"uptime: {os.popen('uptime').read().strip()}", flush=True)
                print(f"{name} {method} n={n} noise={args.noise} ...", flush=True)
                row = run_one(
                    name,
                    method,
                    n,
                    args.noise,
                    args.seed,
                    args.save_models,
                    args.rounds,
                    args.group_share,
                )
                rows.append(row)
                out.write_text(json.dumps(rows, indent=1))
                e, i = row["extrapolation"], row["interpolation"]
                print(
                    f"  fit {row['fit_s']} s, peak {row['peak_gib']} GiB; nMSE "
                    f"interp {i['nmse']:.3g}, extrap {e['nmse']:.3g}; worst joint "
                    f"RMSE/sigma extrap {e.get('worst_rmse_over_sigma', float('nan')):.3g}; "
                    f"coverage interp {i.get('coverage_per_joint')}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
