"""
PUMA 560 inverse dynamics: KBM estimation modes against GPR
===========================================================

The 4-joint PUMA 560 (the paper's robot) with 5 % torque noise, trained on
+-45 deg and tested on +-90 deg (extrapolation to a 16x larger region). The
Lagrangian structure with ridge (GCV alpha), with the Bayesian mode (one prior
precision per block, joint set and harmonic order, set by the evidence) and
with the sparse mode (matching pursuit, BIC), against a Gaussian process per
joint (its own ARD length scales and noise level) at equal sample counts.

The score is nMSE per joint (MSE over the variance of that joint's test
torques), and the figure shows the worst joint: joint 4's torques are about
0.01 N m next to 30 N m on joint 2, and ridge, which shrinks all shared
parameters alike, fails on exactly that joint.
"""

import time
import warnings

import matplotlib.pyplot as plt
import numpy as np
from sklearn.exceptions import ConvergenceWarning

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.baselines import make_gpr
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions

robot = load_robot("puma560", n_joints=4)
train, test = paper_regions(4)
Xt, yt = make_inverse_dynamics(robot, 500, q_range=test, random_state=1)
sizes = [100, 200, 300]
methods = {
    "KBM ridge (GCV)": dict(basis="fourier", alpha="auto"),
    "KBM Bayesian": dict(estimation="bayesian"),
    "KBM sparse": dict(estimation="sparse"),
}
results = {}
for m in sizes:
    X, y = make_inverse_dynamics(robot, m, q_range=train, noise=0.05, random_state=m)
    models = {
        name: KBMInverseDynamics(structure="lagrangian", **kw)
        for name, kw in methods.items()
    }
    models["GPR per joint"] = make_gpr(
        12, per_output=True, n_restarts_optimizer=0, random_state=0
    )
    for name, model in models.items():
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            # GPR's optimiser reports length scales at their bound (irrelevant
            # inputs); ridge warns that 100 samples do not determine 666
            # parameters: both expected here
            warnings.simplefilter("ignore", ConvergenceWarning)
            warnings.simplefilter("ignore", UserWarning)
            model.fit(X, y)
        fit_s = time.perf_counter() - t0
        per_joint = np.mean((model.predict(Xt) - yt) ** 2, 0) / np.var(yt, 0)
        results.setdefault(name, []).append(per_joint.max())
        print(
            f"{name:>16} m={m:4d}  nMSE per joint "
            + " ".join(f"{v:.1e}" for v in per_joint)
            + f"  (worst: joint {per_joint.argmax() + 1})  fit {fit_s:.2f} s"
        )

fig, ax = plt.subplots(figsize=(6, 3.8))
for name, v in results.items():
    ax.loglog(sizes, v, "o-", label=name)
ax.set_xticks(sizes, [str(s) for s in sizes])
ax.set_xlabel("training samples (5 % noise, +-45 deg)")
ax.set_ylabel("worst joint's nMSE on +-90 deg")
ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8)
fig.tight_layout()
plt.show()
