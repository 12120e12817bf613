"""Markdown tables of a ``kbm-bench`` run, for ``benchmarks/README.md``.

Every number is read from the run's ``results.json``; nothing is typed in.

Run: ``python benchmarks/readme_tables.py benchmarks/results/results.json``.
"""

import argparse
import json


def _rows(res, robot, **match):
    return [
        r
        for r in res["rows"]
        if r["robot"] == robot and all(r.get(k) == v for k, v in match.items())
    ]


def _one(rows, **match):
    """The row with every ``key == value`` of ``match``."""
    return next(r for r in rows if all(r[k] == v for k, v in match.items()))


def _cov(r):
    cov = r.get("coverage95")
    return f"{min(cov):.2f}" if cov else "-"


def table(res, robot, noise):
    """Comparison table of one robot at one noise level."""
    rows = _rows(res, robot, experiment="table", noise=noise)
    out = [
        "| method | n | nMSE int | nMSE ext | worst joint (ext) | RMSE/σ ext "
        "| cov95 int | cov95 ext | fit s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    sizes = sorted({r["n_requested"] for r in rows})
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for n in sizes:
        for m in methods:
            i = _one(rows, method=m, n_requested=n, region="interpolation")
            e = _one(rows, method=m, n_requested=n, region="extrapolation")
            star = "*" if i["n_train"] < n else ""
            ros = f"{max(e['rmse_over_sigma']):.2f}" if "rmse_over_sigma" in e else "-"
            out.append(
                f"| {m} | {i['n_train']}{star} | {i['nmse']:.2e} | {e['nmse']:.2e} "
                f"| {e['worst_joint'] + 1}: {e['worst_joint_nmse']:.1e} | {ros} "
                f"| {_cov(i)} | {_cov(e)} | {i['fit_seconds']:.1f} |"
            )
    return "\n".join(out)


def fig3(res, robot):
    """nMSE against the noise level (interpolation / extrapolation)."""
    rows = _rows(res, robot, experiment="fig3")
    levels = sorted({r["noise"] for r in rows})
    methods = list(dict.fromkeys(r["method"] for r in rows))
    out = [
        "| method | n | " + " | ".join(f"{100 * lv:.0f} %" for lv in levels) + " |",
        "|---|---|" + "---|" * len(levels),
    ]
    for m in methods:
        cells, n = [], None
        for lv in levels:
            i = _one(rows, method=m, noise=lv, region="interpolation")
            e = _one(rows, method=m, noise=lv, region="extrapolation")
            n = i["n_train"]
            cells.append(f"{i['nmse']:.1e} / {e['nmse']:.1e}")
        out.append(f"| {m} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def fig2(res, robot):
    """Learning curves: nMSE (whole circle, 5 %) per training size."""
    rows = _rows(res, robot, experiment="fig2")
    sizes = sorted({r["n_train"] for r in rows})
    methods = list(dict.fromkeys(r["method"] for r in rows))
    out = [
        "| method | " + " | ".join(str(n) for n in sizes) + " |",
        "|---|" + "---|" * len(sizes),
    ]
    for m in methods:
        cells = []
        for n in sizes:
            r = next((r for r in rows if r["method"] == m and r["n_train"] == n), None)
            cells.append(f"{r['nmse']:.1e}" if r else "-")
        out.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    args = ap.parse_args()
    with open(args.results) as fh:
        res = json.load(fh)
    for robot, meta in res["meta"]["robots"].items():
        print(f"### {robot} ({meta['n_joints']} joints), {meta['total_seconds']:.0f} s")
        print()
        print("Comparison table, 5 % noise (train ±45°; ext: the 16x region):")
        print()
        print(table(res, robot, 0.05))
        print()
        print("Noise-free:")
        print()
        print(table(res, robot, 0.0))
        print()
        print("Fig. 3, nMSE interpolation / extrapolation against the noise level:")
        print()
        print(fig3(res, robot))
        print()
        print("Fig. 2, learning curves (whole circle, 5 % noise), nMSE:")
        print()
        print(fig2(res, robot))
        print()
        print("warnings caught:", meta.get("warnings"))
        print()
    print(f"total: {res['meta']['total_seconds']:.0f} s")


if __name__ == "__main__":
    main()
