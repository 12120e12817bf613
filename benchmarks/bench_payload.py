"""The arm picks something up: payload identification and online adaptation
of the factored chain (issue: payload identification, chain adaptation).

The 7-joint Panda (example-robot-data). The arm model: ``KBMChainDynamics``
learned from 2000 uniform samples of the bare arm at 5 % noise (the paper's
noise model). The loads: 0.5, 1 and 3 kg, centres of mass up to 0.1 m off the
last joint's frame, a small inertia of their own. The excitation: 10 s at
1 kHz of a sum of sines per joint (amplitudes 0.5-1 rad, 0.1-0.5 Hz), the
loaded arm's torques (Pinocchio) with 5 % noise.

Reported per load:

- **batch**: ``model.fit_payload`` on the 10 s; mass error, centre-of-mass
  error frame-free (its distance from the last joint's axis, and its
  position along that axis from the foot of the common normal with the
  previous axis: the chain's last frame's origin), the reported standard
  deviations;
- **classical**: the same estimate given the TRUE arm (least squares of the
  last link's ten parameters, Pinocchio's joint torque regressor, on the
  torques less the true bare arm's, the rows weighted by the noise), on the
  same data; the ratio of our errors to its;
- **classical, identified arm**: the classical estimate with the arm's
  torques from the identification given the true URDF
  (``RigidBodyRegressor``) on the same 2000 bare samples: what an arm
  learned from those samples allows a method that knows the kinematics;
- **online**: the evaluator of ``adaptive_predictor(forgetting_factor)``
  stepped once per sample through 2 s bare, the grasp, 4 s loaded; the
  torque RMSE against the noise-free loaded torques in 50 ms windows, its
  steady state (the last second), and the time after the grasp until a
  window is within 1.2x of it; no adaptation for comparison.

``--seeds 0,1,2,3,4 --batch-only`` repeats the batch part over seeds (the
arm's samples and noise, the excitation's noise) and writes
``results/payload_seeds.json``: the errors' spread, which one draw hides.

Then the evaluator's steps per second (7 joints), and ``pinocchio.rnea`` of
the true arm in the same run as the reference. Writes
``results/payload.json``.

    python benchmarks/bench_payload.py [--n 2000] [--forgetting 0.995]
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

from sklearn_kbm import KBMChainDynamics, ResidualChangeDetector
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

OUT = Path(__file__).parent / "results" / "payload.json"
LOADS = [
    dict(mass=0.5, com=[0.02, 0.0, 0.06], inertia=np.diag([4e-4, 4e-4, 2e-4])),
    dict(mass=1.0, com=[0.05, -0.03, 0.08], inertia=np.diag([1e-3, 1e-3, 5e-4])),
    dict(mass=3.0, com=[-0.03, 0.06, 0.07], inertia=np.diag([4e-3, 4e-3, 2e-3])),
]


def excitation(n, seconds, rate, seed, wrist_gain=1.0):
    """Sum-of-sines joint trajectories: ``X = [q, qd, qdd]`` at ``rate``;
    the last two joints' amplitudes times ``wrist_gain`` (a float or one
    per joint)."""
    rng = np.random.default_rng(seed)
    gain = np.ones(n)
    gain[-2:] = wrist_gain
    t = np.arange(int(seconds * rate)) / rate
    q, qd, qdd = (np.zeros((t.size, n)) for _ in range(3))
    for _ in range(3):
        amp = rng.uniform(0.15, 0.35, n) * gain
        w = 2 * np.pi * rng.uniform(0.1, 0.5, n)
        ph = rng.uniform(0, 2 * np.pi, n)
        s = np.sin(np.outer(t, w) + ph)
        c = np.cos(np.outer(t, w) + ph)
        q += amp * s
        qd += amp * w * c
        qdd -= amp * w**2 * s
    return t, np.hstack([q, qd, qdd])


def noisy(y, rng, sigma):
    return y + rng.normal(size=y.shape) * sigma


def true_frame_free(robot, com, frame="body"):
    """A point of the last link (in its body frame, or ``frame="joint"``:
    the last joint's frame) frame-free on the true arm at q = 0: distance
    from the last axis, position along it from the foot of the common
    normal with the previous axis."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, np.zeros(model.nq))
    pin.updateFramePlacements(model, data)
    last = model.njoints - 1
    fid = next(
        i
        for i, f in enumerate(model.frames)
        if f.parentJoint == last and f.type == pin.FrameType.BODY
    )
    place = data.oMf[fid] if frame == "body" else data.oMi[last]
    c = place.act(np.asarray(com, float))
    # the example-robot-data Panda's joints turn about their frames' z
    axes = [
        (data.oMi[j].translation, data.oMi[j].rotation[:, 2]) for j in (last - 1, last)
    ]
    (p1, u1), (p2, u2) = axes
    # the point of axis 2 closest to axis 1
    w0 = p2 - p1
    b = u1 @ u2
    denom = 1 - b**2
    s = (b * (u1 @ w0) - (u2 @ w0)) / denom if denom > 1e-12 else 0.0
    foot = p2 + s * u2
    d = c - foot
    along = float(d @ u2)
    return float(np.linalg.norm(d - along * u2)), along


def classical(robot_bare, X, y, sigma):
    """Least squares of the last link's ten parameters given the true arm."""
    import pinocchio as pin

    model = robot_bare.model
    data = model.createData()
    n = model.nq
    rows, rhs = [], []
    for x, t in zip(X, y):
        q, qd, qdd = x[:n], x[n : 2 * n], x[2 * n :]
        R = pin.computeJointTorqueRegressor(model, data, q, qd, qdd)
        rows.append(R[:, -10:] / sigma[:, None])
        rhs.append((t - pin.rnea(model, data, q, qd, qdd)) / sigma)
    # the ten parameters in the last joint's frame
    return np.linalg.lstsq(np.concatenate(rows), np.concatenate(rhs), rcond=None)[0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--joints", type=int, default=7)
    ap.add_argument("--hour", type=float, default=1.0, help="hours of unloaded motion")
    ap.add_argument("--drift-sd", type=float, default=1.0, help="the detector's drift")
    ap.add_argument("--forgetting", type=float, default=0.995)
    ap.add_argument("--out", default=None)
    ap.add_argument("--seeds", default="0", help="comma-separated seeds")
    ap.add_argument(
        "--tare",
        action="store_true",
        help="also the estimate given 10 s of the unloaded arm on the same excitation",
    )
    ap.add_argument(
        "--tare-repeats",
        type=int,
        default=1,
        help="the tare's runs of the excitation (fresh noise each; measured once "
        "for all loads)",
    )
    ap.add_argument(
        "--wrist-gain",
        default="1",
        help="the last two joints' excitation amplitudes times this, one or two "
        "comma-separated factors (batch only; 2.8,4.6: the Panda's joint 6 over "
        "+-1.88 rad, joint 7 over +-2.86 rad, about their ranges)",
    )
    ap.add_argument(
        "--tare-only",
        action="store_true",
        help="with --tare, skip the estimate without the tare",
    )
    ap.add_argument(
        "--snap",
        action="store_true",
        help="the arm learned with snap_geometry=True (batch estimates only)",
    )
    ap.add_argument(
        "--batch-only",
        action="store_true",
        help="only the batch estimates (no online part, no hour, no timing)",
    )
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    if args.batch_only:
        rows = []
        out = Path(args.out or OUT.with_name("payload_seeds.json"))
        for seed in seeds:
            rows.append(
                batch_seed(
                    seed,
                    args.n,
                    args.joints,
                    tare=args.tare_repeats if args.tare else 0,
                    snap=args.snap,
                    wrist_gain=[float(g) for g in args.wrist_gain.split(",")],
                    plain=not (args.tare and args.tare_only),
                )
            )
            out.write_text(json.dumps(rows, indent=1))
        return
    if args.out is None:
        args.out = str(OUT)
    run(args)


def _errors(est_mass, est_com, load, true_r, true_a):
    return {
        "mass": float(est_mass),
        "mass_rel_error": abs(est_mass - load["mass"]) / load["mass"],
        "radial_error_m": abs(float(np.hypot(est_com[0], est_com[1])) - true_r),
        "along_error_m": abs(float(est_com[2]) - true_a),
    }


def batch_seed(seed, n_train, joints, tare=0, snap=False, wrist_gain=1.0, plain=True):
    """The batch estimates of every load for one seed: ours, the classical
    with the true arm, the classical with the identified arm; with ``tare``
    also ours given ``tare`` runs of the unloaded arm on the same excitation
    (fresh noise, one tare for the three loads)."""
    from sklearn_kbm.baselines import RigidBodyRegressor

    rng = np.random.default_rng(seed)
    bare = load_robot("panda", n_joints=joints)
    n = bare.n_joints
    X, y0 = make_inverse_dynamics(bare, n_train, random_state=seed)
    sigma = 0.05 * (y0.max(0) - y0.min(0))
    y = noisy(y0, rng, sigma)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = KBMChainDynamics(snap_geometry=snap, random_state=seed).fit(X, y)
    fit_s = time.perf_counter() - t0
    ident = RigidBodyRegressor(robot=bare).fit(X, y)
    _, Xe = excitation(n, 10.0, 1000, seed=1 + 1000 * seed, wrist_gain=wrist_gain)
    shift = bare.inverse_dynamics(Xe) - ident.predict(Xe)
    if tare:
        Xb = np.tile(Xe, (tare, 1))
        yb = noisy(bare.inverse_dynamics(Xb), rng, sigma)
    row = dict(
        seed=seed,
        n_train=n_train,
        tare_repeats=tare,
        snap_geometry=snap,
        snapped=int(model.snapped_.sum()),
        wrist_gain=wrist_gain,
        wrist_max_rad=np.abs(Xe[:, n - 2 : n]).max(0).tolist(),
        fit_s=round(fit_s, 1),
        learned_last_offset_d=float(model.dh_[-1, 3]),
        uptime=os.popen("uptime").read().strip(),
        commit=os.popen("git rev-parse --short HEAD").read().strip(),
        loads=[],
    )
    for load in LOADS:
        loaded = load_robot("panda", n_joints=joints, payload=load)
        ye = noisy(loaded.inverse_dynamics(Xe), rng, sigma)
        true_r, true_a = true_frame_free(bare, load["com"])
        r = {"mass": load["mass"]}
        if plain:
            t1 = time.perf_counter()
            est = model.fit_payload(Xe, ye).payload_
            r["batch_s"] = round(time.perf_counter() - t1, 1)
            r["batch"] = _errors(est["mass"], est["com"], load, true_r, true_a)
            r["batch"]["mass_std"] = est["mass_std"]
        if tare:
            t1 = time.perf_counter()
            est = model.fit_payload(Xe, ye, tare=(Xb, yb)).payload_
            r["tare_s"] = round(time.perf_counter() - t1, 1)
            r["tare"] = _errors(est["mass"], est["com"], load, true_r, true_a)
            r["tare"]["mass_std"] = est["mass_std"]
        for key, torques in (("classical", ye), ("classical_identified", ye + shift)):
            p = classical(bare, Xe, torques, sigma)
            rr, aa = true_frame_free(bare, p[1:4] / p[0], frame="joint")
            r[key] = _errors(p[0], [rr, 0.0, aa], load, true_r, true_a)
        print(seed, json.dumps(r), flush=True)
        row["loads"].append(r)
    return row


def run(args):
    import pinocchio as pin

    rng = np.random.default_rng(0)
    bare = load_robot("panda", n_joints=args.joints)
    n = bare.n_joints
    X, y0 = make_inverse_dynamics(bare, args.n, random_state=0)
    # one torque sensor: 5 % of each joint's range over the training set, the
    # same noise on the loaded data
    sigma = 0.05 * (y0.max(0) - y0.min(0))
    y = noisy(y0, rng, sigma)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = KBMChainDynamics(random_state=0).fit(X, y)
    out = {
        "arm": f"panda:{args.joints}",
        "learned_last_offset_d": float(model.dh_[-1, 3]),
        "learned_last_length_a": float(model.dh_[-1, 1]),
        "drift_sd": args.drift_sd,
        "n_train": args.n,
        "fit_s": time.perf_counter() - t0,
        "uptime": os.popen("uptime").read().strip(),
        "commit": os.popen("git rev-parse --short HEAD").read().strip(),
        "loads": [],
    }
    print("fitted", out["fit_s"], flush=True)
    t, Xe = excitation(n, 10.0, 1000, seed=1)
    for load in LOADS:
        loaded = load_robot("panda", n_joints=args.joints, payload=load)
        y0 = loaded.inverse_dynamics(Xe)
        ye = noisy(y0, rng, sigma)
        row = {"mass": load["mass"], "com": list(load["com"])}
        true_r, true_a = true_frame_free(bare, load["com"])
        row["true_radial"], row["true_along"] = true_r, true_a
        # batch: the learned arm, its noise taken as the data's
        t1 = time.perf_counter()
        est = model.fit_payload(Xe, ye).payload_
        row["batch_s"] = time.perf_counter() - t1
        c = est["com"]
        row["batch"] = {
            "mass": est["mass"],
            "mass_rel_error": abs(est["mass"] - load["mass"]) / load["mass"],
            "mass_std": est["mass_std"],
            "radial_error_m": abs(float(np.hypot(c[0], c[1])) - true_r),
            "along_error_m": abs(float(c[2]) - true_a),
            "com_std": est["com_std"].tolist(),
            "excitation": est["excitation"].tolist(),
        }
        t1 = time.perf_counter()
        p = classical(bare, Xe, ye, sigma)
        r_cl, a_cl = true_frame_free(bare, p[1:4] / p[0], frame="joint")
        row["classical"] = {
            "fit_s": time.perf_counter() - t1,
            "mass": float(p[0]),
            "mass_rel_error": abs(p[0] - load["mass"]) / load["mass"],
            "radial_error_m": abs(r_cl - true_r),
            "along_error_m": abs(a_cl - true_a),
        }
        for key in ("mass_rel_error", "radial_error_m", "along_error_m"):
            row[f"ratio_{key}"] = row["batch"][key] / max(row["classical"][key], 1e-12)
        # online: 2 s bare, grasp, 4 s loaded
        t2, Xo = excitation(n, 6.0, 1000, seed=2)
        grasp = 2000
        yb, yl = bare.inverse_dynamics(Xo[:grasp]), loaded.inverse_dynamics(Xo[grasp:])
        truth = np.vstack([yb, yl])
        meas = noisy(truth, rng, sigma)
        ev = model.adaptive_predictor(forgetting_factor=args.forgetting)
        fixed = model.fast_predictor()
        detector = ResidualChangeDetector(model.noise_std_, drift_sd=args.drift_sd)
        alarms = []
        err, err_fixed = np.zeros_like(truth), np.zeros_like(truth)
        for k, x in enumerate(Xo):
            q, qd, qdd = x[:n], x[n : 2 * n], x[2 * n :]
            err[k] = ev(q, qd, qdd) - truth[k]
            err_fixed[k] = fixed(q, qd, qdd) - truth[k]
            # the detector watches the model that does not adapt
            if detector.update(meas[k] - fixed(q, qd, qdd)):
                alarms.append((k, detector.change_start))
            ev.rls_step(q, qd, qdd, meas[k])
        win = 50
        rmse = np.sqrt((err**2).mean(1)).reshape(-1, win).mean(1)
        rmse_fixed = np.sqrt((err_fixed**2).mean(1)).reshape(-1, win).mean(1)
        steady = float(rmse[-1000 // win :].mean())
        after = rmse[grasp // win :]
        back = np.flatnonzero(after <= 1.2 * steady)
        row["online"] = {
            "forgetting": args.forgetting,
            "steady_rmse": steady,
            "rmse_before_grasp": float(rmse[grasp // win - 5 : grasp // win].mean()),
            "peak_after_grasp": float(after.max()),
            "recovery_s": float(back[0] * win / 1000) if back.size else None,
            "no_adaptation_rmse_loaded": float(rmse_fixed[grasp // win :].mean()),
            "alarms_before_grasp": sum(k < grasp for k, _ in alarms),
            "detection_delay_s": next(
                ((k - grasp) / 1000 for k, _ in alarms if k >= grasp), None
            ),
            "detected_start_s": next(
                (start / 1000 for k, start in alarms if k >= grasp), None
            ),
        }
        print(json.dumps(row), flush=True)
        out["loads"].append(row)
    # false alarms on an hour of unloaded motion at 1 kHz (the fixed model's
    # residuals, in chunks)
    if args.hour > 0:
        detector = ResidualChangeDetector(model.noise_std_, drift_sd=args.drift_sd)
        steps, alarms = int(args.hour * 3.6e6), 0
        for a in range(0, steps, 100_000):
            _, Xh = excitation(n, 100.0, 1000, seed=100 + a // 100_000)
            r = noisy(bare.inverse_dynamics(Xh), rng, sigma) - model.predict(Xh)
            alarms += sum(detector.update(x) for x in r)
        out["unloaded_hours"] = args.hour
        out["false_alarms"] = alarms
        print("false alarms", alarms, "in", args.hour, "h", flush=True)
    # steps per second, against the true arm's RNEA in the same run
    q, qd, qdd = Xe[0, :n], Xe[0, n : 2 * n], Xe[0, 2 * n :]
    ev = model.adaptive_predictor(forgetting_factor=args.forgetting)
    tau = ev(q, qd, qdd)
    data = bare.model.createData()
    best_step = best_rnea = np.inf
    for _ in range(5):
        a = time.perf_counter()
        for _ in range(2000):
            ev.rls_step(q, qd, qdd, tau)
        best_step = min(best_step, (time.perf_counter() - a) / 2000)
        a = time.perf_counter()
        for _ in range(2000):
            pin.rnea(bare.model, data, q, qd, qdd)
        best_rnea = min(best_rnea, (time.perf_counter() - a) / 2000)
    out["rls_step_us"] = 1e6 * best_step
    out["rls_steps_per_s"] = 1.0 / best_step
    out["rnea_true_us"] = 1e6 * best_rnea
    out["load_avg"] = os.getloadavg()[0]
    print(json.dumps({k: v for k, v in out.items() if k != "loads"}), flush=True)
    Path(args.out).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
