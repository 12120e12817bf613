"""
A learned model inside a 1 kHz control loop
===========================================

The 4-joint PUMA 560 simulated at 1 kHz (Pinocchio's ABA as the plant) tracks
smooth joint references with PD feedback plus a feed-forward torque. The
learned model, fitted on noisy data (5 %), is evaluated *inside* the loop at
every step through :meth:`~sklearn_kbm.KBMInverseDynamics.fast_predictor`. At
t = 3 s a 2.5 kg tool is attached 20 cm along the last link (the wrist's
inertia grows 60-fold); the model then adapts online from the measured
torques, by NLMS on the evaluator's coefficients or by RLS on the Lagrangian
parameters (:meth:`~sklearn_kbm.KBMInverseDynamics.adaptive_predictor`),
started from the Bayesian fit's posterior covariance.
The true-model controller (Pinocchio's RNEA of the current plant) is the
reference.
"""

import matplotlib.pyplot as plt
import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions
from sklearn_kbm.experiments import closed_loop

robot = load_robot("puma560", n_joints=4)
tool = load_robot("puma560", n_joints=4, payload=dict(mass=2.5, com=[0.2, 0, 0]))
train, _ = paper_regions(4)
X, y = make_inverse_dynamics(
    robot, 1000, q_range=train, qd_range=1.5, qdd_range=3.0, noise=0.05, random_state=0
)
model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian").fit(X, y)

runs = {
    "PD only": closed_loop(robot, tool, bandwidth=30),
    "PD + learned": closed_loop(robot, tool, model.fast_predictor(), bandwidth=30),
    "PD + learned, NLMS": closed_loop(
        robot,
        tool,
        model.fast_predictor(),
        adapt="nlms",
        learning_rate=1.0,
        bandwidth=30,
    ),
    # RLS from the Bayesian fit's posterior covariance (inflated 100x), the
    # parameters drifting (a Kalman filter's random walk) to follow the tool
    "PD + learned, RLS": closed_loop(
        robot,
        tool,
        model.adaptive_predictor(rls_init="posterior", drift=0.05),
        adapt="rls",
        bandwidth=30,
    ),
    "PD + true model": closed_loop(robot, tool, true_model=True, bandwidth=30),
}

fig, ax = plt.subplots(figsize=(7, 4))
for label, r in runs.items():
    t, e = r["t"], r["error"]
    # tracking error norm, smoothed over 50 ms windows
    norm = np.sqrt(np.convolve(np.sum(e**2, axis=1), np.ones(50) / 50, mode="same"))
    ax.semilogy(t, norm, label=label)
    before = np.sqrt(np.mean(e[(t > 1) & (t < 3)] ** 2))
    after = np.sqrt(np.mean(e[t > 5] ** 2))
    print(
        f"{label:<20} RMS error 1-3 s {before:.1e} rad, 5-6 s {after:.1e} rad; "
        f"controller work per step {1e6 * r['work_median_s']:.0f} us (median)"
    )
ax.axvline(3.0, color="gray", ls="--", lw=0.8)
ax.text(3.05, 0.5, "tool attached", transform=ax.get_xaxis_transform(), fontsize=8)
ax.set_xlabel("time [s]")
ax.set_ylabel("tracking error |q_ref - q| [rad]")
ax.set_title("PUMA 560 at 1 kHz: feed-forward from the learned model")
ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
fig.tight_layout()
plt.show()
