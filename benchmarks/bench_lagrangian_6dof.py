"""The full 6-joint PUMA 560 with the Lagrangian structure (23,189 parameters).

Goal (issue 5): exact from at most 5,000 noise-free samples, fit in at most
15 minutes and 12 GiB on a 2-core machine. Prints samples, parameters, test
error, fit seconds and peak resident memory.

Run: ``python benchmarks/bench_lagrangian_6dof.py [n_samples]``.
"""

import resource
import sys
import time

import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics


def peak_rss_gib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def main(n_samples=5000):
    robot = load_robot("puma560")
    X, y = make_inverse_dynamics(robot, n_samples, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=1)
    rss0 = peak_rss_gib()
    model = KBMInverseDynamics(structure="lagrangian", basis="fourier", solver="normal")
    t0 = time.perf_counter()
    model.fit(X, y)
    fit_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    pred = model.predict(Xt)
    pred_s = time.perf_counter() - t0
    err = np.abs(pred - yt).max()
    rel = err / np.abs(yt).max()
    M_err = np.abs(
        model.inertia_matrix(Xt[:100, :6]) - robot.inertia_matrix(Xt[:100, :6])
    ).max()
    print(f"samples               {n_samples}")
    print(f"parameters            {model.n_params_}")
    print(f"max torque error N m  {err:.3e}")
    print(f"relative error        {rel:.3e}")
    print(f"max inertia error     {M_err:.3e}")
    print(f"fit seconds           {fit_s:.1f}")
    print(f"predict s per sample  {pred_s / len(Xt):.2e}")
    print(f"peak RSS GiB          {peak_rss_gib():.2f} (before fit {rss0:.2f})")
    return dict(
        n_samples=n_samples,
        n_params=model.n_params_,
        max_error=err,
        relative_error=rel,
        fit_seconds=fit_s,
        peak_rss_gib=peak_rss_gib(),
    )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5000)
