"""Measured arm logs: KBM against GPR per joint and rigid-body identification.

A log is given by its path (the logs are not the package's data):

- ``--panda PATH``: the Franka Panda log of Gaz et al. 2019 (``.npz`` with
  ``t``, ``q``, ``qd``, ``tau``; 1 kHz, one 21 s trajectory): the first 70 %
  of the time trains, the last 30 % tests;
- ``--baxter PATH``: the Baxter left-arm log (``.npz`` with ``q``, ``qd``,
  ``tau``, ``trajectory``, ``is_test``, ``dt``; 100 Hz): the 12 training
  trajectories train, the 4 test trajectories test (each scored alone too).

Accelerations come from :func:`sklearn_kbm.datasets.inverse_dynamics_from_log`
(Savitzky-Golay derivative of the logged velocities, per trajectory; window 21
samples, cubic, as in the issue's reference numbers). ``--n`` training samples
are drawn at random from the training part (the same for every method); the
test part is used whole (every ``--test-every``-th sample). The methods and
the runner are the package's (``sklearn_kbm.experiments.log_method`` and
``run_log``, what ``kbm-bench --log PATH --urdf ARM`` runs on any log); this
script adds the three logs' formats, splits and arms:

- ``kbm``: ``KBMInverseDynamics(structure="lagrangian", estimation="bayesian",
  basis="fourier", friction=True)`` (the 7-joint two-stage fit);
- ``kbm-noise``: the same with ``output_weights="noise"`` (a noise level per
  joint, learned by the evidence);
- ``gpr``: one ARD GPR per joint (``make_gpr``, one optimiser restart), on at
  most ``--gpr-cap`` of the training samples (a random subset; marked);
- ``lwpr``: ``LWPRRegressor(init_d=0.1, n_epochs=3)``;
- ``rigid-body``: ``RigidBodyRegressor`` with friction on example-robot-data's
  Panda and Baxter (``load_robot("baxter_left_arm")``; the data's README says
  example-robot-data has no Baxter, but its 6.0 release ships one), and on the
  Stäubli with its URDF and transmission;
- ``semi``: ``SemiParametricRegressor`` of that identification and the KBM
  model above of its residual torques; ``semi-noise``: its
  residual model with ``output_weights="noise"``; ``semi-gate``: the
  default residual model gated per joint on the last 20 % of the training
  rows (``gate="validation"``; the rows are in time order; on the Baxter,
  the last training trajectories that hold them, ``groups``).

Printed and written to ``--out`` (JSON): nMSE per joint (MSE / variance of
the test torques), their mean, the worst joint, the coverage of the 95 %
intervals, fit time.

Run: ``python benchmarks/bench_real_logs.py --panda ../shared/data/real/panda_gaz2019.npz
--baxter ../shared/data/real/baxter_left_arm.npz``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

# ``--velocity-delay``'s argument type, kbm-bench's: seconds, or "auto"
from sklearn_kbm.experiments import velocity_delay as velocity_delay_arg


def _time_split(X, y):
    """The first 70 % of the time trains, the last 30 % tests."""
    cut = int(0.7 * X.shape[0])
    return {
        "train": (X[:cut], y[:cut]),
        "tests": {"last 30 %": (X[cut:], y[cut:])},
    }


def _split_panda(path, window, **delays):
    from sklearn_kbm.datasets import inverse_dynamics_from_log, read_joint_log

    log = read_joint_log(path)
    X, y, groups, report = inverse_dynamics_from_log(log, window=window, **delays)
    return _time_split(X, y), report


def _split_baxter(path, window, **delays):
    from sklearn_kbm.datasets import JointLog, inverse_dynamics_from_log

    with np.load(path) as f:
        d = {k: f[k] for k in f.files}
    traj = d["trajectory"]
    dt = float(d["dt"])
    # time per trajectory (the log has none): dt steps within each
    t = np.empty(traj.size)
    for label in np.unique(traj):
        idx = np.flatnonzero(traj == label)
        t[idx] = np.arange(idx.size) * dt
    names = [str(n) for n in d["trajectory_names"]]
    log = JointLog(t=t, q=d["q"], qd=d["qd"], tau=d["tau"], trajectory=traj)
    X, y, groups, report = inverse_dynamics_from_log(log, window=window, **delays)
    test_ids = np.unique(traj[d["is_test"].astype(bool)])
    is_test = np.isin(groups, test_ids)
    tests = {"all 4 test trajectories": (X[is_test], y[is_test])}
    for label in test_ids:
        sel = groups == label
        name = names[int(label)] if int(label) < len(names) else str(label)
        tests[name] = (X[sel], y[sel])
    train = {"train": (X[~is_test], y[~is_test]), "train_groups": groups[~is_test]}
    return train | {"tests": tests}, report


#: Stäubli TX40 (FIGAROH's example data): motor angles q_m = R q with the
#: reduction ratios on the diagonal and the wrist coupling (motor 6 turns with
#: joint 5), joint torques tau = R^T tau_m, and the calibration offsets of
#: joints 2 and 3 (FIGAROH's Stäubli TX40 identification example)
TX40_RATIOS = (32.0, 32.0, 45.0, -48.0, 45.0, 32.0)
TX40_OFFSET = (0.0, -np.pi / 2, np.pi / 2, 0.0, 0.0, 0.0)
TX40_DT = 2e-4  # 5 kHz


def _tx40_transmission():
    R = np.diag(TX40_RATIOS)
    R[5, 4] = TX40_RATIOS[5]
    return R


def _split_staubli(path, window, every=10, **delays):
    from sklearn_kbm.datasets import inverse_dynamics_from_log, joint_side_log

    path = Path(path)
    qm = np.loadtxt(path / "pos_read_data.csv", delimiter=",", skiprows=1)
    taum = np.loadtxt(path / "curr_data.csv", delimiter=",", skiprows=1)
    t = np.arange(qm.shape[0]) * TX40_DT
    log = joint_side_log(t, qm, taum, _tx40_transmission(), offset=TX40_OFFSET)
    delays.pop("velocity_delay", None)  # positions only: nothing to align
    X, y, groups, report = inverse_dynamics_from_log(
        log, window=window, every=every, **delays
    )
    return _time_split(X, y), report


def _robot(arm, urdf):
    from sklearn_kbm.datasets import load_robot

    return load_robot({"staubli": urdf, "baxter": "baxter_left_arm"}.get(arm, arm))


def _physics(arm, urdf, stribeck_velocity=None):
    """The rigid-body identification of each arm, with friction (and the
    Stribeck levels where the KBM models have them)."""
    from sklearn_kbm.baselines import RigidBodyRegressor

    kw = dict(friction=True, stribeck_velocity=stribeck_velocity)
    if arm == "staubli":
        # motor-side torques: the rotors' inertia and the motors' friction
        # through the transmission (its coupled wrist)
        return RigidBodyRegressor(
            robot=_robot(arm, urdf),
            armature=True,
            transmission=_tx40_transmission(),
            **kw,
        )
    return RigidBodyRegressor(robot=_robot(arm, urdf), **kw)


def run(
    arm,
    data,
    methods,
    n,
    gpr_cap,
    test_every,
    seed=0,
    urdf=None,
    save=None,
    coulomb_velocity=0.0,
    stribeck_velocity=None,
    serial_chain=False,
):
    """Fit and score every method (``sklearn_kbm.experiments.run_log``, the
    runner of ``kbm-bench --log``); ``save(row)`` after each, with each test
    set's scores at the top level of the row."""
    from sklearn_kbm.experiments import log_kbm_params, run_log

    data = dict(data)
    data["tests"] = {
        k: (X[::test_every], y[::test_every]) for k, (X, y) in data["tests"].items()
    }

    def flat(row):
        row = dict(row)
        row.update(row.pop("tests"))
        row |= dict(
            arm=arm,
            # the KBM models' friction: at the motors on the Stäubli
            kbm_friction="motors" if arm == "staubli" else "joints",
            coulomb_velocity=coulomb_velocity,
            stribeck_velocity=stribeck_velocity,
            serial_chain=serial_chain,
            seed=seed,
            uptime=os.popen("uptime").read().strip(),
            commit=os.popen("git rev-parse --short HEAD 2>/dev/null").read().strip(),
        )
        if save is not None:
            save(row)

    needs_urdf = arm in ("panda", "baxter") or urdf is not None
    kbm_params = log_kbm_params(
        # the KBM models' friction at the motors on the Stäubli
        transmission=_tx40_transmission() if arm == "staubli" else None,
        coulomb_velocity=coulomb_velocity,
        stribeck_velocity=stribeck_velocity,
        serial_chain=serial_chain,
    )
    return run_log(
        data,
        methods,
        sizes=(n,),
        caps={"gpr": gpr_cap},
        physics=_physics(arm, urdf, stribeck_velocity) if needs_urdf else None,
        kbm_params=kbm_params,
        seed=seed,
        save=flat,
        log=lambda line: print(
            f"{arm} {line} | uptime {os.popen('uptime').read().strip()}", flush=True
        ),
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--panda")
    ap.add_argument("--baxter")
    ap.add_argument("--staubli", help="the folder of the TX40 CSVs and URDF")
    ap.add_argument("--staubli-window", type=int, default=201)
    ap.add_argument("--methods", default="rigid-body,kbm,semi,gpr")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--gpr-cap", type=int, default=2000)
    ap.add_argument("--window", type=int, default=21)
    ap.add_argument(
        "--coulomb-velocity",
        type=float,
        default=0.0,
        help="KBM's smooth Coulomb switches (rad/s); 0: the sign",
    )
    ap.add_argument(
        "--stribeck-velocity",
        type=float,
        default=None,
        help="a Stribeck term in KBM's friction (rad/s); default none",
    )
    ap.add_argument(
        "--serial-chain",
        action="store_true",
        help="KBM models with serial_chain_columns=True (a serial chain's columns)",
    )
    ap.add_argument(
        "--position-delay",
        type=float,
        default=0.0,
        help="the positions' delay behind the torques (s); delay_scan.py chooses it",
    )
    ap.add_argument(
        "--velocity-delay",
        type=velocity_delay_arg,
        default=0.0,
        help="the logged velocities' delay behind the positions (s) or 'auto'",
    )
    ap.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seed of the training draw (and of GPR's subset and restarts)",
    )
    ap.add_argument("--test-every", type=int, default=1)
    ap.add_argument("--out", default="benchmarks/results/real_logs.json")
    args = ap.parse_args(argv)
    out = Path(args.out)
    results = json.loads(out.read_text()) if out.exists() else []
    for arm, path, split, window in (
        ("panda", args.panda, _split_panda, args.window),
        ("baxter", args.baxter, _split_baxter, args.window),
        ("staubli", args.staubli, _split_staubli, args.staubli_window),
    ):
        if not path:
            continue
        data, report = split(
            path,
            window,
            position_delay=args.position_delay,
            velocity_delay=args.velocity_delay,
        )
        print(f"{arm}: {report}", flush=True)
        urdf = str(Path(path) / "tx40_mdh_modified.urdf") if arm == "staubli" else None

        def save(row, report=report):
            row["filter"] = {
                k: report[k]
                for k in (
                    "rate_hz",
                    "window",
                    "polyorder",
                    "position_delay",
                    "velocity_delay",
                )
            }
            results.append(row)
            out.write_text(json.dumps(results, indent=1, default=str))

        run(
            arm,
            data,
            args.methods.split(","),
            args.n,
            args.gpr_cap,
            args.test_every,
            seed=args.seed,
            urdf=urdf,
            save=save,
            coulomb_velocity=args.coulomb_velocity,
            stribeck_velocity=args.stribeck_velocity,
            serial_chain=args.serial_chain,
        )


if __name__ == "__main__":
    main()
