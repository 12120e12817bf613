"""One figure per experiment, from the rows of results.json."""

from __future__ import annotations

import numpy as np

from ._methods import METHODS

__all__ = ["plot_all"]

_STYLE = {
    "kbm-paper-ridge": dict(color="C0", marker="o", ls=":"),
    "kbm-paper-bayesian": dict(color="C0", marker="o", ls="-"),
    "kbm-paper-sparse": dict(color="C9", marker="o", ls="--"),
    "kbm-lagrangian-ridge": dict(color="C3", marker="s", ls=":"),
    "kbm-lagrangian-bayesian": dict(color="C3", marker="s", ls="-"),
    "kbm-lagrangian-sparse": dict(color="C6", marker="s", ls="--"),
    "kbm-chain-ridge": dict(color="C4", marker="D", ls=":"),
    "kbm-chain-bayesian": dict(color="C4", marker="D", ls="-"),
    "kbm-chain-sparse": dict(color="C5", marker="D", ls="--"),
    "kbm-factored": dict(color="C6", marker="*", ls="-"),
    "gpr": dict(color="C2", marker="^", ls="-"),
    "gpr-shared": dict(color="C8", marker="^", ls=":"),
    "lwpr": dict(color="C1", marker="v", ls="-"),
    "rigid-body": dict(color="k", marker="x", ls="-"),
    "delan": dict(color="C7", marker="P", ls="-"),
}


def _rows(results, experiment, robot):
    return [
        r
        for r in results["rows"]
        if r["experiment"] == experiment and r.get("robot", robot) == robot
    ]


def _methods(rows):
    return sorted({r["method"] for r in rows}, key=METHODS.index)


def _legend_below(fig, ax, ncol=4):
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(
        handles, labels, loc="lower center", ncol=ncol, fontsize=7, frameon=False
    )


def _sample_ticks(ax, sizes):
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    ax.xaxis.set_major_locator(FixedLocator(sorted(sizes)))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticklabels([str(s) for s in sorted(sizes)], rotation=45, fontsize=7)


def plot_fig2(results, robot, fig, ax_arr):
    rows = _rows(results, "fig2", robot)
    sigma = results["meta"]["robots"][robot]["fig2"]["noise_std_per_joint"]
    sizes = {r["n_train"] for r in rows}
    for j, ax in enumerate(ax_arr):
        for m in _methods(rows):
            rr = sorted(
                (r for r in rows if r["method"] == m), key=lambda r: r["n_train"]
            )
            ax.loglog(
                [r["n_train"] for r in rr],
                [r["rmse_per_joint"][j] for r in rr],
                label=m,
                ms=4,
                **_STYLE[m],
            )
        ax.axhline(sigma[j], ls="--", color="gray", label="noise std")
        ax.set_title(f"joint {j + 1}")
        ax.set_xlabel("training samples")
        _sample_ticks(ax, sizes)
    ax_arr[0].set_ylabel("test RMSE [N m]")
    _legend_below(fig, ax_arr[0], ncol=6)


def _save(fig, path, bottom):
    fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.savefig(path, dpi=90)


