"""Deep Lagrangian Networks (``DeLaNRegressor``): sanity check, the 7-joint
table and the measured logs.

Three parts (``--parts``), each row appended to ``--out`` (JSON) after every
fit, so that a stopped run keeps what it measured:

- ``sanity``: a noise-free 2-joint arm (the first two joints of the PUMA 560,
  the DeLaN paper's 2-DoF set-up in spirit: a planar-like two-link arm, no
  noise), 2000 training and 1000 test samples drawn uniformly on
  ``q in +-pi/2, qd in +-1, qdd in +-2``; goal: test torque nMSE <= 1e-3;
- ``table``: Panda and xArm7 of example-robot-data as in
  ``bench_seven_joints.py``: training on +-45 deg around the centre of each
  joint's range, tests on +-45 deg (interpolation) and +-90 deg
  (extrapolation), 1000 noise-free test samples each, 5 % noise on the
  training torques (sigma = 5 % of each joint's torque range); DeLaN tuned
  on the training data only (``tune=True``, its default grid), one row per
  robot, size and seed;
- ``logs``: the measured logs (``--panda``, ``--baxter``, ``--staubli``
  paths; the package ships none), split and filtered as
  ``bench_real_logs.py`` / ``kbm-bench --log`` do (Savitzky-Golay window 21,
  201 on the Stäubli at every 10th sample; the first 70 % of the time
  trains on the Panda and the Stäubli, the 12 training trajectories on the
  Baxter), ``--n`` training rows drawn as ``run_log`` draws them, DeLaN
  tuned with friction.

nMSE: mean over joints of MSE / variance of the test torques (noise-free in
the table). Fit time is wall time of ``fit`` (tuning included); predict time
the median of 20 one-sample ``predict`` calls after a warm-up call (the
first call compiles).

This script imports only public names of ``sklearn_kbm``; the regions are
``sklearn_kbm.experiments.seven_regions``, the logs' splits those of
``bench_real_logs.py`` (imported from beside this script).

Run (one core, low priority)::

    XLA_FLAGS=--xla_force_host_platform_device_count=1 nice -n 10 taskset -c 1 \\
      python benchmarks/bench_delan.py --parts sanity,logs,table \\
      --panda /work/shared/data/real/panda_gaz2019.npz \\
      --baxter /work/shared/data/real/baxter_left_arm.npz \\
      --staubli /work/shared/data/real/staubli_tx40
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from sklearn_kbm.baselines import DeLaNRegressor
from sklearn_kbm.datasets import (
    add_paper_noise,
    load_robot,
    make_inverse_dynamics,
)
from sklearn_kbm.experiments import seven_regions


def _uptime():
    return os.popen("uptime").read().strip()


def _commit():
    return os.popen("git rev-parse --short HEAD 2>/dev/null").read().strip()


def nmse_per_joint(p, y):
    return np.mean((p - y) ** 2, 0) / np.var(y, 0)


def predict_time(model, X):
    """Median wall time of a one-sample ``predict`` after a warm-up call."""
    model.predict(X[:1])
    times = []
    for k in range(20):
        t0 = time.perf_counter()
        model.predict(X[k : k + 1])
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _score(model, X, y):
    per = nmse_per_joint(model.predict(X), y)
    return dict(
        nmse=float(per.mean()),
        nmse_pct=round(100 * float(per.mean()), 4),
        nmse_per_joint=per.round(6).tolist(),
        nmse_per_joint_pct=(100 * per).round(4).tolist(),
        n_test=int(len(y)),
    )


def _tuning(model):
    if not getattr(model, "tune", False):
        return {}
    return dict(
        best_params=model.best_params_,
        best_epoch=int(model.n_iter_),
        candidates=[
            dict(params=r["params"], best_nmse=r["best_nmse"], epoch=r["best_epoch"])
            for r in model.cv_results_
        ],
    )


# --- sanity ---------------------------------------------------------------
def sanity(save, seed=0, max_epochs=2000):
    robot = load_robot("puma560", n_joints=2)
    kw = dict(q_range=np.pi / 2, qd_range=1.0, qdd_range=2.0)
    X, y = make_inverse_dynamics(robot, 2000, random_state=seed, **kw)
    Xt, yt = make_inverse_dynamics(robot, 1000, random_state=seed + 1, **kw)
    model = DeLaNRegressor(
        n_units=64,
        n_layers=2,
        activation="softplus",
        learning_rate=3e-3,
        batch_size=128,
        max_epochs=max_epochs,
        weight_decay=0.0,
        random_state=seed,
    )
    t0 = time.perf_counter()
    model.fit(X, y)
    fit_s = time.perf_counter() - t0
    row = dict(
        part="sanity",
        robot="puma560 (2 joints)",
        n_train=2000,
        noise=0.0,
        params={k: v for k, v in model.get_params().items() if k != "param_grid"},
        fit_s=round(fit_s, 1),
        predict_one_s=predict_time(model, Xt),
        test=_score(model, Xt, yt),
        train_loss_last=float(model.loss_curve_[-1]),
    )
    row["goal_met"] = bool(row["test"]["nmse"] <= 1e-3)
    save(row)
    return row


# --- the 7-joint table ------------------------------------------------------
def table_cell(name, n, seed, save, noise=0.05, max_epochs=500):
    robot, X, y, tests = cell_data(name, n, seed, noise)
    model = DeLaNRegressor(tune=True, max_epochs=max_epochs, random_state=seed)
    t0 = time.perf_counter()
    model.fit(X, y)
    fit_s = time.perf_counter() - t0
    row = dict(
        part="table",
        robot=name,
        n_train=n,
        noise=noise,
        seed=seed,
        max_epochs=max_epochs,
        fit_s=round(fit_s, 1),
        **_tuning(model),
    )
    for region, (Xt, yt) in zip(("interpolation", "extrapolation"), tests):
        row[region] = _score(model, Xt, yt)
    row["predict_one_s"] = predict_time(model, tests[0][0])
    save(row)
    return row


def cell_data(name, n, seed, noise):
    """A table cell's samples, the draws of ``bench_seven_joints.py``: the
    robot, noisy training rows on +-45 deg and the noise-free tests inside
    (+-45 deg) and outside (+-90 deg)."""
    robot = load_robot(name)
    train, test = seven_regions(robot)
    X, y0 = make_inverse_dynamics(robot, n, q_range=train, random_state=seed + n)
    rng = np.random.default_rng(seed + n + 1)
    y = add_paper_noise(y0, noise, rng) if noise else y0
    tests = [
        make_inverse_dynamics(robot, 1000, q_range=r, random_state=seed + 7 + k)
        for k, r in enumerate((train, test))
    ]
    return robot, X, y, tests


# --- the package's models and the other peers, same samples, same run -----
#: LWPR's distance metric candidates (its ``init_d``) at 21 inputs: the
#: paper's 0.1 is tuned for 4 joints; chosen per cell on held-out training rows.
#: Larger values (narrower receptive fields) were tried first (0.3, 1.0): at
#: 21 inputs they grow so many receptive fields that one Panda cell did not
#: finish its tuning in 27 minutes
LWPR_INIT_D = (0.01, 0.03, 0.1)


def _tuned_lwpr(X, y, seed):
    """LWPR with ``init_d`` chosen on the last 20 % of the (shuffled) training
    rows, refitted on all of them: its best configuration on this cell."""
    from sklearn.base import clone

    from sklearn_kbm.baselines import LWPRRegressor

    cut = int(0.8 * len(X))
    base = LWPRRegressor(n_epochs=3, random_state=seed)
    scores = {}
    for d in LWPR_INIT_D:
        m = clone(base).set_params(init_d=d).fit(X[:cut], y[:cut])
        scores[d] = float(nmse_per_joint(m.predict(X[cut:]), y[cut:]).mean())
    best = min(scores, key=scores.get)
    return clone(base).set_params(init_d=best), dict(
        lwpr_init_d=best, lwpr_validation_nmse=scores
    )


def peer_rows(
    name, n, seed, save, noise=0.05, methods=("kbm-factored", "rigid-body", "lwpr")
):
    """The package's factored chain, the rigid-body identification given the
    true URDF (the oracle) and tuned LWPR on the samples of
    :func:`table_cell`, each row with its fit time and one-sample predict
    time measured in this run."""
    from sklearn_kbm.experiments import make_method

    robot, X, y, tests = cell_data(name, n, seed, noise)
    rows = []
    for method in methods:
        extra = {}
        t0 = time.perf_counter()
        if method == "lwpr":
            model, extra = _tuned_lwpr(X, y, seed)
            tune_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            extra["lwpr_tuning_s"] = round(tune_s, 1)
        else:
            model = make_method(method, robot, noise=noise)
        model.fit(X, y)
        fit_s = time.perf_counter() - t0
        row = dict(
            part="table-peer",
            robot=name,
            method=method,
            n_train=n,
            noise=noise,
            seed=seed,
            fit_s=round(fit_s, 1),
            predict_one_s=predict_time(model, tests[0][0]),
            **extra,
        )
        for region, (Xt, yt) in zip(("interpolation", "extrapolation"), tests):
            row[region] = _score(model, Xt, yt)
        save(row)
        rows.append(row)
    return rows


# --- the measured logs (the splits of bench_real_logs.py) -------------------
# the splits of bench_real_logs.py itself (a script beside this one)
def split_panda(path, window=21):
    return _real_logs()._split_panda(path, window)


def split_baxter(path, window=21):
    return _real_logs()._split_baxter(path, window)


def split_staubli(path, window=201, every=10):
    return _real_logs()._split_staubli(path, window, every=every)


def _real_logs():
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_real_logs

    return bench_real_logs


def log_row(arm, data, report, n, seed, save, max_epochs=500, validation="random"):
    Xtr, ytr = data["train"]
    # run_log's draw: sorted random rows of the training part
    pick = np.sort(
        np.random.default_rng(seed).choice(len(Xtr), min(n, len(Xtr)), replace=False)
    )
    model = DeLaNRegressor(
        tune=True,
        friction=True,
        max_epochs=max_epochs,
        validation_split=validation,
        random_state=seed,
    )
    t0 = time.perf_counter()
    model.fit(Xtr[pick], ytr[pick])
    fit_s = time.perf_counter() - t0
    first = next(iter(data["tests"].values()))[0]
    row = dict(
        part="logs",
        arm=arm,
        method="delan",
        n_train=int(pick.size),
        seed=seed,
        friction=True,
        max_epochs=max_epochs,
        validation_split=validation,
        fit_s=round(fit_s, 1),
        predict_one_s=predict_time(model, first),
        filter={k: report[k] for k in ("rate_hz", "window", "polyorder")},
        friction_coef=model.friction_coef_.round(5).tolist(),
        **_tuning(model),
        tests={k: _score(model, X, y) for k, (X, y) in data["tests"].items()},
    )
    save(row)
    return row


def summary(rows) -> str:
    """Markdown tables of the rows: the sanity check, the logs, and the table
    cells (mean and spread over seeds)."""
    lines = []
    for r in (r for r in rows if r["part"] == "sanity"):
        t = r["test"]
        lines.append(
            f"sanity {r['robot']}, {r['n_train']} samples, noise-free: test nMSE "
            f"{t['nmse']:.3g} (per joint {t['nmse_per_joint']}), goal <= 1e-3 "
            f"{'met' if r['goal_met'] else 'NOT met'}; fit {r['fit_s']} s, "
            f"one-sample predict {1e3 * r['predict_one_s']:.2f} ms"
        )
    logs = [r for r in rows if r["part"] == "logs"]
    if logs:
        lines += ["", "| log | n | fit s | predict ms | test set | nMSE | per joint |"]
        lines.append("|---|---|---|---|---|---|---|")
        for r in logs:
            for k, t in r["tests"].items():
                per = ", ".join(f"{v:.3g}" for v in t["nmse_per_joint"])
                lines.append(
                    f"| {r['arm']} | {r['n_train']} | {r['fit_s']} | "
                    f"{1e3 * r['predict_one_s']:.2f} | {k[:28]} | {t['nmse']:.3g} | "
                    f"{per} |"
                )
    cells = {}
    for r in (r for r in rows if r["part"] == "table"):
        cells.setdefault((r["robot"], r["n_train"]), []).append(r)
    if cells:
        lines += [
            "",
            "| robot | n | seeds | fit s | predict ms | interpolation nMSE % "
            "| extrapolation nMSE % | per joint % (interpolation, mean) |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for (robot, n), rs in cells.items():

            def ms(key, rs=rs):
                v = np.array([r[key]["nmse_pct"] for r in rs])
                return f"{v.mean():.3g} +- {v.std():.2g} ({v.min():.3g}-{v.max():.3g})"

            fit = np.array([r["fit_s"] for r in rs])
            pred = 1e3 * np.array([r["predict_one_s"] for r in rs])
            per = np.mean([r["interpolation"]["nmse_per_joint_pct"] for r in rs], 0)
            lines.append(
                f"| {robot} | {n} | {len(rs)} | {fit.mean():.0f} +- {fit.std():.0f} "
                f"| {pred.mean():.2f} | {ms('interpolation')} | "
                f"{ms('extrapolation')} | {', '.join(f'{v:.3g}' for v in per)} |"
            )
    peers = {}
    for r in (r for r in rows if r["part"] == "table-peer"):
        peers.setdefault((r["robot"], r["n_train"], r["method"]), []).append(r)
    if peers:
        lines += [
            "",
            "| robot | n | method | seeds | fit s | predict ms "
            "| interpolation nMSE % | extrapolation nMSE % |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for (robot, n, method), rs in sorted(peers.items()):
            vi = np.array([r["interpolation"]["nmse_pct"] for r in rs])
            ve = np.array([r["extrapolation"]["nmse_pct"] for r in rs])
            fit = np.mean([r["fit_s"] for r in rs])
            pred = 1e3 * np.mean([r["predict_one_s"] for r in rs])
            lines.append(
                f"| {robot} | {n} | {method} | {len(rs)} | {fit:.3g} | {pred:.2f} "
                f"| {vi.mean():.3g} +- {vi.std():.2g} | {ve.mean():.3g} +- "
                f"{ve.std():.2g} |"
            )
        # the fit-time ratio chain / DeLaN where both ran in one process
        # (the same seed, consecutive rows)
        pairs = []
        for k, r in enumerate(rows):
            if r["part"] != "table":
                continue
            for prev in rows[max(0, k - 3) : k]:
                same = (prev.get("robot"), prev.get("n_train"), prev.get("seed")) == (
                    r["robot"],
                    r["n_train"],
                    r["seed"],
                )
                if prev.get("method") == "kbm-factored" and same:
                    pairs.append((r["robot"], r["n_train"], prev["fit_s"] / r["fit_s"]))
        if pairs:
            lines.append("")
            for robot, n, ratio in pairs:
                lines.append(
                    f"same run, {robot} {n}: chain fit / DeLaN fit = {ratio:.3f}"
                )
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="sanity,logs,table")
    ap.add_argument("--robots", default="panda,xarm7")
    ap.add_argument("--sizes", default="1000,2000,5000")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--max-epochs", type=int, default=500)
    ap.add_argument("--sanity-epochs", type=int, default=2000)
    ap.add_argument("--log-epochs", type=int, default=500)
    ap.add_argument(
        "--log-validation",
        choices=("random", "last"),
        default="random",
        help="the tuning's held-out training rows on a log: random or the last",
    )
    ap.add_argument("--panda")
    ap.add_argument("--baxter")
    ap.add_argument("--staubli", help="the folder of the TX40 CSVs")
    ap.add_argument("--n", type=int, default=2000, help="training rows of a log")
    ap.add_argument(
        "--peers",
        default="",
        help="table: also fit these methods on each cell's samples in the same "
        "run (kbm-factored, rigid-body, lwpr)",
    )
    ap.add_argument(
        "--peers-only", action="store_true", help="table: the peers, not DeLaN"
    )
    ap.add_argument("--out", default="benchmarks/results/delan.json")
    ap.add_argument(
        "--summary", action="store_true", help="print the tables of --out and stop"
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    rows = json.loads(out.read_text()) if out.exists() else []
    if args.summary:
        print(summary(rows))
        return

    def save(row):
        row |= dict(uptime=_uptime(), commit=_commit())
        rows.append(row)
        out.write_text(json.dumps(rows, indent=1, default=str))
        print(json.dumps({k: row[k] for k in row if k != "candidates"}), flush=True)

    parts = args.parts.split(",")
    seeds = [int(s) for s in args.seeds.split(",")]
    if "sanity" in parts:
        sanity(save, max_epochs=args.sanity_epochs)
    if "logs" in parts:
        for arm, path, split in (
            ("panda", args.panda, split_panda),
            ("baxter", args.baxter, split_baxter),
            ("staubli", args.staubli, split_staubli),
        ):
            if path:
                data, report = split(path)
                log_row(
                    arm,
                    data,
                    report,
                    args.n,
                    0,
                    save,
                    args.log_epochs,
                    args.log_validation,
                )
    if "table" in parts:
        # Panda first, then the other robots, 1000 and 2000 samples before the
        # larger sizes: a stopped run has those
        robots = args.robots.split(",")
        sizes = [int(s) for s in args.sizes.split(",")]
        cells = sorted(
            ((r, n) for r in robots for n in sizes),
            key=lambda c: (c[1] > 2000, robots.index(c[0]), c[1]),
        )
        peers = [m for m in args.peers.split(",") if m]
        for name, n in cells:
            for seed in seeds:
                if peers:
                    peer_rows(name, n, seed, save, methods=peers)
                if not args.peers_only:
                    table_cell(name, n, seed, save, max_epochs=args.max_epochs)


if __name__ == "__main__":
    main()
