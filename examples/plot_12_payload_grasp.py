"""
The arm picks something up: detection, payload estimate and adaptation
======================================================================

A 4-joint Panda learned by :class:`~sklearn_kbm.KBMChainDynamics` from 1000
torques with 2 % noise, no kinematics given. Then it follows a sum-of-sines
trajectory at 1 kHz and grasps a 1.5 kg load 1.5 s in (centre of mass 5 cm
off the last axis). Three tools watch the torques:

* :class:`~sklearn_kbm.ResidualChangeDetector` on the residuals of the model
  that does not adapt (one false alarm per hour asked) flags the grasp;
* ``fit_payload(refine=False)`` on the samples since the change's start
  estimates the load (mass and centre of mass, with standard deviations)
  every 100 ms; at the end ``fit_payload`` refines the arm with the load;
* the evaluator of ``adaptive_predictor`` (recursive least squares with
  forgetting, one step per sample) follows the new dynamics.

Left: the torque error of the model that does not adapt and of the adapting
one (RMSE over the joints, 20 ms windows), and the detection. Right: the
payload's mass estimate converging to the truth.
"""

import matplotlib.pyplot as plt
import numpy as np

from sklearn_kbm import KBMChainDynamics, ResidualChangeDetector
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

rng = np.random.default_rng(0)
bare = load_robot("panda", n_joints=4)
load = dict(mass=1.5, com=[0.05, 0.0, 0.08])
loaded = load_robot("panda", n_joints=4, payload=load)
X, y0 = make_inverse_dynamics(bare, 1000, random_state=0)
sigma = 0.02 * (y0.max(0) - y0.min(0))  # one torque sensor for all data
model = KBMChainDynamics(random_state=0).fit(X, y0 + rng.normal(size=y0.shape) * sigma)

# the trajectory: sums of sines at 1 kHz, the grasp at 1.5 s
n, rate, grasp = 4, 1000, 1500
t = np.arange(4000) / rate
amp, w = np.array([0.8, 0.5, 0.6, 0.7]), 2 * np.pi * np.array([0.3, 0.45, 0.25, 0.4])
q = amp * np.sin(np.outer(t, w))
qd = amp * w * np.cos(np.outer(t, w))
qdd = -amp * w**2 * np.sin(np.outer(t, w))
Xs = np.hstack([q, qd, qdd])
truth = np.vstack(
    [bare.inverse_dynamics(Xs[:grasp]), loaded.inverse_dynamics(Xs[grasp:])]
)
measured = truth + rng.normal(size=truth.shape) * sigma

fixed = model.fast_predictor()
adaptive = model.adaptive_predictor(forgetting_factor=0.995)
# a small drift finds the grasp sooner (0.12 s here, 0.92 s with the
# default 1.0), at more false alarms on long unloaded motion
detector = ResidualChangeDetector(model.noise_std_, drift_sd=0.25)
err_fixed, err_adapt = np.zeros_like(truth), np.zeros_like(truth)
start, masses = None, []
for k, x in enumerate(Xs):
    qk, qdk, qddk = x[:n], x[n : 2 * n], x[2 * n :]
    err_fixed[k] = fixed(qk, qdk, qddk) - truth[k]
    err_adapt[k] = adaptive(qk, qdk, qddk) - truth[k]
    adaptive.rls_step(qk, qdk, qddk, measured[k])
    if detector.update(measured[k] - fixed(qk, qdk, qddk)) and start is None:
        start, flagged = detector.change_start, k
    if start is not None and (k - start) % 100 == 99:
        # the quick estimate (the load alone) every 100 ms
        p = model.fit_payload(
            Xs[start : k + 1], measured[start : k + 1], refine=False
        ).payload_
        masses.append((t[k], p["mass"], p["mass_std"]))
print(
    f"grasp at {t[grasp]:.3f} s; flagged at {t[flagged]:.3f} s, start {t[start]:.3f} s"
)
# at the end, the load and the arm refined together (the default)
final = model.fit_payload(Xs[start:], measured[start:]).payload_
radial = np.hypot(*final["com"][:2])
print(
    f"payload: {final['mass']:.3f} +- {final['mass_std']:.3f} kg (true {load['mass']}), "
    f"centre {100 * radial:.1f} cm from the last axis (true 5.0), arm refined: "
    f"{final['refined']}"
)


def windows(e, width=20):
    return np.sqrt((e**2).mean(1)).reshape(-1, width).mean(1)


fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
tw = t[::20]
ax1.plot(tw, windows(err_fixed), label="model that does not adapt")
ax1.plot(tw, windows(err_adapt), label="adaptive_predictor (RLS, 0.995)")
ax1.axvline(t[grasp], color="k", ls=":", label="grasp")
ax1.axvline(t[flagged], color="C3", ls="--", label="detected")
ax1.set(xlabel="time (s)", ylabel="torque RMSE (N m)", yscale="log")
ax1.legend(fontsize=8)
tm, m, s = np.array(masses).T
ax2.errorbar(tm, m, yerr=2 * s, fmt="o-", ms=3, label="fit_payload since the change")
ax2.axhline(load["mass"], color="k", ls=":", label="true mass")
ax2.set(xlabel="time (s)", ylabel="payload mass (kg)")
ax2.legend(fontsize=8)
fig.tight_layout()
plt.show()
