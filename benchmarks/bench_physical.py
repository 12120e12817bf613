"""The physically consistent chain against the unconstrained one, and the
control-rate path through Pinocchio (issue: a robot model out of a log).

For each arm: 2000 samples at 5 % noise (the paper's noise model), the chain
fitted with ``physical=True`` and ``physical=False`` on the same rows;
reported: test nMSE against the noise-free torques, the links that are no
rigid body, the smallest eigenvalue of ``M(q)`` on 10^5 angles of the full
torus, fit times. Then one-sample torque through ``fast_predictor()`` (both
backends) against ``pinocchio.rnea`` of the true model, in the same run.
Public API only. Writes ``results/physical.json``.

    python benchmarks/bench_physical.py [--arms panda:7,xarm7:7,ur5:6] [--n 2000]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from sklearn_kbm import KBMChainDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
from sklearn_kbm.metrics import normalized_mean_squared_error


def _bodies(model):
    """Links whose pseudo-inertia (Pinocchio's, of the exported model) is
    not positive definite."""
    arm = model.to_pinocchio()
    return sum(
        int(np.linalg.eigvalsh(inertia.toPseudoInertia().toMatrix())[0] <= 0)
        for inertia in arm.inertias[1:]
    )


def _per_call(fn, args, repeat=2000):
    best = np.inf
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(repeat):
            fn(*args)
        best = min(best, (time.perf_counter() - t) / repeat)
    return best


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--arms", default="panda:7,xarm7:7,ur5:6,panda:4")
    parser.add_argument("--n", type=int, default=2000)
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = parser.parse_args()
    import pinocchio as pin

    rows = []
    for spec in args.arms.split(","):
        name, k = spec.split(":")
        robot = load_robot(name, n_joints=int(k))
        n = robot.n_joints
        X, y = make_inverse_dynamics(robot, args.n, noise=0.05, random_state=0)
        Xt, yt = make_inverse_dynamics(robot, 2000, random_state=2)
        row = {"arm": spec, "n_train": args.n, "load": os.getloadavg()[0]}
        models = {}
        for physical in (True, False):
            t = time.perf_counter()
            model = KBMChainDynamics(physical=physical, random_state=0).fit(X, y)
            key = "physical" if physical else "unconstrained"
            models[key] = model
            Q = np.random.default_rng(3).uniform(-np.pi, np.pi, (100_000, n))
            low = min(
                np.linalg.eigvalsh(model.inertia_matrix(Q[i : i + 10_000]))[:, 0].min()
                for i in range(0, len(Q), 10_000)
            )
            row[key] = {
                "fit_s": time.perf_counter() - t,
                "nmse": normalized_mean_squared_error(yt, model.predict(Xt)),
                "cost": model.cost_,
                "links_not_bodies": _bodies(model),
                "min_eig_M_torus": float(low),
            }
        row["nmse_ratio"] = row["physical"]["nmse"] / row["unconstrained"]["nmse"]
        # one sample: the fast paths against Pinocchio's RNEA of the true arm
        truth = robot.model
        q, qd, qdd = (
            np.ascontiguousarray(Xt[0, i * n : (i + 1) * n]) for i in range(3)
        )
        if truth is not None:
            data = truth.createData()
            ref = _per_call(pin.rnea, (truth, data, q, qd, qdd))
            row["rnea_true_us"] = 1e6 * ref
            for backend in ("pinocchio", "python"):
                fast = models["physical"].fast_predictor(backend=backend)
                row[f"fast_{backend}_ratio"] = _per_call(fast, (q, qd, qdd)) / ref
        print(json.dumps(row))
        rows.append(row)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "physical.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
