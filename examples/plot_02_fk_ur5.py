"""
Forward kinematics of a UR5
===========================

Fit the position of the UR5's tool frame (4 joints, ``3**4 = 81`` unknowns per
coordinate) from 100 random configurations and plot the error on 1000 test
configurations: exact to rounding.
"""

import matplotlib.pyplot as plt
import numpy as np

from sklearn_kbm import KBMForwardKinematics
from sklearn_kbm.datasets import load_robot, make_forward_kinematics

robot = load_robot("ur5", n_joints=4)
Q, P = make_forward_kinematics(robot, 100, random_state=0)
Qt, Pt = make_forward_kinematics(robot, 1000, random_state=1)
model = KBMForwardKinematics().fit(Q, P)
err = np.linalg.norm(model.predict(Qt) - Pt, axis=1)
print(f"max position error: {err.max():.2e} m")

# the same model from too few samples, and a noisy one, for contrast
few = KBMForwardKinematics().set_params(alpha=1e-6).fit(Q[:60], P[:60])
noisy = KBMForwardKinematics(alpha="auto").fit(
    *make_forward_kinematics(robot, 400, noise=0.01, random_state=2)
)
fig, ax = plt.subplots(figsize=(6, 3.5))
for m, label in (
    (model, "100 samples"),
    (few, "60 samples (< 81)"),
    (noisy, "400 samples, 1 % noise"),
):
    e = np.linalg.norm(m.predict(Qt) - Pt, axis=1)
    ax.hist(np.log10(e + 1e-18), bins=40, alpha=0.6, label=label)
ax.set_xlabel("log10 position error [m]")
ax.legend()
fig.tight_layout()
plt.show()
