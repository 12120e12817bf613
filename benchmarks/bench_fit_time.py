"""Fit time at 2000 samples, every KBM mode, against a per-joint GPR fit at 700.

The goal of the noisy-data work: the best KBM modes fit 2000 samples no slower
than GPR fits 700 (one ARD GPR per joint, one optimiser restart), measured in
the same run on the same data (PUMA 560, 4 joints, 5 % noise, +-45 deg).

Run: ``python benchmarks/bench_fit_time.py``.
"""

import os
import time
import warnings

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.baselines import make_gpr
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions


def timed(model, X, y):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        model.fit(X, y)
        return time.perf_counter() - t0


def main():
    print(f"uptime: {os.popen('uptime').read().strip()}")
    robot = load_robot("puma560", n_joints=4)
    train, _ = paper_regions(4)
    X, y = make_inverse_dynamics(robot, 2000, q_range=train, noise=0.05, random_state=0)
    t_gpr = timed(
        make_gpr(12, per_output=True, n_restarts_optimizer=1, random_state=0),
        X[:700],
        y[:700],
    )
    print(f"{'gpr (per joint, 1 restart)':<28} n=700   fit {t_gpr:8.1f} s")
    for structure in ("paper", "lagrangian"):
        for mode in ("ridge", "bayesian", "sparse"):
            kw = {"alpha": "auto"} if mode == "ridge" else {}
            m = KBMInverseDynamics(
                structure=structure, basis="fourier", estimation=mode, **kw
            )
            t = timed(m, X, y)
            print(
                f"{f'kbm-{structure}-{mode}':<28} n=2000  fit {t:8.1f} s  = {t / t_gpr:6.3f} x GPR(700)"
            )
    print(f"uptime: {os.popen('uptime').read().strip()}")


if __name__ == "__main__":
    main()
