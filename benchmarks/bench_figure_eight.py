"""The paper's Sec. IV.B adaptation with the factored chain beside the KBM
rows (issue: the arm picks something up).

The set-up of ``kbm-bench``'s Fig. 5: the 4-joint PUMA 560, noise-free batch
models of the bare arm (the paper structure from 1.3x its minimum samples,
the Lagrangian one and the chain from 400), then the figure-eight with the
2.5 kg tool at 20 cm (42 samples, alternately train / test), three passes of
one sample per update. The KBM rows: NLMS of the paper structure for mu in
{0.1, 0.3, 0.6, 1.0}, RLS of the Lagrangian structure (``rls_init=10``), as
``kbm-bench`` runs them; the chain: ``partial_fit`` (recursive least squares
in the directions its fit determined) with forgetting 0.95, 0.99 and 1 and
``rls_inflation`` 1 and 1e4 (the consistent chain), and the unconstrained
chain at 1 and 1e4.
Reported: test nMSE and RMSE per joint after the three passes, the curve,
time per update. Writes ``results/figure_eight.json``.

``--panda``: the 7-joint version on the Panda (example-robot-data). The
paper's curve is out of the Panda's reach, so it is traced at 0.6 of its
size (0.48 m wide and high) in the plane 0.4 m beside the base, by joints 1,
2 and 4 (the Panda's third joint turns the upper arm about itself), the
other four moving 0.3 rad about the middle of their range; the same 2.5 kg
tool 20 cm off the flange. The bare chain is learned noise-free from 400
samples. The KBM rows cannot run at 7 joints: the paper structure has
549,017 parameters (NLMS needs a batch fit of 1.3x that many samples), the
Lagrangian structure 134,022 (RLS needs their 134,022^2 covariance, 144
GB). Writes ``results/figure_eight_panda.json``.

    python benchmarks/bench_figure_eight.py [--panda]
"""

from __future__ import annotations

import copy
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

from sklearn_kbm import KBMChainDynamics, KBMInverseDynamics
from sklearn_kbm.datasets import figure_eight, load_robot, make_inverse_dynamics
from sklearn_kbm.metrics import normalized_mean_squared_error

OUT = Path(__file__).parent / "results" / "figure_eight.json"


#: the Panda's figure-eight (see the module's docstring)
PANDA_EIGHT = dict(
    origin=(0.2, -0.1, 0.35),
    scale=0.6,
    ik_joints=(0, 1, 3),
    q_init=(-0.8, 0.3, -1.8),
    wrist_center=(0.0, 0.0, 1.8, 0.8),
    wrist_amplitude=0.3,
)
TOOL = dict(mass=2.5, com=[0.2, 0.0, 0.0])


def main():
    import sys

    if "--panda" in sys.argv[1:]:
        return panda()
    robot = load_robot("puma560", n_joints=4)
    n = 4
    tool = load_robot("puma560", n_joints=n, payload=TOOL)
    _, Xf, yf = figure_eight(tool)
    Xtr, ytr, Xte, yte = Xf[::2], yf[::2], Xf[1::2], yf[1::2]
    p_paper = n * (n + 3) // 2 * 5 ** (n - 1) + 3**n
    base = {}
    for structure, m in (("paper", int(1.3 * p_paper)), ("lagrangian", 400)):
        X, y = make_inverse_dynamics(robot, m, random_state=30)
        base[structure] = KBMInverseDynamics(structure=structure, basis="fourier").fit(
            X, y
        )
    X, y = make_inverse_dynamics(robot, 400, random_state=30)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # consistent (the default; exact on the bare 4-joint arm); the
        # unconstrained chain fits the bare arm exactly too, with offsets of
        # 1.5 km along its parallel axes, where no load on the last link
        # fits (its row below)
        base["chain"] = KBMChainDynamics(random_state=0).fit(X, y)
        base["chain-free"] = KBMChainDynamics(physical=False, random_state=0).fit(X, y)
    chain_fit_s = time.perf_counter() - t0
    settings = [
        ("kbm-paper-nlms", "paper", dict(incremental="nlms", learning_rate=mu), mu)
        for mu in (0.1, 0.3, 0.6, 1.0)
    ]
    settings.append(
        (
            "kbm-lagrangian-rls",
            "lagrangian",
            dict(incremental="rls", rls_init=10.0),
            None,
        )
    )
    settings += chain_settings()
    rows = adapt_rows(base, settings, Xtr, ytr, Xte, yte)
    out = {
        "rows": rows,
        "chain_fit_s": chain_fit_s,
        "n_train": len(Xtr),
        "uptime": os.popen("uptime").read().strip(),
        "commit": os.popen("git rev-parse --short HEAD").read().strip(),
    }
    OUT.write_text(json.dumps(out, indent=1))


