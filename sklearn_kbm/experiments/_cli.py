"""``kbm-bench``: the paper's experiments and the baselines, in numbers and figures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ._methods import METHODS
from ._suite import Config, run_suite

__all__ = ["main", "summary_table"]


def summary_table(results) -> str:
    """The comparison table as text."""
    rows = [r for r in results["rows"] if r["experiment"] == "table"]
    methods = list(dict.fromkeys(r["method"] for r in rows))
    head = f"{'method':<16}{'n':>6}  {'nMSE 0% int':>12}{'0% ext':>10}{'5% int':>10}{'5% ext':>10}{'fit s':>9}{'pred s/sample':>15}"
    lines = [head, "-" * len(head)]

    def get(m, noise, region):
        return next(
            r
            for r in rows
            if r["method"] == m and r["noise"] == noise and r["region"] == region
        )

    for m in methods:
        a, b = get(m, 0.0, "interpolation"), get(m, 0.0, "extrapolation")
        c, d = get(m, 0.05, "interpolation"), get(m, 0.05, "extrapolation")
        lines.append(
            f"{m:<16}{a['n_train']:>6}  {a['nmse']:>12.2e}{b['nmse']:>10.2e}{c['nmse']:>10.2e}"
            f"{d['nmse']:>10.2e}{c['fit_seconds']:>9.2f}{c['predict_seconds_per_sample']:>15.2e}"
        )
    need = results["meta"]["table"]["samples_to_target"]
    tgt = results["meta"]["table"]["target_nmse"]
    lines.append("")
    lines.append(
        f"samples to reach nMSE <= {tgt} at 5 % noise (Fig. 2 sizes): "
        + ", ".join(
            f"{m}: {v if v is not None else 'not reached'}" for m, v in need.items()
        )
    )
    return "\n".join(lines)


def _jsonable(o):
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, float) and not np.isfinite(o):
        return None
    return o


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="kbm-bench",
        description="Reproduce the KBM paper's experiments (Sec. IV) on a robot and "
        "compare KBM with GPR, LWPR and the rigid-body oracle.",
    )
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="reduced sizes (minutes)")
    mode.add_argument("--tiny", action="store_true", help="seconds; for tests")
    parser.add_argument("--out", default="bench-out", help="output folder")
    parser.add_argument("--robot", default="puma560", help="a load_robot name")
    parser.add_argument("--n-joints", type=int, default=4)
    parser.add_argument(
        "--methods",
        default=",".join(METHODS),
        help="comma-separated subset of " + ",".join(METHODS),
    )
    args = parser.parse_args(argv)

    from sklearn_kbm.datasets import load_robot

    from ._plots import plot_all

    cfg = (
        Config.tiny_config()
        if args.tiny
        else Config.quick_config()
        if args.quick
        else Config.full_config()
    )
    cfg.methods = tuple(m for m in args.methods.split(",") if m)
    bad = [m for m in cfg.methods if m not in METHODS]
    if bad:
        parser.error(f"unknown methods {bad}; choose from {METHODS}")
    robot = load_robot(args.robot, n_joints=args.n_joints)
    results = run_suite(robot, cfg)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(_jsonable(results), indent=1))
    plot_all(results, out)
    print(summary_table(results))
    print(
        f"\nwrote {out / 'results.json'} and 5 figures in {out}/ "
        f"({results['meta']['total_seconds']:.0f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
