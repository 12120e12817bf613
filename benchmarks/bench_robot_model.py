"""A robot model out of a measured log: the consistent chain against the
unconstrained one on the three measured arms, and the URDF it exports.

For each log given by its path (the splits, filters and training draw of
``bench_real_logs.py``: 2000 rows drawn with the seed from the training part;
the KBM models' friction, at the motors on the Staubli): the factored chain
(``kbm-factored``, ``physical=True``, the default) and the same with
``physical=False``, fitted on the same rows. Reported per model: test nMSE
per joint on each test set, the links that are no rigid body (Pinocchio's
pseudo-inertia of the exported model), the smallest eigenvalue of ``M(q)``
on 10^5 angles of the full torus and at Nelder-Mead minimisers from the
lowest ten, ``cost_`` and ``unconstrained_cost_``, fit times. For the
consistent model also the torques of the **exported URDF** (read back by
``pinocchio.buildModelFromXML``: RNEA, plus the armature and the friction
the URDF cannot hold) and their test nMSE, and the largest relative
difference to ``predict``. The rows of GPR per joint that
``bench_real_logs.py`` measured on the same split (``--reference``) are
copied beside them.

Run: ``python benchmarks/bench_robot_model.py --panda
../shared/data/real/panda_gaz2019.npz --baxter
../shared/data/real/baxter_left_arm.npz --staubli
../shared/data/real/staubli_tx40``; results in
``benchmarks/results/robot_model.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _chain_checks import not_bodies, torus  # noqa: E402
from bench_real_logs import (  # noqa: E402
    _split_baxter,
    _split_panda,
    _split_staubli,
    _tx40_transmission,
)

from sklearn_kbm.experiments import log_kbm_params, log_method  # noqa: E402
from sklearn_kbm.metrics import normalized_mean_squared_error  # noqa: E402

HERE = Path(__file__).parent
OUT = HERE / "results" / "robot_model.json"


def per_joint(y, p):
    return [
        float(np.mean((y[:, j] - p[:, j]) ** 2) / np.var(y[:, j]))
        for j in range(y.shape[1])
    ]


def urdf_torques(model, X):
    """Torques of the exported URDF read back by Pinocchio: RNEA, plus the
    armature (``R^T diag R`` with a transmission: Pinocchio's diagonal
    armature only where there is none) and the learned friction."""
    import pinocchio as pin

    arm = pin.buildModelFromXML(model.to_urdf())
    data = arm.createData()
    n = model.n_joints_
    tau = np.array([pin.rnea(arm, data, x[:n], x[n : 2 * n], x[2 * n :]) for x in X])
    armature = model.to_pinocchio().armature
    return tau + X[:, 2 * n :] * armature + model.friction_torque(X[:, n : 2 * n])


def reference_rows(path, arm, n):
    if not Path(path).exists():
        return {}
    rows = json.loads(Path(path).read_text())
    out = {}
    for row in rows:
        if row.get("arm") == arm and row["method"] == "gpr" and row["n_train"] == n:
            out = {
                k: v["nmse_per_joint"]
                for k, v in row.items()
                if isinstance(v, dict) and "nmse_per_joint" in v
            } | {"commit": row.get("commit"), "n_train": row["n_train"]}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--panda")
    ap.add_argument("--baxter")
    ap.add_argument("--staubli")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reference", default=str(HERE / "results" / "real_logs.json"))
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument(
        "--variants",
        default="physical,unconstrained",
        help="comma-separated: physical, unconstrained, snapped (physical with "
        "snap_geometry=True)",
    )
    ap.add_argument(
        "--staubli-stribeck",
        type=float,
        default=None,
        help="Stribeck levels at the Staubli's motors with this velocity (motor "
        "rad/s; 30 is what stribeck_scan.py's validation on the training rows picks)",
    )
    args = ap.parse_args(argv)
    variants = {
        "physical": dict(physical=True),
        "unconstrained": dict(physical=False),
        "snapped": dict(physical=True, snap_geometry=True),
    }
    out = Path(args.out)
    results = json.loads(out.read_text()) if out.exists() else []
    for arm, path, split, window in (
        ("panda", args.panda, _split_panda, 21),
        ("baxter", args.baxter, _split_baxter, 21),
        ("staubli", args.staubli, _split_staubli, 201),
    ):
        if not path:
            continue
        data, _ = split(path, window)
        Xtr, ytr = data["train"]
        pick = np.sort(
            np.random.default_rng(args.seed).choice(
                len(Xtr), min(args.n, len(Xtr)), replace=False
            )
        )
        X, y = Xtr[pick], ytr[pick]
        n = y.shape[1]
        stribeck = args.staubli_stribeck if arm == "staubli" else None
        params = log_kbm_params(
            transmission=_tx40_transmission() if arm == "staubli" else None,
            coulomb_velocity=0.0 if arm == "staubli" else 0.03,
            stribeck_velocity=stribeck,
        )
        row = {
            "arm": arm,
            "n_train": len(X),
            "seed": args.seed,
            "stribeck_velocity": stribeck,
            "uptime": os.popen("uptime").read().strip(),
            "commit": os.popen("git rev-parse --short HEAD").read().strip(),
            "gpr_per_joint": reference_rows(args.reference, arm, args.n),
        }
        for key in args.variants.split(","):
            model = log_method(
                "kbm-factored", n, kbm_params=params, random_state=args.seed
            )
            model.set_params(**variants[key])
            physical = variants[key]["physical"]
            t = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model.fit(X, y)
            entry = {
                "fit_s": time.perf_counter() - t,
                "cost": model.cost_,
                "unconstrained_cost": model.unconstrained_cost_,
                "links_not_bodies": not_bodies(model),
                "snapped": int(model.snapped_.sum()),
            }
            (
                entry["min_eig_M_torus"],
                entry["min_eig_M_minimiser"],
                entry["share_not_pd"],
            ) = torus(model)
            for name, (Xt, yt) in data["tests"].items():
                p = model.predict(Xt)
                entry[name] = {
                    "nmse": normalized_mean_squared_error(yt, p),
                    "nmse_per_joint": per_joint(yt, p),
                }
                if physical:
                    u = urdf_torques(model, Xt)
                    entry[name]["urdf_nmse"] = normalized_mean_squared_error(yt, u)
                    entry[name]["urdf_nmse_per_joint"] = per_joint(yt, u)
                    entry[name]["urdf_vs_predict_max_rel"] = float(
                        np.abs(u - p).max() / np.abs(p).max()
                    )
            row[key] = entry
            print(arm, key, json.dumps(entry), flush=True)
        results.append(row)
        out.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
