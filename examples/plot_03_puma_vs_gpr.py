"""
PUMA 560 inverse dynamics: KBM against GPR
==========================================

The 4-joint PUMA 560 (the paper's robot) with 1 % torque noise: the Lagrangian
structure, the paper's structure (1831 unknowns per joint: under-determined at
these sizes, so ridge-regularised) and a tuned Gaussian process at equal sample
counts. GPR's cost grows as ``m**3``; KBM's fits are linear least
squares.
"""

import time

import matplotlib.pyplot as plt
import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.baselines import make_gpr
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

robot = load_robot("puma560", n_joints=4)
Xt, yt = make_inverse_dynamics(robot, 500, random_state=1)
sizes = [100, 200, 300]
results = {}
for name, make in {
    "kbm-lagrangian": lambda: KBMInverseDynamics(
        structure="lagrangian", basis="fourier", alpha="auto"
    ),
    "kbm-paper": lambda: KBMInverseDynamics(basis="fourier", alpha="auto"),
    "gpr": lambda: make_gpr(12, n_restarts_optimizer=0, random_state=0),
}.items():
    for m in sizes:
        X, y = make_inverse_dynamics(robot, m, noise=0.01, random_state=m)
        t0 = time.perf_counter()
        model = make().fit(X, y)
        fit_s = time.perf_counter() - t0
        nmse = np.mean(np.mean((model.predict(Xt) - yt) ** 2, 0) / np.var(yt, 0))
        results.setdefault(name, []).append(nmse)
        print(f"{name:>15} m={m:4d}  nMSE={nmse:.2e}  fit {fit_s:.2f} s")

fig, ax = plt.subplots(figsize=(5.5, 3.5))
for name, v in results.items():
    ax.loglog(sizes, v, "o-", label=name)
ax.set_xlabel("training samples")
ax.set_ylabel("test nMSE")
ax.legend()
fig.tight_layout()
