"""The physically consistent chain against the unconstrained one, and the
control-rate path through Pinocchio (issue: a robot model out of a log).

For each arm: 2000 samples at 5 % noise (the paper's noise model) on
``--q-range`` (default the full circle), the chain fitted with
``physical=True`` and ``physical=False`` on the same rows, and the oracle:
the identification given the true URDF (``RigidBodyRegressor``, least
squares weighted as the chain's, on the true regressor). Reported: test nMSE
against the noise-free torques on the same range, the links that are no
rigid body, the smallest eigenvalue of ``M(q)`` on 10^5 angles of the full
torus and at Nelder-Mead minimisers from the lowest ten, the relative
Frobenius error of ``M`` (mean over 2000 angles of the range) against
Pinocchio's, for the oracle too (its ``M`` from its torques at zero
velocity), fit times; the exported model against the chain (Pinocchio's
RNEA, CRBA and ABA of ``to_pinocchio()``, MuJoCo's ``mj_inverse`` of the
URDF: largest difference relative to the largest value). Then one-sample
torque through ``fast_predictor()`` (both backends) against
``pinocchio.rnea`` of the true model, in the same run. Public API only.
Writes ``results/physical.json`` (``--tag`` names the run in it).

    python benchmarks/bench_physical.py [--arms panda:7,xarm7:7,ur5:6] [--n 2000]
        [--q-range 1.5708] [--tag NAME]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _chain_checks import not_bodies, torus  # noqa: E402

from sklearn_kbm import KBMChainDynamics  # noqa: E402
from sklearn_kbm.baselines import RigidBodyRegressor
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
from sklearn_kbm.metrics import normalized_mean_squared_error


def _inertia_of_predictor(predict, Q):
    """``M(q)`` of any inverse-dynamics predictor: torques of unit
    accelerations at zero velocity minus those at zero acceleration."""
    m, n = Q.shape
    Z = np.zeros((m, n + 1, 3 * n))
    Z[:, :, :n] = Q[:, None]
    Z[:, 1:, 2 * n :] = np.eye(n)
    T = predict(Z.reshape(-1, 3 * n)).reshape(m, n + 1, n)
    return (T[:, 1:] - T[:, :1]).transpose(0, 2, 1)


def _m_error(M, M_true):
    return float(
        np.mean(
            np.linalg.norm(M - M_true, axis=(1, 2))
            / np.linalg.norm(M_true, axis=(1, 2))
        )
    )


def _exported(model, X, n):
    """Largest differences of the exported model to the chain, relative to
    the largest value."""
    import pinocchio as pin

    q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
    arm = model.to_pinocchio()
    data = arm.createData()
    rigid = model.predict(X)
    if model.friction:
        rigid = rigid - model.friction_torque(qd)
    rnea = np.array([pin.rnea(arm, data, *s) for s in zip(q, qd, qdd)])
    crba = np.array([pin.crba(arm, data, a) for a in q])
    crba = np.triu(crba) + np.triu(crba, 1).transpose(0, 2, 1)
    M = model.inertia_matrix(q)
    tau = rigid  # accelerations of the model's own torques
    aba = np.array([pin.aba(arm, data, a, v, t) for a, v, t in zip(q, qd, tau)])
    out = {
        "rnea": float(np.abs(rnea - rigid).max() / np.abs(rigid).max()),
        "crba": float(np.abs(crba - M).max() / np.abs(M).max()),
        "aba": float(np.abs(aba - qdd).max() / np.abs(qdd).max()),
    }
    try:
        import mujoco
    except ImportError:
        return out
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "arm.urdf")
        model.to_urdf(path)
        mj = mujoco.MjModel.from_xml_path(path)
    mj.dof_armature[:] = arm.armature
    mj.dof_damping[:] = 0.0
    mj.dof_frictionloss[:] = 0.0
    d = mujoco.MjData(mj)
    inv = []
    for s in zip(q, qd, qdd):
        d.qpos[:], d.qvel[:], d.qacc[:] = s
        mujoco.mj_inverse(mj, d)
        inv.append(d.qfrc_inverse.copy())
    out["mj_inverse"] = float(np.abs(np.array(inv) - rigid).max() / np.abs(rigid).max())
    return out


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
    parser.add_argument("--q-range", type=float, default=np.pi)
    parser.add_argument("--tag", default="full torus")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    parser.add_argument(
        "--snap",
        action="store_true",
        help="also the chain with snap_geometry=True, and both without armature "
        "(the truth has none: the oracle's model class)",
    )
    args = parser.parse_args()
    import pinocchio as pin

    rows = []
    for spec in args.arms.split(","):
        name, k = spec.split(":")
        robot = load_robot(name, n_joints=int(k))
        n = robot.n_joints
        X, y = make_inverse_dynamics(
            robot, args.n, q_range=args.q_range, noise=0.05, random_state=0
        )
        Xt, yt = make_inverse_dynamics(
            robot, 2000, q_range=args.q_range, random_state=2
        )
        Q = Xt[:, :n]
        M_true = robot.inertia_matrix(Q)
        row = {
            "arm": spec,
            "tag": args.tag,
            "q_range": args.q_range,
            "n_train": args.n,
            "load": os.getloadavg()[0],
        }
        # the oracle in the truth's model class (no armature: the truth has
        # none) and in the chain's default one (a rotor inertia per joint;
        # the chain is not told there is none)
        for key, kw in (("oracle", {}), ("oracle_armature", dict(armature=True))):
            t = time.perf_counter()
            oracle = RigidBodyRegressor(robot=robot, **kw).fit(X, y)
            row[key] = {
                "fit_s": time.perf_counter() - t,
                "nmse": normalized_mean_squared_error(yt, oracle.predict(Xt)),
                "M_rel_error": _m_error(
                    _inertia_of_predictor(oracle.predict, Q), M_true
                ),
            }
        variants = {"physical": {}, "unconstrained": dict(physical=False)}
        if args.snap:
            variants |= {
                "snapped": dict(snap_geometry=True),
                "no_armature": dict(armature=False),
                "snapped_no_armature": dict(armature=False, snap_geometry=True),
            }
        models = {}
        for key, kw in variants.items():
            t = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model = KBMChainDynamics(random_state=0, **kw).fit(X, y)
            fit_s = time.perf_counter() - t
            models[key] = model
            low, found, share = torus(model, seed=3)
            row[key] = {
                "fit_s": fit_s,
                "nmse": normalized_mean_squared_error(yt, model.predict(Xt)),
                "cost": model.cost_,
                "unconstrained_cost": model.unconstrained_cost_,
                "snapped": int(model.snapped_.sum()),
                "links_not_bodies": not_bodies(model),
                "min_eig_M_torus": low,
                "min_eig_M_minimiser": found,
                "share_not_pd_torus": share,
                "M_rel_error": _m_error(model.inertia_matrix(Q), M_true),
            }
        row["exported_vs_chain"] = _exported(models["physical"], Xt[:200], n)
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
    path = out / "physical.json"
    old = json.loads(path.read_text()) if path.exists() else []
    keys = {(r["arm"], r["tag"]) for r in rows}
    old = [r for r in old if (r["arm"], r.get("tag", "full torus")) not in keys]
    path.write_text(json.dumps(old + rows, indent=1))


if __name__ == "__main__":
    main()
