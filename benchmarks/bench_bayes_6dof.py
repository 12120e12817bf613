"""The 6-joint PUMA 560 on noisy data: the Bayesian mode against tuned ridge.

Lagrangian structure (23,189 parameters), 5 % noise, training on +-45 deg,
tests on +-45 deg and on the 16x region. The Bayesian mode (on the candidates
of the sparse path, as it does beyond 6,000 columns) is timed with its peak
memory; ridge gets its best alpha out of a grid, chosen on a held-out noisy
validation set (one accumulation of the normal equations, one Cholesky
factorisation per alpha).

Goal (issue 11): fit <= 20 min, <= 12 GiB on 2 cores; nMSE printed against
the held-out ridge.

Run: ``python benchmarks/bench_bayes_6dof.py [n_samples] [--bayes-only]``
(default 10,000 samples).
"""

import os
import resource
import sys
import time

import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions
from sklearn_kbm.distributed import begin_fit, fit_from_statistics, sample_statistics


def peak_rss_gib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def nmse(pred, y):
    return float(np.mean(np.mean((pred - y) ** 2, axis=0) / np.var(y, axis=0)))


def main(n_samples=10_000, ridge=True):
    print(f"uptime: {os.popen('uptime').read().strip()}")
    robot = load_robot("puma560")
    train, test = paper_regions(6)
    X, y = make_inverse_dynamics(
        robot, n_samples, q_range=train, noise=0.05, random_state=0
    )
    Xv, yv = make_inverse_dynamics(
        robot, 2000, q_range=train, noise=0.05, random_state=3
    )
    Xi, yi = make_inverse_dynamics(robot, 2000, q_range=train, random_state=1)
    Xe, ye = make_inverse_dynamics(robot, 2000, q_range=test, random_state=2)
    sigma = 0.05 * (y.max(axis=0) - y.min(axis=0))

    bayes = KBMInverseDynamics(structure="lagrangian", estimation="bayesian")
    t0 = time.perf_counter()
    bayes.fit(X, y)
    fit_s = time.perf_counter() - t0
    peak = peak_rss_gib()
    pe = bayes.predict(Xe)
    print(f"samples {n_samples}, parameters {bayes.n_params_}")
    print(
        f"bayesian: fit {fit_s:.0f} s, peak RSS {peak:.2f} GiB, "
        f"candidates {len(bayes._posterior[0].active)}, iterations {bayes.n_iter_}"
    )
    print(
        f"bayesian: nMSE interp {nmse(bayes.predict(Xi), yi):.2e}, "
        f"extrap {nmse(pe, ye):.2e}, extrap RMSE/sigma "
        f"{np.round(np.sqrt(np.mean((pe - ye) ** 2, axis=0)) / sigma, 2).tolist()}",
        flush=True,
    )
    del bayes
    if not ridge:
        return

    # ridge, alpha on a held-out set: the same weighted Fourier design
    ridge = KBMInverseDynamics(
        structure="lagrangian", basis="fourier", solver="normal", alpha=1.0
    )
    Xr, Yr, plan = begin_fit(ridge, X, y, solver="normal")
    t0 = time.perf_counter()
    stats = sample_statistics(plan, Xr, Yr, validate=False)
    acc_s = time.perf_counter() - t0
    ne = stats.normal
    A0 = ne.A.copy()
    scale = float(np.max(np.diag(A0)))
    best = None
    for rel in (1e-12, 1e-10, 1e-8, 1e-6, 1e-4):
        ne.A[...] = A0
        t0 = time.perf_counter()
        ridge.set_params(alpha=rel * scale)  # the solve reads the new alpha
        fit_from_statistics(stats)
        val = nmse(ridge.predict(Xv), yv)
        print(
            f"ridge alpha {rel:.0e} x max diag: validation nMSE {val:.3e} "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
        if best is None or val < best[0]:
            best = (val, rel, ridge.coef_.copy())
    ridge.coef_, ridge.alpha_ = best[2], best[1] * scale
    pe = ridge.predict(Xe)
    print(
        f"ridge (held-out alpha {best[1]:.0e} x max diag, accumulation {acc_s:.0f} s): "
        f"nMSE interp {nmse(ridge.predict(Xi), yi):.2e}, extrap {nmse(pe, ye):.2e}, "
        f"extrap RMSE/sigma "
        f"{np.round(np.sqrt(np.mean((pe - ye) ** 2, axis=0)) / sigma, 2).tolist()}"
    )
    print(f"peak RSS GiB {peak_rss_gib():.2f}")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    main(int(args[0]) if args else 10_000, ridge="--bayes-only" not in sys.argv)
