"""
From a log to a URDF: the learned arm simulated next to the true one
=====================================================================

A 4-joint Panda learned from 1000 torques with 2 % noise by
:class:`~sklearn_kbm.KBMChainDynamics`, which is given no kinematics: it learns
the joint axes, the link frames and every link's inertial parameters from
the joint data alone. With ``physical=True`` (the default) every link is a
rigid body (mass positive, pseudo-inertia positive definite), so the model
can be written as a URDF. The URDF is read back by Pinocchio and the
exported arm and the true one (example-robot-data's) are driven by the same
PD controller towards a sum-of-sines reference for 3 s (RK4 at 1 kHz,
Pinocchio's ABA for both). Left: the joint angles. Right: the difference
between the two arms and, far below, between the exported URDF and the
estimator's own ``simulate`` (its numpy forward dynamics, over the first
0.5 s): the URDF is the model, to rounding.
"""

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin

from sklearn_kbm import KBMChainDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

robot = load_robot("panda", n_joints=4)
X, y = make_inverse_dynamics(robot, 1000, noise=0.02, random_state=0)
model = KBMChainDynamics(random_state=0).fit(X, y)
print("link masses (kg):", model.link_mass_.round(3))
print(f"cost {model.cost_:.4g} (unconstrained {model.unconstrained_cost_:.4g})")

# the exported URDF, read back; URDF has no rotor inertia: set the armature
arm = pin.buildModelFromXML(model.to_urdf())
arm.armature = model.to_pinocchio().armature
true = robot.model
n, dt, steps = 4, 1e-3, 3000
amp, freq = np.array([0.8, 0.5, 0.6, 0.7]), np.array([0.3, 0.45, 0.25, 0.4])


def reference(t):
    return amp * np.sin(2 * np.pi * freq * t)


def pd(t, q, qd):
    return 60.0 * (reference(t) - q) - 8.0 * qd


def rollout(pin_model):
    data = pin_model.createData()

    def accel(t, q, qd):
        return pin.aba(pin_model, data, q, qd, pd(t, q, qd))

    q, qd, Q = np.zeros(n), np.zeros(n), [np.zeros(n)]
    for k in range(steps):  # classical Runge-Kutta, as simulate does
        t = k * dt
        a1 = accel(t, q, qd)
        q2, v2 = q + dt / 2 * qd, qd + dt / 2 * a1
        a2 = accel(t + dt / 2, q2, v2)
        q3, v3 = q + dt / 2 * v2, qd + dt / 2 * a2
        a3 = accel(t + dt / 2, q3, v3)
        q4, v4 = q + dt * v3, qd + dt * a3
        a4 = accel(t + dt, q4, v4)
        q = q + dt / 6 * (qd + 2 * v2 + 2 * v3 + v4)
        qd = qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        Q.append(q)
    return np.array(Q)


Q_true = rollout(true)
Q_urdf = rollout(arm)
# the estimator's own forward dynamics (numpy, slower): the first 0.5 s
t_model, Q_model, _ = model.simulate(np.zeros(n), np.zeros(n), pd, dt=dt, steps=500)
t = np.arange(steps + 1) * dt
print(
    f"true vs exported URDF, largest angle difference: {np.abs(Q_urdf - Q_true).max():.2e} rad"
)
gap = np.abs(Q_urdf[: t_model.size] - Q_model).max(1)
print(f"URDF vs simulate, largest difference: {gap.max():.2e} rad")

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
for j in range(n):
    ax1.plot(t, Q_true[:, j], color=f"C{j}", label=f"joint {j + 1}")
    ax1.plot(t, Q_urdf[:, j], color=f"C{j}", ls="--")
ax1.set(
    xlabel="time (s)",
    ylabel="angle (rad)",
    title="true (solid), exported URDF (dashed)",
)
ax1.legend(fontsize=8)
ax2.semilogy(t, np.abs(Q_urdf - Q_true).max(1) + 1e-18, label="URDF - true arm")
ax2.semilogy(t_model, gap + 1e-18, label="URDF - simulate (first 0.5 s)")
ax2.set(xlabel="time (s)", ylabel="largest angle difference (rad)")
ax2.legend()
fig.tight_layout()
plt.show()
