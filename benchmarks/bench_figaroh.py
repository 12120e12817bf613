"""FIGAROH's identification against the package's models on the measured logs
that have a URDF (issue 43).

Needs FIGAROH (``pip install "sklearn_kbm[figaroh]"``, an optional dependency of
the benchmarks only). Three parts:

1. ``--staubli DIR``: FIGAROH's Stäubli TX40 example (``_figaroh_rows.py``:
   the example's conversion through FIGAROH's ``BaseIdentification``: coupled
   wrist, offsets, median + 100 Hz Butterworth on positions, gradient
   derivatives, decimation by 10, 58 base parameters, weighted least
   squares), identified on the first 70 % of the log, scored on the last
   30 % (per-joint nMSE against the 5 kHz joint torque): as shipped
   (FIGAROH 1.0.2 never adds the example's wrist-coupling terms) and with
   them (``Iam6``, ``fvm6``, ``fsm6``).
2. With that one conversion (FIGAROH's filtered joint states and joint
   torques: training rows its decimated ones, test rows its 5 kHz ones on the
   last 30 %), the package's rows on the same samples: ``RigidBodyRegressor``
   with the URDF, friction and rotor inertia at the motors (the coupled
   wrist's transmission), with and without the Stribeck levels at 30 rad/s
   (the package's best on this log, ``stribeck_scan.py``);
   ``KBMChainDynamics`` (no URDF; the same friction at the motors);
   GPR per joint (``make_gpr``, one restart, at most ``--gpr-cap`` = 1000
   samples: at 2000 its fit took 51 min on this log, ``real_logs.json``);
   and ``figaroh_log_row`` (FIGAROH's regression on those rows, with the
   coupling terms). Scores: nMSE per joint, mean over all joints, mean over
   joints 1-4 and 6 (joint 5's test torque nearly cancels in this
   conversion: its nMSE hangs on it).
3. ``--panda PATH``: FIGAROH's identification (``figaroh_log_row``: its
   regressor with friction, rotor inertia and offsets, base parameters,
   weighted least squares) with example-robot-data's Panda URDF, on the rows
   and split of ``bench_real_logs.py``'s Panda rows (Savitzky-Golay window
   21, the first 70 % trains: 2000 samples drawn with seed 0 as
   ``run_log`` draws them; the last 30 % tests).

Run (37 min on 2 cores under load 4-8, 28 of them GPR's fit; ``--methods
rigid,kbm`` leaves GPR out)::

    nice -n 10 python benchmarks/bench_figaroh.py \\
        --staubli ../shared/data/real/staubli_tx40 \\
        --panda ../shared/data/real/panda_gaz2019.npz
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

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _figaroh_rows import (  # noqa: E402
    figaroh_log_row,
    nmse,
    tx40_figaroh,
    tx40_transmission,
)

#: the reference numbers of issue 43 (FIGAROH 1.0.2, same split)
ISSUE_43 = {"as shipped": 2.96, "with coupling": 0.70}


def _summary(per):
    per = np.asarray(per, float)
    out = dict(nmse_per_joint=per.round(4).tolist(), nmse=round(float(per.mean()), 4))
    if per.size == 6:
        out["nmse_joints_12346"] = round(float(per[[0, 1, 2, 3, 5]].mean()), 4)
    return out


_SINK = []  # callables called with each finished row (main's save)


def _print(row):
    for save in _SINK:
        save(row)
    per = " ".join(f"{v:.3g}" for v in row["nmse_per_joint"])
    extra = (
        f"  1-4,6: {row['nmse_joints_12346']:.3g}" if "nmse_joints_12346" in row else ""
    )
    print(
        f"{row['log']:<8} {row['method']:<34} n={row['n_train']:<6} "
        f"fit {row['fit_s']:>7.1f} s  nMSE {row['nmse']:.3g}{extra}  [{per}]",
        flush=True,
    )


def staubli_rows(log_dir, *, gpr_cap=2000, seed=0, methods=None):
    """Parts 1 and 2 on the TX40 log."""
    from sklearn_kbm import KBMChainDynamics
    from sklearn_kbm.baselines import RigidBodyRegressor, make_gpr
    from sklearn_kbm.datasets import load_robot

    rows = []
    shared = None
    for coupling, label in ((False, "as shipped"), (True, "with coupling")):
        t0 = time.perf_counter()
        r = tx40_figaroh(log_dir, coupling=coupling)
        row = dict(
            log="staubli",
            method=f"figaroh example ({label})",
            n_train=int(r["train_decimated"][0].shape[0]),
            fit_s=round(time.perf_counter() - t0, 1),
            n_base=r["n_base"],
            issue_43=ISSUE_43[label],
            **_summary(r["nmse_per_joint"]),
        )
        row["vs_issue_43"] = round(row["nmse"] / ISSUE_43[label] - 1, 4)
        rows.append(row)
        _print(row)
        if coupling:
            shared = r
    Xtr, ytr = shared["train_decimated"]
    Xte, yte = shared["test"]
    urdf = str(Path(log_dir) / "tx40_mdh_modified.urdf")
    R = tx40_transmission()
    robot = load_robot(urdf)
    candidates = {
        "rigid-body (motors, Stribeck 30)": lambda: RigidBodyRegressor(
            robot=robot,
            friction=True,
            armature=True,
            transmission=R,
            stribeck_velocity=30.0,
        ),
        "rigid-body (motors)": lambda: RigidBodyRegressor(
            robot=robot, friction=True, armature=True, transmission=R
        ),
        "kbm-factored (motors, Stribeck 30)": lambda: KBMChainDynamics(
            friction=True,
            transmission=R,
            stribeck_velocity=30.0,
            random_state=seed,
        ),
        "gpr per joint": lambda: make_gpr(
            Xtr.shape[1], n_restarts_optimizer=1, per_output=True, random_state=seed
        ),
    }
    for name, make in candidates.items():
        if methods and not any(name.startswith(m) for m in methods):
            continue
        pick = np.arange(Xtr.shape[0])
        if name.startswith("gpr") and pick.size > gpr_cap:
            rng = np.random.default_rng(seed)
            pick = np.sort(rng.choice(pick, gpr_cap, replace=False))
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = make().fit(Xtr[pick], ytr[pick])
            pred = model.predict(Xte)
        row = dict(
            log="staubli",
            method=name,
            conversion="figaroh (with coupling)",
            n_train=int(pick.size),
            capped=bool(pick.size < Xtr.shape[0]),
            fit_s=round(time.perf_counter() - t0, 1),
            **_summary(nmse(pred, yte)),
        )
        rows.append(row)
        _print(row)
    t0 = time.perf_counter()
    pred = figaroh_log_row(Xtr, ytr, Xte, urdf, coupling="tx40")
    row = dict(
        log="staubli",
        method="figaroh_log_row (with coupling)",
        conversion="figaroh (with coupling)",
        n_train=int(Xtr.shape[0]),
        fit_s=round(time.perf_counter() - t0, 1),
        **_summary(nmse(pred, yte)),
    )
    rows.append(row)
    _print(row)
    return rows


def conversion_rows(log_dir, *, seed=0):
    """Part 4 (``--conversion-check``): where the two conversions differ.

    The identification with friction at the motors (no Stribeck) and
    FIGAROH's (``figaroh_log_row``, with the coupling) on FIGAROH's conversion
    scored on its decimated test rows (the test torque low-passed at 250 Hz as
    the training torque is), and on the package's conversion of
    ``bench_real_logs.py --staubli`` (``joint_side_log``, Savitzky-Golay 201
    at 5 kHz, every 10th sample, 2000 random training rows of the first 70 %):
    scored on its own test rows and on FIGAROH's 5 kHz ones.
    """
    from scipy import signal

    from sklearn_kbm.baselines import RigidBodyRegressor
    from sklearn_kbm.datasets import (
        inverse_dynamics_from_log,
        joint_side_log,
        load_robot,
    )

    fig = tx40_figaroh(log_dir, coupling=True)
    Xtr, ytr = fig["train_decimated"]
    Xte, yte = fig["test"]
    dec = lambda a: signal.decimate(a, q=10, axis=0, zero_phase=True)  # noqa: E731
    Xte_d, yte_d = dec(Xte), dec(yte)
    # the package's conversion (bench_real_logs.py's _split_staubli)
    qm = np.loadtxt(Path(log_dir) / "pos_read_data.csv", delimiter=",", skiprows=1)
    taum = np.loadtxt(Path(log_dir) / "curr_data.csv", delimiter=",", skiprows=1)
    t = np.arange(qm.shape[0]) / 5000.0
    offset = (0.0, -np.pi / 2, np.pi / 2, 0.0, 0.0, 0.0)
    log = joint_side_log(t, qm, taum, tx40_transmission(), offset=offset)
    X, y, _, _ = inverse_dynamics_from_log(log, window=201, every=10)
    cut = int(0.7 * X.shape[0])
    pick = np.sort(np.random.default_rng(seed).choice(cut, 2000, replace=False))
    own = dict(train=(X[:cut][pick], y[:cut][pick]), test=(X[cut:], y[cut:]))
    urdf = str(Path(log_dir) / "tx40_mdh_modified.urdf")
    robot = load_robot(urdf)

    def rigid(Xa, ya):
        return RigidBodyRegressor(
            robot=robot, friction=True, armature=True, transmission=tx40_transmission()
        ).fit(Xa, ya)

    cases = [
        ("figaroh", "figaroh 5 kHz", "rigid-body (motors)", Xtr, ytr, Xte, yte),
        ("figaroh", "figaroh decimated", "rigid-body (motors)", Xtr, ytr, Xte_d, yte_d),
        ("package", "package", "rigid-body (motors)", *own["train"], *own["test"]),
        ("package", "figaroh 5 kHz", "rigid-body (motors)", *own["train"], Xte, yte),
        ("figaroh", "figaroh decimated", "figaroh_log_row", Xtr, ytr, Xte_d, yte_d),
        ("package", "package", "figaroh_log_row", *own["train"], *own["test"]),
    ]
    rows = []
    for train_conv, test_conv, method, Xa, ya, Xb, yb in cases:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if method == "figaroh_log_row":
                pred = figaroh_log_row(Xa, ya, Xb, urdf, coupling="tx40")
            else:
                pred = rigid(Xa, ya).predict(Xb)
        row = dict(
            log="staubli",
            method=f"{method} [train {train_conv} / test {test_conv}]",
            part="conversion check",
            n_train=int(Xa.shape[0]),
            n_test=int(Xb.shape[0]),
            fit_s=round(time.perf_counter() - t0, 1),
            test_torque_std=np.std(yb, axis=0).round(3).tolist(),
            **_summary(nmse(pred, yb)),
        )
        rows.append(row)
        _print(row)
    return rows


def panda_rows(path, *, n=2000, seed=0, window=21):
    """Part 3: FIGAROH on the Panda log's rows of ``bench_real_logs.py``."""
    from sklearn_kbm.datasets import (
        example_robot_data_dir,
        inverse_dynamics_from_log,
        read_joint_log,
    )

    X, y, _, _ = inverse_dynamics_from_log(read_joint_log(path), window=window)
    cut = int(0.7 * X.shape[0])
    Xtr, ytr, Xte, yte = X[:cut], y[:cut], X[cut:], y[cut:]
    pick = np.sort(np.random.default_rng(seed).choice(cut, min(n, cut), replace=False))
    urdf = example_robot_data_dir() / "panda_description/urdf/panda.urdf"
    joints = [f"panda_joint{i}" for i in range(1, 8)]
    rows = []
    for wls in (True, False):
        t0 = time.perf_counter()
        pred = figaroh_log_row(Xtr[pick], ytr[pick], Xte, urdf, joints=joints, wls=wls)
        row = dict(
            log="panda",
            method=f"figaroh ({'wls' if wls else 'ols'})",
            conversion="bench_real_logs (Savitzky-Golay 21)",
            n_train=int(pick.size),
            fit_s=round(time.perf_counter() - t0, 1),
            urdf="example-robot-data panda.urdf",
            **_summary(nmse(pred, yte)),
        )
        rows.append(row)
        _print(row)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--staubli", help="the folder of the TX40 CSVs and URDF")
    ap.add_argument("--panda", help="panda_gaz2019.npz")
    ap.add_argument(
        "--gpr-cap",
        type=int,
        default=1000,
        help="GPR per joint: at most this many training samples (random)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--methods", default=None, help="comma-separated prefixes of part 2's rows"
    )
    ap.add_argument(
        "--conversion-check",
        action="store_true",
        help="part 4: the TX40 identification on both conversions",
    )
    ap.add_argument(
        "--skip-models",
        action="store_true",
        help="TX40: only FIGAROH's example (parts 1, 4), not part 2's models",
    )
    ap.add_argument("--out", default="benchmarks/results/figaroh.json")
    args = ap.parse_args(argv)
    from importlib.metadata import version

    import figaroh  # noqa: F401  (fails early without the optional dependency)

    meta = dict(
        figaroh=version("figaroh"),
        pin=version("pin"),
        commit=os.popen("git rev-parse --short HEAD 2>/dev/null").read().strip(),
    )
    out = Path(args.out)
    # rows of an earlier run that this one redoes are replaced (by log and
    # method), the others kept; each row is written when it is done
    results = json.loads(out.read_text()) if out.exists() else []

    def save(row):
        row.update(meta, uptime=os.popen("uptime").read().strip())
        key = (row["log"], row["method"])
        results[:] = [r for r in results if (r["log"], r["method"]) != key]
        results.append(row)
        out.write_text(json.dumps(results, indent=1))

    _SINK.append(save)
    rows = []
    if args.staubli:
        methods = args.methods.split(",") if args.methods else None
        rows += staubli_rows(
            args.staubli,
            gpr_cap=args.gpr_cap,
            seed=args.seed,
            methods=["none"] if args.skip_models else methods,
        )
        if args.conversion_check:
            rows += conversion_rows(args.staubli, seed=args.seed)
    if args.panda:
        rows += panda_rows(args.panda, seed=args.seed)
    print(f"{len(rows)} rows written to {out}")


if __name__ == "__main__":
    main()