def chain_settings():
    """The chain's rows: forgetting 0.95, 0.99, 1 at inflation 1 and 1e4,
    and the unconstrained chain."""
    settings = [
        ("chain-rls", "chain", dict(forgetting=f, rls_inflation=c), (f, c))
        for c in (1.0, 1e4)
        for f in (0.95, 0.99, 1.0)
    ]
    settings.append(
        ("chain-free-rls", "chain-free", dict(rls_inflation=1e4), (1.0, 1e4))
    )
    return settings


def panda():
    """The 7-joint version (``--panda``)."""
    robot = load_robot("panda")
    tool = load_robot("panda", payload=TOOL)
    _, Xf, yf = figure_eight(tool, **PANDA_EIGHT)
    Xtr, ytr, Xte, yte = Xf[::2], yf[::2], Xf[1::2], yf[1::2]
    X, y = make_inverse_dynamics(robot, 400, random_state=30)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        base = {
            "chain": KBMChainDynamics(random_state=0).fit(X, y),
            "chain-free": KBMChainDynamics(physical=False, random_state=0).fit(X, y),
        }
    chain_fit_s = time.perf_counter() - t0
    # the bare arm's own error on the curve (noise-free: the fit's rounding)
    bare_nmse = normalized_mean_squared_error(
        robot.inverse_dynamics(Xte), base["chain"].predict(Xte)
    )
    rows = adapt_rows(base, chain_settings(), Xtr, ytr, Xte, yte)
    out = {
        "robot": "panda (7 joints)",
        "curve": {
            k: list(v) if isinstance(v, tuple) else v for k, v in PANDA_EIGHT.items()
        },
        "tool": TOOL,
        "rows": rows,
        "chain_fit_s": chain_fit_s,
        "bare_chain_nmse_on_bare_curve": bare_nmse,
        "n_train": len(Xtr),
        "kbm_rows": "not run: 549,017 (paper) / 134,022 (Lagrangian) parameters",
        "uptime": os.popen("uptime").read().strip(),
        "commit": os.popen("git rev-parse --short HEAD").read().strip(),
    }
    OUT.with_name("figure_eight_panda.json").write_text(json.dumps(out, indent=1))


def adapt_rows(base, settings, Xtr, ytr, Xte, yte):
    """Three passes of one-sample updates per setting; the test curve."""
    rows = []
    for name, key, params, setting in settings:
        model = copy.deepcopy(base[key])
        model.set_params(**params)
        curve = [normalized_mean_squared_error(yte, model.predict(Xte))]
        t = time.perf_counter()
        for _ in range(3):
            for i in range(len(Xtr)):
                model.partial_fit(Xtr[i : i + 1], ytr[i : i + 1])
                curve.append(normalized_mean_squared_error(yte, model.predict(Xte)))
        dt = time.perf_counter() - t
        p = model.predict(Xte)
        row = {
            "method": name,
            "setting": setting,
            "nmse_before": curve[0],
            "nmse": curve[-1],
            "rmse_per_joint": np.sqrt(np.mean((p - yte) ** 2, 0)).tolist(),
            "update_ms": 1e3 * dt / (3 * len(Xtr)),
            "curve": curve,
        }
        print(json.dumps({k: v for k, v in row.items() if k != "curve"}), flush=True)
        rows.append(row)
    return rows


if __name__ == "__main__":
    main()
