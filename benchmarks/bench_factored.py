"""The factored chain (KBMChainDynamics): how often the search finds the chain,
what a fit costs, and what predict costs.

For every robot (whole arm, samples over its joint ranges, noise-free):

- the search: ``--starts`` single starts, each from its own seed, on
  ``--n`` samples; counted as found when the start fits to rounding (cost
  below 1e-20 of the targets' energy);
- one default fit (``random_state=0``): time, starts run, test nMSE on 1000
  new samples;
- predict on 10,000 samples without and with ``return_std``: time and the
  peak of Python allocations (tracemalloc);
- one sample: ``predict`` and the model's ``fast_predictor()`` (Newton-Euler
  on floats) against Pinocchio's RNEA, measured in the same run.

Run: ``python benchmarks/bench_factored.py --robots puma560,panda,xarm7,kinova``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import tracemalloc
from pathlib import Path

import numpy as np


def run_robot(name, n_samples, n_starts):
    import pinocchio as pin
    from threadpoolctl import threadpool_limits

    from sklearn_kbm import KBMChainDynamics
    from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    from sklearn_kbm.experiments import chain_problem, chain_start_cost

    robot = load_robot(name)
    n = robot.n_joints
    X, y = make_inverse_dynamics(robot, n_samples, random_state=0)
    problem = chain_problem(X, y, n)
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        costs = [chain_start_cost(problem, seed) for seed in range(n_starts)]
    search_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    model = KBMChainDynamics(random_state=0).fit(X, y)
    fit_s = time.perf_counter() - t0
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=1)
    per = np.mean((model.predict(Xt) - yt) ** 2, 0) / np.var(yt, 0)
    Xb, _ = make_inverse_dynamics(robot, 10_000, random_state=2)
    timings = {}
    for std in (False, True):
        tracemalloc.start()
        t0 = time.perf_counter()
        model.predict(Xb, return_std=std)
        timings["with_std" if std else "plain"] = dict(
            seconds=round(time.perf_counter() - t0, 3),
            peak_mib=round(tracemalloc.get_traced_memory()[1] / 2**20, 1),
        )
        tracemalloc.stop()
    x = Xt[:1]
    reps = 2000
    t0 = time.perf_counter()
    for _ in range(reps):
        model.predict(x)
    one_s = (time.perf_counter() - t0) / reps
    q, qd, qdd = (np.ascontiguousarray(x[0, k * n : (k + 1) * n]) for k in range(3))
    fast = model.fast_predictor()
    t0 = time.perf_counter()
    for _ in range(reps * 5):
        fast(q, qd, qdd)
    fast_s = (time.perf_counter() - t0) / (reps * 5)
    cfg = robot.config(q)
    t0 = time.perf_counter()
    for _ in range(reps * 10):
        pin.rnea(robot.model, robot.data, cfg, qd, qdd)
    rnea_s = (time.perf_counter() - t0) / (reps * 10)
    costs = np.array(costs)
    return dict(
        robot=name,
        n_joints=n,
        n_samples=n_samples,
        starts=int(n_starts),
        starts_found=int((costs < 1e-20).sum()),
        search_s=round(search_s, 1),
        fit_s=round(fit_s, 1),
        fit_starts_run=int(model.start_costs_.size),
        test_nmse=float(per.mean()),
        test_nmse_worst_joint=float(per.max()),
        predict_10000=timings,
        one_sample_predict_us=round(one_s * 1e6, 1),
        one_sample_fast_us=round(fast_s * 1e6, 1),
        one_sample_rnea_us=round(rnea_s * 1e6, 2),
        fast_over_rnea=round(fast_s / rnea_s, 1),
        uptime=os.popen("uptime").read().strip(),
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="puma560,panda,xarm7,kinova")
    ap.add_argument("--n", type=int, default=150)
    ap.add_argument("--starts", type=int, default=12)
    ap.add_argument("--out", default="benchmarks/results/factored.json")
    args = ap.parse_args(argv)
    out = Path(args.out)
    rows = json.loads(out.read_text()) if out.exists() else []
    for name in args.robots.split(","):
        row = run_robot(name, args.n, args.starts)
        print(json.dumps(row), flush=True)
        rows.append(row)
        out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
