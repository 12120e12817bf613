"""How well can joint torques determine a payload when the arm itself is
learned? The Cramer-Rao bound of the payload's mass and centre of mass in
the factored chain's own model class, at the true arm.

The bench's setup (``bench_payload.py``): the 7-joint Panda, ``n`` uniform
training samples of the bare arm, 10 s of 1 kHz sum-of-sines excitation with
the load, 5 % noise (of each joint's torque range over the training set).
The true arm in the chain's parameters is the chain fitted to noise-free
torques (exact: its torques match Pinocchio's to 2e-13 N m). The Fisher
information of all parameters -- the free geometry, the links' ten inertial
parameters each, armature and friction, and the load's ten -- is summed
over the data sets (the training samples and the loaded excitation; with
``tare`` runs also the bare arm on the same excitation). The bound of the
load's mass is ``e^T F^+ e`` (the mass is estimable: its gradient lies in
``F``'s row space, checked). Rows:

- ``classical``: the arm known (the classical method's information);
- ``known_geometry``: the geometry known, the arm's inertia, armature and
  friction learned from the same data;
- ``lever_known``: the arm learned but for the last link's length ``a``
  (the common normal of the last two axes: the Panda's flange offset,
  0.088 m), which the bare arm's data determine poorly (its links beyond it
  are light and near their axes) and the load's mass is confounded with;
- ``learned``: the whole arm learned (the chain's case);
- each with 0, 1 and 3 tare runs and for training sets of ``--n`` samples.

The ratio ``learned / classical`` is the least factor by which any unbiased
estimator that learns the arm from these data is above the classical one.

    python benchmarks/payload_bound.py [--n 2000,10000] [--seeds 0,1,2,3,4]
"""

from __future__ import annotations

import argparse
import json
import os
import warnings
from pathlib import Path

import numpy as np
from bench_payload import LOADS, excitation

from sklearn_kbm import KBMChainDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

OUT = Path(__file__).parent / "results" / "payload_bound.json"


def blocks(model, X, carries, payload, scale):
    """Whitened Jacobian rows of one data set in (geometry, arm, load)."""
    n = model.n_joints_
    pr = model._problem(X, np.zeros((len(X), n)))
    theta, coef = model.geometry_, model.coef_.copy()
    free = np.flatnonzero(pr.free)
    A = pr.design(theta)
    if carries:
        coef[10 * (n - 1) : 10 * n] += payload
    T = pr.torque_jacobian(theta, coef[: 10 * n])[:, free]
    P = A[:, 10 * (n - 1) : 10 * n] if carries else np.zeros((len(A), 10))
    # scale (n_joints,): the whitening of the weighted rows per joint
    return np.hstack([T, A, P]) * np.tile(scale, len(X))[:, None]


