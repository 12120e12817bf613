"""The paper's experiments (Sec. IV) and the comparison with the baselines."""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field

import numpy as np

from ._methods import METHODS, make_method, nmse, timed_fit_predict

__all__ = ["Config", "run_suite"]


@dataclass
class Config:
    """Sizes of the suite. ``Config.quick()`` runs in minutes, ``Config.full()``
    reproduces the paper's sample counts."""

    sizes: tuple = (200, 500, 1000, 2000, 4000)
    noise_levels: tuple = (0.01, 0.03, 0.05)
    fig3_n_train: int = 2000
    table_n_train: int = 1000
    gpr_max: int = 500
    lwpr_max: int = 1000
    n_test: int = 500
    mus: tuple = (0.1, 0.3, 0.6, 1.0)
    speed_repeats: int = 5
    quick: bool = True
    methods: tuple = METHODS
    seed: int = 0
    extra: dict = field(default_factory=dict)

    @classmethod
    def quick_config(cls):
        return cls()

    @classmethod
    def full_config(cls):
        return cls(
            sizes=(250, 500, 1000, 1831, 2500, 3662, 5493, 8000),
            noise_levels=(0.01, 0.02, 0.03, 0.04, 0.05),
            fig3_n_train=5493,
            table_n_train=2000,
            gpr_max=700,
            lwpr_max=4000,
            n_test=1000,
            speed_repeats=20,
            quick=False,
        )

    @classmethod
    def tiny_config(cls):
        """Seconds: for the end-to-end test of the command line."""
        return cls(
            sizes=(60, 120),
            noise_levels=(0.05,),
            fig3_n_train=120,
            table_n_train=120,
            gpr_max=60,
            lwpr_max=60,
            n_test=50,
            mus=(0.5,),
            speed_repeats=2,
        )


def _limit(method, n, cfg):
    if method == "gpr":
        return n <= cfg.gpr_max
    if method == "lwpr":
        return n <= cfg.lwpr_max
    return True


def _row(experiment, method, n_train, noise, region, res, fit_s, **extra):
    return dict(
        experiment=experiment,
        method=method,
        n_train=int(n_train),
        noise=float(noise),
        region=region,
        nmse=res["nmse"],
        rmse_per_joint=res["rmse_per_joint"],
        fit_seconds=float(fit_s),
        predict_seconds_per_sample=res["predict_seconds_per_sample"],
        **extra,
    )


def _region_tests(robot, cfg, seed):
    """The training range and noise-free test sets on the paper's interpolation
    and extrapolation regions (seeds ``seed`` and ``seed + 1``)."""
    from sklearn_kbm.datasets import make_inverse_dynamics, paper_regions

    train, test = paper_regions(robot.n_joints)
    tests = {
        region: make_inverse_dynamics(
            robot, cfg.n_test, q_range=r, random_state=seed + k
        )
        for k, (region, r) in enumerate(
            (("interpolation", train), ("extrapolation", test))
        )
    }
    return train, tests


def fig2_learning_curves(robot, cfg, progress):
    """Test error vs training samples at 5 % noise (full joint circle)."""
    from sklearn_kbm.datasets import make_inverse_dynamics

    rows = []
    Xt, yt = make_inverse_dynamics(robot, cfg.n_test, random_state=cfg.seed + 1)
    _, y0 = make_inverse_dynamics(robot, max(cfg.sizes), random_state=cfg.seed)
    for n in cfg.sizes:
        X, y = make_inverse_dynamics(
            robot, n, noise=0.05, random_state=cfg.seed + 10 + n
        )
        for method in cfg.methods:
            if not _limit(method, n, cfg):
                continue
            progress.set_description(f"fig2 {method} n={n}")
            model = make_method(method, robot, noise=0.05, quick=cfg.quick)
            fit_s, res = timed_fit_predict(model, X, y, {"i": (Xt, yt)})
            rows.append(_row("fig2", method, n, 0.05, "interpolation", res["i"], fit_s))
            progress.update()
    # the mean sensor noise, the dashed line of Fig. 2
    sigma = 0.05 * (y0.max(0) - y0.min(0))
    return rows, {"noise_std_per_joint": sigma.tolist()}


