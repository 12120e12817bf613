"""Which basis and gamma to use on noisy data, measured for every mode.

4-joint arms (PUMA 560, UR5, Panda), 5 % noise, 2000 samples on +-45 deg,
noise-free tests on +-45 deg and on the 16x region. Ridge (GCV alpha) in the
Fourier basis and in the Bezier basis with gamma 0.5 (the default),
cos 45 deg and 0.9; the Bayesian and sparse modes, which work in Fourier
coordinates whatever the basis (checked here: Bezier gamma 0.707 gives the
same numbers). Prints nMSE (mean over joints).

Run: ``python benchmarks/bench_gamma_noise.py``.
"""

import os
import warnings

import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions

CONFIGS = {
    "ridge fourier": dict(basis="fourier", alpha="auto"),
    "ridge bezier g=0.5": dict(gamma=0.5, alpha="auto"),
    "ridge bezier g=0.707": dict(gamma=np.cos(np.pi / 4), alpha="auto"),
    "ridge bezier g=0.9": dict(gamma=0.9, alpha="auto"),
    "bayesian fourier": dict(basis="fourier", estimation="bayesian"),
    "bayesian bezier g=0.707": dict(gamma=np.cos(np.pi / 4), estimation="bayesian"),
    "sparse fourier": dict(basis="fourier", estimation="sparse"),
}


def nmse(pred, y):
    return float(np.mean(np.mean((pred - y) ** 2, axis=0) / np.var(y, axis=0)))


def main():
    print(f"uptime: {os.popen('uptime').read().strip()}")
    train, test = paper_regions(4)
    print(
        f"{'robot':>8} {'structure':>10} {'config':>24} {'nMSE int':>9} {'nMSE ext':>9}"
    )
    for name in ("puma560", "ur5", "panda"):
        robot = load_robot(name, n_joints=4)
        X, y = make_inverse_dynamics(
            robot, 2000, q_range=train, noise=0.05, random_state=0
        )
        Xi, yi = make_inverse_dynamics(robot, 2000, q_range=train, random_state=1)
        Xe, ye = make_inverse_dynamics(robot, 2000, q_range=test, random_state=2)
        for structure in ("paper", "lagrangian"):
            for label, kw in CONFIGS.items():
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    m = KBMInverseDynamics(structure=structure, **kw).fit(X, y)
                print(
                    f"{name:>8} {structure:>10} {label:>24} "
                    f"{nmse(m.predict(Xi), yi):9.2e} {nmse(m.predict(Xe), ye):9.2e}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
