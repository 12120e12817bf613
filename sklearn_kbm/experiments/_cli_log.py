"""``kbm-bench --log``: the methods on a measured joint log."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._cli_args import jsonable, load_spec
from ._log_runs import (
    DEFAULT_LOG_METHODS,
    LOG_METHODS,
    NEEDS_KINEMATICS,
    log_kbm_params,
)

__all__ = ["LOG_SIZES", "main_log"]

#: Training sizes and GPR caps of ``--log`` per mode.
LOG_SIZES = {
    "full": ((500, 1000, 2000, 5000), {"gpr": 2000}),
    "quick": ((500, 1000), {"gpr": 1000}),
    "tiny": ((60,), {"gpr": 60}),
}


def _transmission(spec, n, parser):
    """``--transmission``: ratios ``"32,32,45"`` or a file of the matrix."""
    from sklearn_kbm._friction import check_transmission

    if not spec:
        return None
    path = Path(spec)
    try:
        if path.suffix == ".npy":
            R = np.load(path)
        elif path.exists():
            R = np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None)
        else:
            R = np.array([float(r) for r in spec.split(",") if r])
        return check_transmission(R, n, what="the log")
    except (OSError, ValueError) as exc:
        parser.error(f"--transmission {spec}: {exc}")


def main_log(args, parser) -> int:
    """``kbm-bench --log``: read, filter, split, run the methods, write the rows."""
    from sklearn_kbm.datasets import inverse_dynamics_from_log, read_joint_log

    from ._log_runs import log_table, run_log, split_log

    mode = "tiny" if args.tiny else "quick" if args.quick else "full"
    sizes, caps = LOG_SIZES[mode]
    caps = dict(caps)
    if args.sizes:
        sizes = tuple(int(k) for k in args.sizes.split(",") if k)
    if args.gpr_max is not None:
        caps["gpr"] = args.gpr_max
    methods = [
        m for m in (args.methods or ",".join(DEFAULT_LOG_METHODS)).split(",") if m
    ]
    bad = [m for m in methods if m not in LOG_METHODS]
    if bad:
        parser.error(
            f"unknown methods {bad} for --log; choose from {', '.join(LOG_METHODS)}"
        )
    log = read_joint_log(args.log)
    X, y, groups, report = inverse_dynamics_from_log(
        log,
        window=args.window,
        every=args.every,
        position_delay=args.position_delay,
        velocity_delay=args.velocity_delay,
    )
    physics = None
    R = _transmission(args.transmission, y.shape[1], parser)
    kbm_params = log_kbm_params(
        transmission=R,
        coulomb_velocity=args.coulomb_velocity,
        stribeck_velocity=args.stribeck_velocity,
        serial_chain=args.serial_chain,
    )
    if args.urdf:
        from sklearn_kbm.baselines import RigidBodyRegressor

        robot = load_spec(args.urdf, "all", parser)
        if robot.n_joints != y.shape[1]:
            parser.error(
                f"the log has {y.shape[1]} joints and --urdf {args.urdf} has "
                f"{robot.n_joints}; give NAME:K or a URDF of the logged joints"
            )
        # with a transmission, the motors' friction and rotor inertia; the
        # Stribeck levels where KBM has them
        physics = RigidBodyRegressor(
            robot=robot,
            friction=True,
            armature=R is not None,
            transmission=R,
            stribeck_velocity=args.stribeck_velocity,
        )
    elif args.methods is None:
        methods = [m for m in methods if m not in NEEDS_KINEMATICS]
    else:
        need = [m for m in methods if m in NEEDS_KINEMATICS]
        if need:
            parser.error(f"{need} need the arm's kinematics: pass --urdf")
    data = split_log(X, y, groups, test_fraction=args.test_fraction)
    n_test = {k: len(v[1]) for k, v in data["tests"].items()}
    print(
        f"{args.log}: {report['n_trajectories']} trajectories at "
        f"{report['rate_hz']:.4g} Hz, window {report['window']}, delays "
        f"{1e3 * report['position_delay']:.3g} ms (positions), "
        f"{1e3 * report['velocity_delay']:.3g} ms (velocities), {len(y)} rows; "
        f"{len(data['train'][1])} train, tests {n_test}",
        flush=True,
    )
    if args.export_urdf:
        return _export_urdf(args, data, sizes, R)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {"log": str(args.log), "filter": report, "rows": []}

    def save(row):
        results["rows"].append(row)
        (out / "log_results.json").write_text(json.dumps(jsonable(results), indent=1))

    rows = run_log(
        data,
        methods,
        sizes=sizes,
        caps=caps,
        physics=physics,
        kbm_params=kbm_params,
        seed=args.seed,
        save=save,
        log=(lambda line: None) if args.quiet else print,
    )
    print(log_table(rows))
    print(f"wrote {out / 'log_results.json'}")
    return 0


def _export_urdf(args, data, sizes, R) -> int:
    """``--export-urdf OUT``: the factored chain of the training rows (the
    largest training size at most), its URDF, and its test nMSE per joint."""
    import numpy as np

    from sklearn_kbm import KBMChainDynamics
    from sklearn_kbm.metrics import normalized_mean_squared_error

    X, y = data["train"]
    rng = np.random.default_rng(args.seed)
    m = min(max(sizes), len(X))
    rows = np.sort(rng.choice(len(X), m, replace=False))
    model = KBMChainDynamics(
        friction=True,
        coulomb_velocity=args.coulomb_velocity,
        stribeck_velocity=args.stribeck_velocity,
        transmission=R,
        random_state=args.seed,
    ).fit(X[rows], y[rows])
    model.to_urdf(args.export_urdf)
    print(
        f"the factored chain of {m} rows: links' masses "
        f"{np.array2string(model.link_mass_, precision=3)} kg; fit cost "
        f"{model.cost_:.4g} (unconstrained {model.unconstrained_cost_:.4g})"
    )
    for name, (Xt, yt) in data["tests"].items():
        err = normalized_mean_squared_error(
            yt, model.predict(Xt), multioutput="raw_values"
        )
        print(f"test {name}: nMSE {err.mean():.4g} per joint {np.round(err, 4)}")
    print(f"wrote {args.export_urdf}")
    return 0
