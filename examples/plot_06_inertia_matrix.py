"""
The learned inertia matrix against Pinocchio's
==============================================

The Lagrangian structure learns ``M(q)`` as a symmetric matrix of KBM
functions. Along a joint sweep, each learned entry lies on Pinocchio's CRBA.
"""

import matplotlib.pyplot as plt
import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

robot = load_robot("puma560", n_joints=4)
X, y = make_inverse_dynamics(robot, 200, random_state=0)
model = KBMInverseDynamics(structure="lagrangian").fit(X, y)

sweep = np.linspace(-np.pi, np.pi, 100)
Q = np.zeros((100, 4))
Q[:, 1] = 0.3
Q[:, 2] = sweep
M_kbm, M_pin = model.inertia_matrix(Q), robot.inertia_matrix(Q)
print("max |M_kbm - M_pinocchio|:", np.abs(M_kbm - M_pin).max())
fig, ax = plt.subplots(figsize=(6, 3.5))
for i, j in ((0, 0), (1, 1), (0, 1), (1, 2)):
    ax.plot(sweep, M_pin[:, i, j], color="gray", lw=4, alpha=0.4)
    ax.plot(sweep, M_kbm[:, i, j], label=f"M[{i},{j}]")
ax.set_xlabel("joint 3 angle [rad] (joint 2 at 0.3 rad)")
ax.set_ylabel("kg m^2")
ax.set_title("learned (lines) on Pinocchio's CRBA (grey)")
ax.legend()
fig.tight_layout()
plt.show()
