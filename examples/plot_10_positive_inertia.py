"""
A positive-definite inertia matrix, and the learned arm simulated
==================================================================

A 4-joint Panda learned from 1000 torques with 5 % noise, sampled within
+-45 deg of zero (``estimation="bayesian"``). Left: the smallest eigenvalue of
the learned inertia matrix ``M(q)`` along a sweep of joint 3 over the whole
circle, without the constraint (``positive_inertia="off"``) and with it (the
Bayesian default, ``"enforce"``), against Pinocchio's. Unconstrained, ``M`` is
not positive definite over part of the circle: forward dynamics and energies
are meaningless there. Right: the arm released from rest near the edge of the
training region and left to fall for 0.3 s under gravity (it leaves the
region: joint 1 falls 1.2 rad), simulated by Pinocchio and by the constrained
learned model (``simulate``, RK4 at 1 kHz); the printed errors compare both
learned models. Outside its data a learned model drifts either way: what the
constraint guarantees is that the rollout is defined (``M`` invertible, kinetic
energy positive) wherever it goes.
"""

import warnings

import matplotlib.pyplot as plt
import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

robot = load_robot("panda", n_joints=4)
X, y = make_inverse_dynamics(robot, 1000, q_range=np.pi / 4, noise=0.05, random_state=0)
params = dict(structure="lagrangian", estimation="bayesian")
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    free = KBMInverseDynamics(positive_inertia="off", **params).fit(X, y)
model = KBMInverseDynamics(**params).fit(X, y)  # positive_inertia="auto": enforced
print(model.inertia_certificate_)

sweep = np.linspace(-np.pi, np.pi, 721)
Q = np.tile([0.0, 0.6, -0.4, 0.0], (len(sweep), 1))
Q[:, 3] = sweep


def lam_min(M):
    return np.linalg.eigvalsh(M)[:, 0]


# the unforced fall, from rest at the edge of the training region
q0, qd0 = np.array([0.3, 0.7, -0.7, 0.7]), np.zeros(4)
dt, steps = 1e-3, 300
t, Q_kbm, _ = model.simulate(q0, qd0, None, dt=dt, steps=steps)
q, qd, Q_true = q0.copy(), qd0.copy(), [q0.copy()]


def true_accel(q, qd):
    b = robot.inverse_dynamics(np.r_[q, qd, np.zeros(4)][None])[0]
    return np.linalg.solve(robot.inertia_matrix(q[None])[0], -b)


for _ in range(steps):  # the same RK4 on Pinocchio's dynamics
    a1 = true_accel(q, qd)
    a2 = true_accel(q + 0.5 * dt * qd, qd + 0.5 * dt * a1)
    a3 = true_accel(q + 0.5 * dt * (qd + 0.5 * dt * a1), qd + 0.5 * dt * a2)
    a4 = true_accel(q + dt * (qd + 0.5 * dt * a2), qd + dt * a3)
    q = q + dt * qd + dt**2 / 6 * (a1 + a2 + a3)
    qd = qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    Q_true.append(q.copy())
Q_true = np.array(Q_true)
print(f"travel of the true arm in 0.3 s: {np.abs(Q_true[-1] - q0).round(2)} rad")
print(
    f"enforced model, error after 0.3 s: {np.abs(Q_kbm[-1] - Q_true[-1]).round(2)} rad"
)
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    try:
        _, Q_free, _ = free.simulate(q0, qd0, None, dt=dt, steps=steps)
        print(f"unconstrained, error: {np.abs(Q_free[-1] - Q_true[-1]).round(2)} rad")
    except ValueError as exc:  # the rollout diverged: M singular on the way
        print(f"unconstrained model: the rollout fails ({exc})")

fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8))
ax.plot(sweep, lam_min(robot.inertia_matrix(Q)), "k", label="Pinocchio")
ax.plot(sweep, lam_min(free.inertia_matrix(Q)), label="learned, unconstrained")
ax.plot(sweep, lam_min(model.inertia_matrix(Q)), "--", label="learned, enforced")
ax.axhline(0, color="grey", lw=0.5)
ax.axvspan(-np.pi / 4, np.pi / 4, color="grey", alpha=0.15, label="training range")
ax.set_xlabel("joint 3 angle [rad]")
ax.set_ylabel("smallest eigenvalue of M [kg m^2]")
ax.legend(fontsize=8)
for j in range(4):
    bx.plot(t, Q_true[:, j], "k", lw=1)
    bx.plot(t, Q_kbm[:, j], "--", label=f"joint {j}")
bx.set_xlabel("time [s]")
bx.set_ylabel("angle [rad] (solid: Pinocchio)")
bx.legend(fontsize=8)
fig.tight_layout()
plt.show()
