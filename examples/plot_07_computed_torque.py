"""
Computed-torque tracking with the learned model
===============================================

Pinocchio's forward dynamics (ABA) simulates the 4-joint PUMA 560 (with its
motor inertias, ``armature=True``) following a smooth trajectory. A PD controller alone lags behind; with the learned inverse
dynamics as feed-forward, ``u = KBM(q_d, qd_d, qdd_d) + Kp e + Kd e_dot``
(paper, Sec. III.A.4), the tracking error drops by orders of magnitude.
"""

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

robot = load_robot("puma560", n_joints=4, armature=True)
X, y = make_inverse_dynamics(robot, 300, random_state=0)
model = KBMInverseDynamics(structure="lagrangian").fit(X, y)

dt, T = 1e-3, 4.0
t = np.arange(0, T, dt)
w = 2 * np.pi / T
amp = np.array([0.8, 0.5, 0.6, 1.0])
q_d = amp * np.sin(w * t)[:, None]
qd_d = amp * w * np.cos(w * t)[:, None]
qdd_d = -amp * w**2 * np.sin(w * t)[:, None]
Kp, Kd = 100.0, 20.0
ff_all = model.predict(np.hstack([q_d, qd_d, qdd_d]))  # feed-forward, vectorised


def simulate(feedforward):
    q, v = q_d[0].copy(), qd_d[0].copy()
    err = np.empty(len(t))
    for k in range(len(t)):
        e, ed = q_d[k] - q, qd_d[k] - v
        u = Kp * e + Kd * ed + (ff_all[k] if feedforward else 0.0)
        a = pin.aba(robot.model, robot.data, q, v, u)
        v = v + dt * a
        q = q + dt * v
        err[k] = np.linalg.norm(e)
    return err


pd_only, with_ff = simulate(False), simulate(True)
print(
    f"max tracking error: PD {pd_only.max():.3e} rad, PD + KBM {with_ff.max():.3e} rad"
)
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.semilogy(t, pd_only + 1e-12, label="PD only")
ax.semilogy(t, with_ff + 1e-12, label="PD + learned feed-forward")
ax.set_xlabel("time [s]")
ax.set_ylabel("|q_d - q| [rad]")
ax.legend()
fig.tight_layout()
plt.show()
