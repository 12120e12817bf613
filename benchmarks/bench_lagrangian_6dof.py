"""The full 6-joint PUMA 560 with the Lagrangian structure (23,189 parameters).

Goals: exact (relative error < 1e-9) from at most 5,000 noise-free samples
over the whole joint circle, fit in at most 15 minutes and 12 GiB on a 2-core
machine, in the package's default configuration (Bezier basis, gamma 0.5) as
well as in the Fourier basis. Prints samples, parameters, test error, fit
seconds and peak resident memory.

Run: ``python benchmarks/bench_lagrangian_6dof.py [n_samples] [--basis default|fourier]
[--serial-chain]`` (``--serial-chain``: the Fourier basis with the 9,947
columns of a serial chain, ``serial_chain_columns=True``).
"""

import argparse
import resource
import time

import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics


def peak_rss_gib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def main(n_samples=5000, basis="default", serial_chain=False):
    robot = load_robot("puma560")
    X, y = make_inverse_dynamics(robot, n_samples, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=1)
    rss0 = peak_rss_gib()
    if serial_chain:
        model = KBMInverseDynamics(
            structure="lagrangian", basis="fourier", serial_chain_columns=True
        )
    elif basis == "default":
        model = KBMInverseDynamics(structure="lagrangian")
    else:
        model = KBMInverseDynamics(structure="lagrangian", basis=basis, solver="normal")
    t0 = time.perf_counter()
    model.fit(X, y)
    fit_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    pred = model.predict(Xt)
    pred_s = time.perf_counter() - t0
    err = np.abs(pred - yt).max()
    rel = err / np.abs(yt).max()
    nmse = float(np.mean(np.mean((pred - yt) ** 2, axis=0) / np.var(yt, axis=0)))
    M_err = np.abs(
        model.inertia_matrix(Xt[:100, :6]) - robot.inertia_matrix(Xt[:100, :6])
    ).max()
    print(f"configuration         {model.get_params()['basis']} basis ({basis})")
    print(f"samples               {n_samples}")
    print(f"parameters            {model.n_params_}")
    print(f"max torque error N m  {err:.3e}")
    print(f"relative error        {rel:.3e}")
    print(f"test nMSE             {nmse:.3e}  (goal <= 1e-14)")
    print(f"max inertia error     {M_err:.3e}")
    print(f"fit seconds           {fit_s:.1f}")
    print(f"predict s per sample  {pred_s / len(Xt):.2e}")
    print(f"peak RSS GiB          {peak_rss_gib():.2f} (before fit {rss0:.2f})")
    return dict(
        n_samples=n_samples,
        n_params=model.n_params_,
        max_error=err,
        relative_error=rel,
        nmse=nmse,
        fit_seconds=fit_s,
        peak_rss_gib=peak_rss_gib(),
    )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("n_samples", type=int, nargs="?", default=5000)
    ap.add_argument(
        "--basis", default="default", choices=["default", "fourier", "bezier"]
    )
    ap.add_argument("--serial-chain", action="store_true")
    args = ap.parse_args()
    main(args.n_samples, args.basis, args.serial_chain)
