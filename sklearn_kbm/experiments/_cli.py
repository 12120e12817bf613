"""``kbm-bench``: the paper's experiments and the baselines, in numbers and figures."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ._cli_args import jsonable, load_spec, velocity_delay
from ._cli_log import main_log
from ._log_runs import DEFAULT_LOG_METHODS, LOG_METHODS
from ._methods import DEFAULT_METHODS, METHODS
from ._seven import SEVEN_DEFAULT, SEVEN_METHODS, run_seven, seven_table
from ._suite import Config, run_suite

#: Robots of this many joints or more get the 7-joint table.
SEVEN_JOINTS_MIN = 7

#: Sizes and caps of the 7-joint table per mode.
SEVEN_SIZES = {
    "full": ((1000, 2000), {"gpr": 1000}),
    "quick": ((1000,), {"gpr": 1000}),
    "tiny": ((20,), {"gpr": 20}),
}

__all__ = ["main", "summary_table"]

#: A joint "dominates" a row's mean nMSE when it holds more than this share.
DOMINANT_SHARE = 0.5


def _fmt_cov(r):
    cov = r.get("coverage95")
    return f"{min(cov):.2f}" if cov else "-"


def summary_table(results, robot=None) -> str:
    """The comparison table of one robot (the first by default) as text.

    One line per method and training-set size: nMSE (mean over joints) at 0 %
    and 5 % noise in both regions, the worst joint's nMSE and RMSE / sigma on
    the 5 % extrapolation test, the lowest per-joint coverage of the 95 %
    intervals (where the method predicts a std), and the fit time at 5 %.

    Parameters
    ----------
    results : dict
        Results of ``kbm-bench`` (its ``results.json``): ``"rows"``, the rows
        of :func:`run_suite` of every robot, and ``"meta"``, with
        ``"robots"`` mapping each robot's name to its :func:`run_suite`
        ``"meta"``.
    robot : str, optional
        Name of the robot; default the robot of the first table row.

    Returns
    -------
    table : str
        The table, its legend, notes on capped methods and dominant joints,
        and the samples each method needs to reach the target nMSE.
    """
    rows = [r for r in results["rows"] if r["experiment"] == "table"]
    robot = robot or rows[0]["robot"]
    rows = [r for r in rows if r["robot"] == robot]
    meta = results["meta"]["robots"][robot]

    def get(m, n, noise, region):
        return next(
            r
            for r in rows
            if r["method"] == m
            and r["n_requested"] == n
            and r["noise"] == noise
            and r["region"] == region
        )

    head = (
        f"{'method':<24}{'n':>6}{'0% int':>10}{'0% ext':>10}{'5% int':>10}"
        f"{'5% ext':>10}{'worst j':>9}{'RMSE/s':>8}{'cov int':>8}{'cov ext':>8}"
        f"{'fit s':>8}"
    )
    lines = [f"{robot} ({meta['n_joints']} joints): nMSE on noise-free tests", head]
    lines.append("-" * len(head))
    notes = []
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for n in dict.fromkeys(r["n_requested"] for r in rows):
        for m in methods:
            a, b = get(m, n, 0.0, "interpolation"), get(m, n, 0.0, "extrapolation")
            c, d = get(m, n, 0.05, "interpolation"), get(m, n, 0.05, "extrapolation")
            star = "*" if c["n_train"] < n else " "
            lines.append(
                f"{m:<24}{c['n_train']:>5}{star}{a['nmse']:>10.2e}{b['nmse']:>10.2e}"
                f"{c['nmse']:>10.2e}{d['nmse']:>10.2e}"
                f"{d['worst_joint'] + 1:>3}:{d['worst_joint_nmse']:>5.0e}"
                f"{max(d['rmse_over_sigma']):>8.2f}{_fmt_cov(c):>8}{_fmt_cov(d):>8}"
                f"{c['fit_seconds']:>8.1f}"
            )
            for r in (c, d):
                share = r["worst_joint_nmse"] / (len(r["nmse_per_joint"]) * r["nmse"])
                if share > DOMINANT_SHARE and r["nmse"] > 1e-6:
                    notes.append(
                        f"{m} at n={r['n_train']}, 5 % {r['region']}: joint "
                        f"{r['worst_joint'] + 1} holds {100 * share:.0f} % of the mean nMSE"
                    )
        lines.append("")
    capped = sorted(
        {(r["method"], r["n_train"]) for r in rows if r["n_train"] < r["n_requested"]}
    )
    lines.append(
        "worst j: joint with the largest nMSE (5 % extrapolation) and its nMSE; RMSE/s: "
        "largest joint RMSE / noise std (5 % extrapolation); cov: lowest joint "
        "coverage of the 95 % intervals on noisy tests (5 %)."
    )
    if capped:
        caps = {}
        for m, k in capped:
            caps[m] = max(caps.get(m, 0), k)
        lines.append(
            "* fewer samples than the row's size: "
            + ", ".join(f"{m} stops at {k}" for m, k in caps.items())
            + " in this run."
        )
    lines += notes[:12]
    need = meta["table"]["samples_to_target"]
    lines.append(
        f"samples to reach nMSE <= {meta['table']['target_nmse']} at 5 % noise "
        "(learning curves): "
        + ", ".join(
            f"{m}: {v if v is not None else 'not reached'}" for m, v in need.items()
        )
    )
    return "\n".join(lines)


def _parser():
    parser = argparse.ArgumentParser(
        prog="kbm-bench",
        description="Reproduce the KBM paper's experiments (Sec. IV) on one or more "
        "robots and compare KBM with GPR (one per joint), LWPR and the rigid-body "
        "oracle at equal samples.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--quick", action="store_true", help="reduced sizes, GPR stops at 500 samples"
    )
    mode.add_argument("--tiny", action="store_true", help="seconds; for tests")
    parser.add_argument("--out", default="bench-out", help="output folder")
    parser.add_argument(
        "--robot",
        default="puma560",
        help="comma-separated load_robot names, e.g. puma560,ur5,panda; NAME:K "
        "gives that robot K joints (NAME:all every joint, e.g. panda:all,xarm7:all)",
    )
    parser.add_argument(
        "--n-joints",
        default="4",
        help="joints of every robot without its own :K (an integer or 'all'); "
        f"robots of {SEVEN_JOINTS_MIN} or more joints get the 7-joint table "
        "(KBM Lagrangian Bayesian, GPR per joint capped, the rigid-body oracle)",
    )
    parser.add_argument(
        "--methods",
        default=None,
        help="comma-separated subset of "
        + ",".join(METHODS)
        + "; default: "
        + ",".join(DEFAULT_METHODS)
        + " (with --log: a subset of "
        + ",".join(LOG_METHODS)
        + ", default "
        + ",".join(DEFAULT_LOG_METHODS)
        + ")",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of every data set")
    parser.add_argument(
        "--gpr-max",
        type=int,
        default=None,
        help="largest GPR training set in every experiment (overrides the mode's caps)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    logs = parser.add_argument_group(
        "a measured log",
        "kbm-bench --log PATH [--urdf ARM] compares the methods on your robot's "
        "log instead of the paper's experiments (user guide: Your robot's log)",
    )
    logs.add_argument(
        "--log",
        help="a joint log: .npz, .csv or a ROS bag (sklearn_kbm.datasets.read_joint_log)",
    )
    logs.add_argument(
        "--urdf",
        help="the logged arm, for the rigid-body identification and the "
        "semi-parametric model: a URDF path or a load_robot name (NAME:K, its "
        "first K joints)",
    )
    logs.add_argument(
        "--transmission",
        help="friction at the motors through R (q_motor = R q): comma-separated "
        "reduction ratios, or a .npy or text file of the n x n matrix R",
    )
    logs.add_argument(
        "--coulomb-velocity",
        type=float,
        default=0.0,
        help="velocity scale (rad/s) of KBM's smooth Coulomb switches (default 0: "
        "the sign of the velocity); about twice the velocity noise of the log",
    )
    logs.add_argument(
        "--stribeck-velocity",
        type=float,
        default=None,
        help="velocity scale (rad/s) of a Stribeck term in the friction of KBM "
        "and of the identification (default: none)",
    )
    logs.add_argument(
        "--serial-chain",
        action="store_true",
        help="KBM models keep only the columns a serial chain's inertia matrix "
        "can have (serial_chain_columns=True; 49,374 of 134,022 parameters at 7 joints)",
    )
    logs.add_argument(
        "--window",
        type=int,
        default=None,
        help="derivative filter window in samples (default about 20 ms)",
    )
    logs.add_argument(
        "--every", type=int, default=1, help="keep every k-th filtered sample"
    )
    logs.add_argument(
        "--position-delay",
        type=float,
        default=0.0,
        help="seconds the logged positions lag the torques (choose it on held-out "
        "trajectories)",
    )
    logs.add_argument(
        "--velocity-delay",
        type=velocity_delay,
        default=0.0,
        help="seconds the logged velocities lag the positions, or 'auto' "
        "(measured by estimate_velocity_delay)",
    )
    logs.add_argument(
        "--sizes",
        default=None,
        help="comma-separated training sizes (default 500,1000,2000,5000; "
        "--quick 500,1000; --tiny 60)",
    )
    logs.add_argument(
        "--export-urdf",
        metavar="OUT",
        default=None,
        help="fit the factored chain (physically consistent, friction on) to "
        "the training rows, write its URDF to OUT and report its test nMSE "
        "instead of the comparison",
    )
    logs.add_argument(
        "--test-fraction",
        type=float,
        default=0.3,
        help="share of the rows that test: the last in time, or the last trajectories",
    )
    return parser


def main(argv=None) -> int:
    """Entry point of ``kbm-bench``: run the suite, write results and figures.

    Runs :func:`run_suite` on every requested robot with the full, quick
    (``--quick``) or tiny (``--tiny``) :class:`Config`, writes
    ``results.json`` and the figures of each robot under ``--out``, and
    prints each robot's :func:`summary_table`. ``kbm-bench --help`` lists
    the options.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments; default ``sys.argv[1:]``.

    Returns
    -------
    status : int
        The exit status, 0 (argument errors exit through ``argparse``).
    """
    parser = _parser()
    args = parser.parse_args(argv)
    if args.log:
        return main_log(args, parser)

    from ._plots import plot_all

    cfg = (
        Config.tiny_config()
        if args.tiny
        else Config.quick_config()
        if args.quick
        else Config.full_config()
    )
    cfg.methods = tuple(
        m for m in (args.methods or ",".join(DEFAULT_METHODS)).split(",") if m
    )
    cfg.seed = args.seed
    if args.gpr_max is not None:
        for caps in (cfg.caps, cfg.table_caps):
            caps["gpr"] = caps["gpr-shared"] = args.gpr_max
    bad = [m for m in cfg.methods if m not in METHODS]
    if bad:
        parser.error(f"unknown methods {bad}; choose from {', '.join(METHODS)}")
    robots = [
        load_spec(spec, args.n_joints, parser) for spec in args.robot.split(",") if spec
    ]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = {"rows": [], "meta": {"robots": {}}}
    seven = [r for r in robots if r.n_joints >= SEVEN_JOINTS_MIN]
    robots = [r for r in robots if r.n_joints < SEVEN_JOINTS_MIN]
    if seven:
        results["seven"] = []
        sizes, caps = SEVEN_SIZES[
            "tiny" if args.tiny else "quick" if args.quick else "full"
        ]
        caps = dict(caps)
        if args.gpr_max is not None:
            caps["gpr"] = args.gpr_max
        methods = list(SEVEN_DEFAULT)
        if args.methods:  # those of the named methods that the table knows
            methods = [m for m in cfg.methods if m in SEVEN_METHODS] or methods
        for robot in seven:
            results["seven"] += run_seven(
                robot,
                sizes=sizes,
                methods=methods,
                caps=caps,
                seed=args.seed,
                log=(lambda line: None) if args.quiet else print,
            )
            results["meta"]["total_seconds"] = time.perf_counter() - t0
            (out / "results.json").write_text(json.dumps(jsonable(results), indent=1))
        print(seven_table(results["seven"]))
        print()
    for robot in robots:
        progress = None
        if args.quiet:
            from tqdm.auto import tqdm

            progress = tqdm(disable=True)
        res = run_suite(robot, cfg, progress=progress)
        results["rows"] += res["rows"]
        results["meta"]["robots"][robot.name] = res["meta"]
        plot_all(results, out / robot.name, robot=robot.name)
        # written after every robot: a long run that is stopped keeps them
        results["meta"]["total_seconds"] = time.perf_counter() - t0
        (out / "results.json").write_text(json.dumps(jsonable(results), indent=1))
    for robot in robots:
        print(summary_table(results, robot.name))
        print()
    if "total_seconds" not in results["meta"]:
        results["meta"]["total_seconds"] = time.perf_counter() - t0
    print(
        f"wrote {out / 'results.json'} and the figures in {out}/<robot>/ "
        f"({results['meta']['total_seconds']:.0f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