def fig3_noise(robot, cfg, progress):
    """Error vs noise level, interpolation and extrapolation (16x region)."""
    from sklearn_kbm.datasets import make_inverse_dynamics

    rows = []
    train, tests = _region_tests(robot, cfg, cfg.seed + 2)
    for noise in cfg.noise_levels:
        for method in cfg.methods:
            n = cfg.fig3_n_train
            if method == "gpr":
                n = min(n, cfg.gpr_max)
            if method == "lwpr":
                n = min(n, cfg.lwpr_max)
            X, y = make_inverse_dynamics(
                robot, n, q_range=train, noise=noise, random_state=cfg.seed + 20
            )
            progress.set_description(f"fig3 {method} noise={noise}")
            model = make_method(method, robot, noise=noise, quick=cfg.quick)
            fit_s, res = timed_fit_predict(model, X, y, tests)
            for region, r in res.items():
                rows.append(_row("fig3", method, n, noise, region, r, fit_s))
            progress.update()
    return rows, {}


def fig5_adaptation(robot, cfg, progress):
    """Sec. IV.B: a batch model without the tool adapts on the figure-eight with
    the 2.5 kg tool; 42 samples alternately train/test; three passes."""
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import figure_eight, load_robot, make_inverse_dynamics

    tool = load_robot(
        robot.name, n_joints=robot.n_joints, payload=dict(mass=2.5, com=[0.2, 0.0, 0.0])
    )
    try:
        _, Xf, yf = figure_eight(tool)
    except (RuntimeError, ValueError) as exc:  # eq. (10) is placed for the PUMA 560
        progress.update(2 * len(cfg.mus) + 1)
        return [], {"skipped": f"figure-eight not traceable by {robot.name}: {exc}"}
    Xtr, ytr, Xte, yte = Xf[::2], yf[::2], Xf[1::2], yf[1::2]
    rows = []
    settings = [("kbm-paper", "nlms", mu) for mu in cfg.mus]
    settings += [("kbm-lagrangian", "nlms", mu) for mu in cfg.mus]
    settings += [("kbm-lagrangian", "rls", None)]
    base = {}
    n = robot.n_joints
    p_paper = n * (n + 3) // 2 * 5 ** (n - 1) + 3**n
    for structure in ("paper", "lagrangian"):
        # noise-free batch models: 1.3 x the paper's minimum, 400 for the Lagrangian
        m = int(1.3 * p_paper) if structure == "paper" else 400
        X, y = make_inverse_dynamics(robot, m, random_state=cfg.seed + 30)
        base[structure] = KBMInverseDynamics(structure=structure, basis="fourier").fit(
            X, y
        )
    for method, rule, mu in settings:
        structure = method.split("-")[1]
        model = copy.deepcopy(
            base[structure]
        )  # every setting starts from the same model
        model.set_params(incremental=rule, learning_rate=mu or 0.5, rls_init=10.0)
        curve = [nmse(model.predict(Xte), yte)]
        t0 = time.perf_counter()
        for _ in range(3):
            for i in range(len(Xtr)):
                model.partial_fit(Xtr[i : i + 1], ytr[i : i + 1])
                curve.append(nmse(model.predict(Xte), yte))
        dt = time.perf_counter() - t0
        res = dict(
            nmse=curve[-1],
            rmse_per_joint=np.sqrt(
                np.mean((model.predict(Xte) - yte) ** 2, axis=0)
            ).tolist(),
            predict_seconds_per_sample=float("nan"),
        )
        rows.append(
            _row(
                "fig5",
                method,
                len(Xtr),
                0.0,
                "interpolation",
                res,
                dt,
                rule=rule,
                learning_rate=mu,
                curve=curve,
            )
        )
        progress.update()
    return rows, {}


def comparison_table(robot, cfg, progress, fig2_rows):
    """Equal samples, noise-free and 5 % noise, interpolation and extrapolation;
    and the samples each method needs to reach a target error (from Fig. 2)."""
    from sklearn_kbm.datasets import make_inverse_dynamics

    rows = []
    train, tests = _region_tests(robot, cfg, cfg.seed + 4)
    n = cfg.table_n_train
    for noise in (0.0, 0.05):
        X, y = make_inverse_dynamics(
            robot, n, q_range=train, noise=noise, random_state=cfg.seed + 40
        )
        for method in cfg.methods:
            m = (
                n
                if _limit(method, n, cfg)
                else (cfg.gpr_max if method == "gpr" else cfg.lwpr_max)
            )
            progress.set_description(f"table {method} noise={noise}")
            model = make_method(method, robot, noise=noise, quick=cfg.quick)
            fit_s, res = timed_fit_predict(model, X[:m], y[:m], tests)
            for region, r in res.items():
                rows.append(_row("table", method, m, noise, region, r, fit_s))
            progress.update()
    target = 0.01
    need = {}
    for method in cfg.methods:
        ok = sorted(
            r["n_train"]
            for r in fig2_rows
            if r["method"] == method and r["nmse"] <= target
        )
        need[method] = ok[0] if ok else None
    return rows, {"target_nmse": target, "samples_to_target": need}