def bound(F, grads):
    """``g^T F^+ g`` per gradient row, and the gradients' share outside
    ``F``'s row space (0: estimable)."""
    w, V = np.linalg.eigh(F)
    keep = w > 1e-10 * w.max()
    Vk = V[:, keep]
    out = []
    for g in grads:
        c = Vk.T @ g
        out.append(
            (
                float(np.sqrt((c**2 / w[keep]).sum())),
                float(np.linalg.norm(g - Vk @ c) / np.linalg.norm(g)),
            )
        )
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", default="2000", help="training set sizes")
    ap.add_argument("--seeds", default="0", help="the bench's seeds")
    ap.add_argument("--tares", default="0,1,3")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument(
        "--wrist-gain",
        default="1",
        help="the last two joints' excitation amplitudes times this (one or two "
        "factors, as bench_payload.py's)",
    )
    args = ap.parse_args()
    gain = [float(g) for g in args.wrist_gain.split(",")]
    args.n = [int(s) for s in args.n.split(",")]
    args.seeds = [int(s) for s in args.seeds.split(",")]
    bare = load_robot("panda", n_joints=7)
    n = bare.n_joints
    rows = []
    # the true arm in the chain's parameters, once
    X0, y0 = make_inverse_dynamics(bare, 2000, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        truth = KBMChainDynamics(random_state=0).fit(X0, y0)
    ng = int(truth._problem(X0[:1], y0[:1]).free.sum())
    cases = [(seed, m) for seed in args.seeds for m in args.n]
    for seed, n_train in cases:
        _, Xe = excitation(n, 10.0, 1000, seed=1 + 1000 * seed, wrist_gain=gain)
        exact = float(np.abs(truth.predict(Xe) - bare.inverse_dynamics(Xe)).max())
        X, _ = make_inverse_dynamics(bare, n_train, random_state=seed)
        # the bench's sensor: 5 % of each joint's torque range over its 2000
        # training samples (the model's rows are weighted by
        # truth.output_weights_)
        _, y = make_inverse_dynamics(bare, 2000, random_state=seed)
        sigma = 0.05 * (y.max(0) - y.min(0))
        scale = 1.0 / (sigma * truth.output_weights_)
        Jt = blocks(truth, X, False, np.zeros(10), scale)
        Jb = blocks(truth, Xe, False, np.zeros(10), scale)
        F_train, F_tare = Jt.T @ Jt, Jb.T @ Jb
        for load in LOADS:
            loaded = load_robot("panda", n_joints=n, payload=load)
            # the load's ten parameters in the chain's last frame: fitted
            # exactly on the noise-free loaded torques at the true arm
            resid = loaded.inverse_dynamics(Xe) - truth.predict(Xe)
            A, b = truth._rows(Xe, resid)  # the weighted design and residual
            p = np.linalg.lstsq(A[:, 10 * (n - 1) : 10 * n], b, rcond=None)[0]
            Jl = blocks(truth, Xe, True, p, scale)
            F_load = Jl.T @ Jl
            m = p[0]
            # gradients of the mass and the centre of mass h / m
            nz = Jl.shape[1]
            gm = np.zeros(nz)
            gm[nz - 10] = 1.0
            gc = np.zeros((3, nz))
            gc[:, nz - 10] = -p[1:4] / m**2
            gc[:, nz - 9 : nz - 6] = np.eye(3) / m
            r = {
                "seed": seed,
                "n_train": n_train,
                "mass": load["mass"],
                "fitted_mass": float(m),
                "wrist_gain": gain,
                "wrist_max_rad": np.abs(Xe[:, n - 2 : n]).max(0).tolist(),
                "truth_max_abs_error_Nm": exact,
            }
            S = nz - 10  # the load's block
            cl = np.linalg.inv(F_load[S:, S:])
            r["classical"] = {
                "mass_std_rel": float(np.sqrt(cl[0, 0]) / m),
                "com_std_m": float(np.sqrt(np.trace(gc[:, S:] @ cl @ gc[:, S:].T))),
            }
            for tare in [int(s) for s in args.tares.split(",")]:
                F = F_train + F_load + tare * F_tare
                # the last link's length a: the geometry's last free entry
                lever = np.r_[np.arange(ng - 1), np.arange(ng, nz)]
                for key, sl in (
                    ("known_geometry", np.arange(ng, nz)),
                    ("lever_known", lever),
                    ("learned", np.arange(nz)),
                ):
                    Fk = F[np.ix_(sl, sl)]
                    (ms, mo), *cs = bound(Fk, [gm[sl], *gc[:, sl]])
                    r[f"{key}_tare{tare}"] = {
                        "mass_std_rel": ms / m,
                        "com_std_m": float(np.sqrt(sum(c[0] ** 2 for c in cs))),
                        "mass_outside_rowspace": mo,
                        "ratio_mass": ms / m / r["classical"]["mass_std_rel"],
                    }
            r["uptime"] = os.popen("uptime").read().strip()
            print(json.dumps(r), flush=True)
            rows.append(r)
            Path(args.out).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
