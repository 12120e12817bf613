"""One figure per experiment, from the rows of results.json."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_all"]

_STYLE = {
    "kbm-paper": dict(color="C0", marker="o"),
    "kbm-lagrangian": dict(color="C3", marker="s"),
    "gpr": dict(color="C2", marker="^"),
    "lwpr": dict(color="C1", marker="v"),
    "rigid-body": dict(color="k", marker="x"),
}


def _rows(results, experiment):
    return [r for r in results["rows"] if r["experiment"] == experiment]


def plot_fig2(results, ax_arr):
    from matplotlib.ticker import NullFormatter

    rows = _rows(results, "fig2")
    sigma = results["meta"]["fig2"]["noise_std_per_joint"]
    methods = sorted({r["method"] for r in rows}, key=list(_STYLE).index)
    for j, ax in enumerate(ax_arr):
        for m in methods:
            rr = sorted(
                (r for r in rows if r["method"] == m), key=lambda r: r["n_train"]
            )
            ax.loglog(
                [r["n_train"] for r in rr],
                [r["rmse_per_joint"][j] for r in rr],
                label=m,
                **_STYLE[m],
            )
        ax.axhline(sigma[j], ls="--", color="gray", label="noise std")
        ax.set_title(f"joint {j + 1}")
        ax.set_xlabel("training samples")
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax_arr[0].set_ylabel("test RMSE [N m]")
    ax_arr[0].legend(fontsize=7)


def plot_all(results, out_dir):
    """Write fig2.png, fig3.png, fig5.png, table.png and speed.png into ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    n = results["meta"]["n_joints"]
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.2), squeeze=False)
    plot_fig2(results, axes[0])
    gpr_max = max(
        (r["n_train"] for r in _rows(results, "fig2") if r["method"] == "gpr"),
        default=0,
    )
    fig.suptitle(f"Fig. 2: learning curves at 5 % noise (GPR up to {gpr_max} samples)")
    fig.tight_layout()
    paths.append(out_dir / "fig2.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    rows = _rows(results, "fig3")
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for m in sorted({r["method"] for r in rows}, key=list(_STYLE).index):
        for region, ls in (("interpolation", "-"), ("extrapolation", "--")):
            rr = sorted(
                (r for r in rows if r["method"] == m and r["region"] == region),
                key=lambda r: r["noise"],
            )
            ax.semilogy(
                [100 * r["noise"] for r in rr],
                [r["nmse"] for r in rr],
                ls=ls,
                label=f"{m} ({region[:6]}.)",
                **_STYLE[m],
            )
    ax.set_xlabel("noise [% of torque range]")
    ax.set_ylabel("test nMSE")
    ax.set_title(
        "Fig. 3: error vs noise\n(solid: interpolation, dashed: 16x region)",
        fontsize=10,
    )
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    paths.append(out_dir / "fig3.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    rows = _rows(results, "fig5")
    fig, ax = plt.subplots(figsize=(5.5, 4))
    if not rows:
        ax.text(
            0.5,
            0.5,
            results["meta"].get("fig5", {}).get("skipped", "no data"),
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
    ax.set_title("Fig. 5: adaptation to the 2.5 kg tool")
    if rows:
        ax.legend(fontsize=6)
    fig.tight_layout()
    paths.append(out_dir / "fig5.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    rows = _rows(results, "table")
    methods = sorted({r["method"] for r in rows}, key=list(_STYLE).index)
    fig, ax = plt.subplots(figsize=(6.5, 4))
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
    ax.set_xticks(np.arange(len(methods)) + 0.4 - width / 2, methods, fontsize=8)
    ax.set_ylabel("test nMSE")
    ax.set_title("Comparison at equal samples")
    ax.legend(fontsize=7)
    fig.tight_layout()
    paths.append(out_dir / "table.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    sp = results["meta"]["speed"]
    labels, vals = [], []
    for s in ("paper", "lagrangian"):
        labels += [f"{s}\nfit / GPR fit", f"{s}\npredict 1 / RNEA"]
        vals += [sp[s]["fit_vs_gpr_fit"], sp[s]["predict_one_vs_rnea"]]
    labels.append("transform /\nmemcpy")
    vals.append(sp["transform_vs_memcpy"])
    fig, ax = plt.subplots(figsize=(6.5, 3.5))
    ax.bar(range(len(vals)), vals, color="C0")
    ax.set_yscale("log")
    ax.axhline(1.0, color="gray", ls="--")
    ax.set_xticks(range(len(vals)), labels, fontsize=7)
    ax.set_ylabel("time ratio to the reference")
    ax.set_title("Speed, relative to references measured in the same run")
    fig.tight_layout()
    paths.append(out_dir / "speed.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    return paths
