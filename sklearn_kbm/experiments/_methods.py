"""The compared methods, each configured as its authors would use it."""

from __future__ import annotations

import time

import numpy as np

__all__ = ["METHODS", "make_method", "nmse", "timed_fit_predict"]

METHODS = ("kbm-paper", "kbm-lagrangian", "gpr", "lwpr", "rigid-body")


def make_method(name, robot, *, noise, quick=False, random_state=0, lwpr_init_d=0.1):
    """An unfitted estimator for ``name``.

    KBM models use the Fourier basis with GCV-chosen ridge on noisy data (the
    setting measured best for noise; plain least squares when noise-free);
    GPR has ARD length scales and learned noise; LWPR uses the reference
    library's defaults except ``init_d`` (wide fields suit 3n-D inputs).
    """
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.baselines import LWPRRegressor, RigidBodyRegressor, make_gpr

    alpha = "auto" if noise > 0 else 0.0
    if name == "kbm-paper":
        return KBMInverseDynamics(structure="paper", basis="fourier", alpha=alpha)
    if name == "kbm-lagrangian":
        return KBMInverseDynamics(structure="lagrangian", basis="fourier", alpha=alpha)
    if name == "gpr":
        return make_gpr(
            3 * robot.n_joints,
            n_restarts_optimizer=0 if quick else 1,
            random_state=random_state,
        )
    if name == "lwpr":
        return LWPRRegressor(
            init_d=lwpr_init_d, n_epochs=2 if quick else 3, random_state=random_state
        )
    if name == "rigid-body":
        return RigidBodyRegressor(robot=robot)
    raise ValueError(f"unknown method {name!r}; expected one of {METHODS}")


def nmse(pred, y):
    """Mean over joints of MSE / variance of the test torques."""
    return float(np.mean(np.mean((pred - y) ** 2, axis=0) / np.var(y, axis=0)))


def timed_fit_predict(model, X, y, tests):
    """Fit, then predict every test set; returns fit seconds and per-test results."""
    t0 = time.perf_counter()
    model.fit(X, y)
    fit_s = time.perf_counter() - t0
    out = {}
    for key, (Xt, yt) in tests.items():
        t0 = time.perf_counter()
        pred = model.predict(Xt)
        dt = (time.perf_counter() - t0) / len(Xt)
        out[key] = dict(
            nmse=nmse(pred, yt),
            rmse_per_joint=np.sqrt(np.mean((pred - yt) ** 2, axis=0)).tolist(),
            predict_seconds_per_sample=dt,
        )
    return fit_s, out