def plot_all(results, out_dir, robot=None):
    """Write fig2, fig3, fig5, table, path and speed figures (PNG) into ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    robot = robot or next(iter(results["meta"]["robots"]))
    meta = results["meta"]["robots"][robot]
    paths = []
    n = meta["n_joints"]

    fig, axes = plt.subplots(1, n, figsize=(3.0 * n, 3.6), squeeze=False)
    plot_fig2(results, robot, fig, axes[0])
    caps = meta["config"]["caps"]
    fig.suptitle(
        f"{robot}: learning curves at 5 % noise (GPR up to {caps.get('gpr')} samples)"
    )
    _save(fig, out_dir / "fig2.png", 0.14)
    paths.append(out_dir / "fig2.png")
    plt.close(fig)

    rows = _rows(results, "fig3", robot)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for m in _methods(rows):
        for region, ls in (("interpolation", "-"), ("extrapolation", "--")):
            rr = sorted(
                (r for r in rows if r["method"] == m and r["region"] == region),
                key=lambda r: r["noise"],
            )
            style = {**_STYLE[m], "ls": ls}
            ax.semilogy(
                [100 * r["noise"] for r in rr],
                [r["nmse"] for r in rr],
                label=m if region == "interpolation" else None,
                **style,
            )
    ax.set_xlabel("noise [% of torque range]")
    ax.set_ylabel("test nMSE")
    ax.set_title(
        f"{robot}: error vs noise (solid: interpolation, dashed: 16x region)",
        fontsize=10,
    )
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    _save(fig, out_dir / "fig3.png", 0.0)
    paths.append(out_dir / "fig3.png")
    plt.close(fig)

    rows = _rows(results, "fig5", robot)
    fig, ax = plt.subplots(figsize=(7.5, 4))
    if not rows:
        ax.text(
            0.5,
            0.5,
            meta.get("fig5", {}).get("skipped", "no data"),
            ha="center",
            va="center",
            wrap=True,
            fontsize=8,
        )
    for r in rows:
        label = f"{r['method']} {r['rule']}" + (
            f" mu={r['learning_rate']}" if r["learning_rate"] else ""
        )
        ax.semilogy(
            np.arange(len(r["curve"])),
            r["curve"],
            label=label,
            color=_STYLE[r["method"]]["color"],
            ls="-" if r["rule"] == "rls" else ":",
            alpha=0.5 + 0.5 * (r["learning_rate"] or 1),
        )
    ax.set_xlabel("training updates (21 samples x 3 passes)")
    ax.set_ylabel("test nMSE")
    ax.set_title(f"{robot}: adaptation to the 2.5 kg tool")
    if rows:
        ax.legend(
            fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False
        )
    _save(fig, out_dir / "fig5.png", 0.0)
    paths.append(out_dir / "fig5.png")
    plt.close(fig)

    rows = _rows(results, "table", robot)
    n_big = max(r["n_requested"] for r in rows)
    rows = [r for r in rows if r["n_requested"] == n_big]
    methods = _methods(rows)
    fig, ax = plt.subplots(figsize=(8, 4.4))
    keys = [
        (0.0, "interpolation"),
        (0.0, "extrapolation"),
        (0.05, "interpolation"),
        (0.05, "extrapolation"),
    ]
    width = 0.8 / len(keys)
    for k, (noise, region) in enumerate(keys):
        vals = [
            next(
                (
                    r["nmse"]
                    for r in rows
                    if r["method"] == m
                    and r["noise"] == noise
                    and r["region"] == region
                ),
                np.nan,
            )
            for m in methods
        ]
        ax.bar(
            np.arange(len(methods)) + k * width,
            np.maximum(vals, 1e-30),
            width,
            label=f"noise {int(100 * noise)} %, {region}",
        )
    ax.set_yscale("log")
    labels = []
    for m in methods:
        k = next(r["n_train"] for r in rows if r["method"] == m)
        name = m.replace("kbm-", "").replace("-", "\n", 1)
        labels.append(name + ("" if k == n_big else f"\n(n={k})"))
    ax.set_xticks(np.arange(len(methods)) + 0.4 - width / 2, labels, fontsize=7)
    ax.set_ylabel("test nMSE (noise-free tests)")
    ax.set_title(f"{robot}: comparison at {n_big} samples", fontsize=10)
    _legend_below(fig, ax)
    _save(fig, out_dir / "table.png", 0.1)
    paths.append(out_dir / "table.png")
    plt.close(fig)

    path = meta["path"]
    fig, axes = plt.subplots(1, n, figsize=(3.0 * n, 3.4), squeeze=False)
    s = np.asarray(path["s"])
    for j, ax in enumerate(axes[0]):
        for m, d in path["methods"].items():
            st = _STYLE[m]
            ax.semilogy(
                s,
                np.asarray(d["std"])[:, j],
                color=st["color"],
                ls="-",
                label=f"{m} std (n={d['n_train']})",
            )
            ax.semilogy(
                s,
                np.asarray(d["abs_error"])[:, j],
                color=st["color"],
                ls="",
                marker=".",
                ms=2,
                label=f"{m} |error|",
            )
        ax.axvline(1.0, color="gray", ls="--", lw=0.8)
        ax.set_title(f"joint {j + 1}")
        ax.set_xlabel("path s (1 = edge of training region)")
    axes[0][0].set_ylabel("torque [N m]")
    if path["methods"]:
        _legend_below(fig, axes[0][0], ncol=3)
    fig.suptitle(f"{robot}: predicted std and true error leaving the training region")
    _save(fig, out_dir / "path.png", 0.18)
    paths.append(out_dir / "path.png")
    plt.close(fig)

    sp = meta["speed"]
    labels, vals = [], []
    for st in ("paper", "lagrangian"):
        labels += [
            f"{st}: fit {sp[st]['n_train']}\nsamples / GPR\nfit {sp['gpr_fit_n']}",
            f"{st}: predict\n1 sample\n/ RNEA",
            f"{st}: fast\nevaluator, 1\nsample / RNEA",
        ]
        vals += [
            sp[st]["fit_vs_gpr_fit"],
            sp[st]["predict_one_vs_rnea"],
            sp[st]["fast_one_vs_rnea"],
        ]
    labels.append("feature\ntransform / copy\nof its output")
    vals.append(sp["transform_vs_copy"])
    fig, ax = plt.subplots(figsize=(9, 4.2))
    bars = ax.bar(range(len(vals)), vals, color="C0")
    ax.bar_label(bars, labels=[f"{v:.3g}x" for v in vals], fontsize=8)
    ax.set_yscale("log")
    ax.axhline(1.0, color="gray", ls="--")
    ax.set_xticks(range(len(vals)), labels, fontsize=7)
    ax.set_ylabel("time / reference time")
    ax.set_title(
        f"{robot}: speed relative to references measured in the same run", fontsize=10
    )
    ax.margins(y=0.2)
    _save(fig, out_dir / "speed.png", 0.0)
    paths.append(out_dir / "speed.png")
    plt.close(fig)
    return paths