def speed(robot, cfg, progress):
    """Throughput and latency, each as a ratio to a reference measured here."""
    import pinocchio as pin

    from sklearn_kbm import InverseDynamicsFeatures, KBMInverseDynamics
    from sklearn_kbm.baselines import make_gpr
    from sklearn_kbm.datasets import make_inverse_dynamics

    def best(fn, k, *args):
        ts = []
        for _ in range(k):
            t0 = time.perf_counter()
            fn(*args)
            ts.append(time.perf_counter() - t0)
        return min(ts)

    n = robot.n_joints
    X, y = make_inverse_dynamics(robot, 2000, random_state=cfg.seed + 50)
    f = InverseDynamicsFeatures().fit(X)
    B = f.transform(X)
    t_tr = best(lambda: f.transform(X), cfg.speed_repeats)
    t_copy = best(lambda: B.copy(), cfg.speed_repeats)
    out = {
        "transform_samples_per_second": len(X) / t_tr,
        "transform_vs_memcpy": t_tr / t_copy,
    }
    q = robot.config(X[0, :n])
    v, a = X[0, n : 2 * n], X[0, 2 * n :]
    t_rnea = best(lambda: pin.rnea(robot.model, robot.data, q, v, a), 200)
    gpr_n = min(cfg.gpr_max, 500)
    t_gpr = best(
        lambda: make_gpr(3 * n, n_restarts_optimizer=0).fit(X[:gpr_n], y[:gpr_n]), 1
    )
    out["rnea_seconds"] = t_rnea
    out["gpr_fit_seconds"] = t_gpr
    out["gpr_fit_n"] = gpr_n
    for structure in ("paper", "lagrangian"):
        model = KBMInverseDynamics(structure=structure)
        m = 2000 if structure == "paper" else 400
        t_fit = best(model.fit, 1, X[:m], y[:m])
        t_pred = best(model.predict, 50, X[:1])
        t_nlms = best(model.partial_fit, 1, X[:200], y[:200]) / 200
        out[structure] = dict(
            n_train=m,
            fit_seconds=t_fit,
            fit_vs_gpr_fit=t_fit / t_gpr,
            predict_one_seconds=t_pred,
            predict_one_vs_rnea=t_pred / t_rnea,
            nlms_updates_per_second=1.0 / t_nlms,
            nlms_update_vs_rnea=t_nlms / t_rnea,
        )
        progress.update()
    return [], out


def run_suite(robot, cfg: Config, *, progress=None):
    """Run every experiment; returns ``{"rows": [...], "meta": {...}}``."""
    from contextlib import nullcontext

    if progress is None:
        from tqdm.auto import tqdm

        n_fits = (
            sum(len(cfg.methods) for _ in cfg.sizes)
            + len(cfg.noise_levels) * len(cfg.methods)
            + 2 * len(cfg.mus)
            + 1
            + 2 * len(cfg.methods)
            + 2
        )
        progress = tqdm(total=n_fits, unit="fit")
    rows, meta = (
        [],
        {"robot": robot.name, "n_joints": robot.n_joints, "quick": cfg.quick},
    )
    t_start = time.perf_counter()
    with nullcontext():
        r2, m2 = fig2_learning_curves(robot, cfg, progress)
        rows += r2
        meta["fig2"] = m2
        r3, _ = fig3_noise(robot, cfg, progress)
        rows += r3
        r5, m5 = fig5_adaptation(robot, cfg, progress)
        rows += r5
        meta["fig5"] = m5
        rt, mt = comparison_table(robot, cfg, progress, r2)
        rows += rt
        meta["table"] = mt
        _, ms = speed(robot, cfg, progress)
        meta["speed"] = ms
    progress.close()
    meta["total_seconds"] = time.perf_counter() - t_start
    return {"rows": rows, "meta": meta}
