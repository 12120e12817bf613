"""
Online adaptation to a payload
==============================

The paper's Sec. IV.B: a model learned without a tool; the robot then carries
2.5 kg at 20 cm along the last link's x axis and traces the figure-eight.
Every second sample trains (three passes), the others test. NLMS and RLS.
"""

import copy

import matplotlib.pyplot as plt
import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import figure_eight, load_robot, make_inverse_dynamics

robot = load_robot("puma560", n_joints=4)
tool = load_robot("puma560", n_joints=4, payload=dict(mass=2.5, com=[0.2, 0, 0]))
X, y = make_inverse_dynamics(robot, 400, random_state=0)
base = KBMInverseDynamics(structure="lagrangian").fit(X, y)
_, Xf, yf = figure_eight(tool)
Xtr, ytr, Xte, yte = Xf[::2], yf[::2], Xf[1::2], yf[1::2]

fig, ax = plt.subplots(figsize=(6, 3.5))
for label, params in (
    ("NLMS mu=0.3", dict(incremental="nlms", learning_rate=0.3)),
    ("NLMS mu=1.0", dict(incremental="nlms", learning_rate=1.0)),
    ("RLS", dict(incremental="rls", rls_init=10.0)),
):
    model = copy.deepcopy(base).set_params(**params)
    curve = [np.sqrt(np.mean((model.predict(Xte) - yte) ** 2))]
    for _ in range(3):
        for i in range(len(Xtr)):
            model.partial_fit(Xtr[i : i + 1], ytr[i : i + 1])
            curve.append(np.sqrt(np.mean((model.predict(Xte) - yte) ** 2)))
    ax.semilogy(curve, label=label)
    print(f"{label}: test RMSE {curve[0]:.3f} -> {curve[-1]:.4f} N m")
ax.set_xlabel("training samples seen")
ax.set_ylabel("test RMSE [N m]")
ax.legend()
fig.tight_layout()
plt.show()
