"""Throughput and latency, each as a ratio to a reference measured in the same run."""

from __future__ import annotations

import time
import warnings

__all__ = ["speed"]


def _best(fn, k, *args):
    ts = []
    for _ in range(k):
        t0 = time.perf_counter()
        fn(*args)
        ts.append(time.perf_counter() - t0)
    return min(ts)


def speed(robot, cfg, progress):
    """Feature transform vs a copy of its output, one-sample predict and the
    fast evaluator vs Pinocchio's RNEA, batch fit vs a per-joint GPR fit on
    500 samples (each time the best of several calls)."""
    import pinocchio as pin

    from sklearn_kbm import InverseDynamicsFeatures, KBMInverseDynamics
    from sklearn_kbm.baselines import make_gpr
    from sklearn_kbm.datasets import make_inverse_dynamics

    n = robot.n_joints
    X, y = make_inverse_dynamics(robot, 2000, random_state=cfg.seed + 50)
    f = InverseDynamicsFeatures().fit(X)
    B = f.transform(X)
    t_tr = _best(lambda: f.transform(X), cfg.speed_repeats)
    t_copy = _best(lambda: B.copy(), cfg.speed_repeats)
    out = {
        "transform_samples_per_second": len(X) / t_tr,
        "transform_vs_copy": t_tr / t_copy,
    }
    q = robot.config(X[0, :n])
    v, a = X[0, n : 2 * n], X[0, 2 * n :]
    out["rnea_seconds"] = _best(lambda: pin.rnea(robot.model, robot.data, q, v, a), 200)
    gpr_n = min(cfg.caps.get("gpr", 500), 500)
    gpr = make_gpr(3 * n, n_restarts_optimizer=0, per_output=True, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out["gpr_fit_seconds"] = _best(gpr.fit, 1, X[:gpr_n], y[:gpr_n])
    out["gpr_fit_n"] = gpr_n
    for structure, m in {"paper": 2000, "lagrangian": 400}.items():
        model = KBMInverseDynamics(structure=structure, basis="fourier")
        t_fit = _best(model.fit, 1, X[:m], y[:m])
        t_pred = _best(model.predict, 50, X[:1])
        ev = model.fast_predictor()
        x = X[0]
        t_fast = _best(ev, 1000, x[:n], x[n : 2 * n], x[2 * n :])
        t_nlms = _best(model.partial_fit, 1, X[:200], y[:200]) / 200
        out[structure] = dict(
            n_train=m,
            fit_seconds=t_fit,
            fit_vs_gpr_fit=t_fit / out["gpr_fit_seconds"],
            predict_one_seconds=t_pred,
            predict_one_vs_rnea=t_pred / out["rnea_seconds"],
            fast_one_seconds=t_fast,
            fast_one_vs_rnea=t_fast / out["rnea_seconds"],
            nlms_updates_per_second=1.0 / t_nlms,
            nlms_update_vs_rnea=t_nlms / out["rnea_seconds"],
        )
        progress.update()
    return [], out
