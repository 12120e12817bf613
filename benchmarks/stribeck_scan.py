"""Choose a Stribeck velocity on the training part of a measured log.

The rigid-body identification with friction (and the Stribeck levels of each
candidate ``v_s``) is fitted on the same 2000 training rows
``bench_real_logs.py`` draws, less a validation part: the last 20 % in time
(one trajectory) or the last training trajectories that hold 20 % of them;
the candidate with the smallest validation nMSE is the one to pass as
``--stribeck-velocity``. The test part is not read for the choice; its
scores are printed after it, for the record.

    python benchmarks/stribeck_scan.py --staubli ../shared/data/real/staubli_tx40
    python benchmarks/stribeck_scan.py --baxter ../shared/data/real/baxter_left_arm.npz
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from bench_real_logs import _physics, _split_baxter, _split_staubli

from sklearn_kbm.experiments import last_groups

CANDIDATES = (None, 0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0)


def _nmse(model, X, y):
    per = np.mean((model.predict(X) - y) ** 2, 0) / np.var(y, 0)
    return float(per.mean()), per.round(4).tolist()


def _validation_rows(n, groups=None):
    """The validation part of ``n`` training rows: the last training
    trajectories holding 20 % of them, or the last 20 % in time."""
    val_rows = np.zeros(n, dtype=bool)
    if groups is None:
        val_rows[int(0.8 * n) :] = True
    else:
        val_rows = np.isin(groups, last_groups(groups, 0.2)[0])
    return val_rows


def score_candidate(make_model, X, y, val_rows, Xt=None, yt=None, tests=None) -> dict:
    """Validation scores of ``make_model()`` fitted without ``val_rows``,
    and, for the record, test scores (on ``Xt, yt``, and the nMSE on each of
    ``tests``, a dict of named ``(X, y)``) of one fitted on every row; no
    test fit when neither is given."""
    val, val_per = _nmse(
        make_model().fit(X[~val_rows], y[~val_rows]), X[val_rows], y[val_rows]
    )
    row = dict(validation_nmse=val, validation_per_joint=val_per)
    if Xt is None and not tests:
        return row
    model = make_model().fit(X, y)
    if Xt is not None:
        row["test_nmse"], row["test_per_joint"] = _nmse(model, Xt, yt)
    if tests:
        row["tests"] = {key: _nmse(model, *xy)[0] for key, xy in tests.items()}
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    arm = ap.add_mutually_exclusive_group(required=True)
    arm.add_argument("--staubli", help="the folder of the TX40 data")
    arm.add_argument("--baxter", help="the Baxter log (.npz)")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    name = "staubli" if args.staubli else "baxter"
    if args.staubli:
        data, _ = _split_staubli(args.staubli, 201)
        urdf = str(Path(args.staubli) / "tx40_mdh_modified.urdf")
    else:
        data, _ = _split_baxter(args.baxter, 21)
        urdf = None
    Xtr, ytr = data["train"]
    Xt, yt = next(iter(data["tests"].values()))  # all test rows
    pick = np.sort(np.random.default_rng(0).choice(len(Xtr), args.n, replace=False))
    X, y = Xtr[pick], ytr[pick]
    groups = data.get("train_groups")
    val_rows = _validation_rows(len(X), None if groups is None else groups[pick])
    rows = []
    for vs in CANDIDATES:
        row = score_candidate(
            lambda vs=vs: _physics(name, urdf, vs), X, y, val_rows, Xt, yt
        )
        rows.append(dict(stribeck_velocity=vs, **row))
        print(
            f"v_s {vs!s:>5}: validation {row['validation_nmse']:.4f}   "
            f"(test {row['test_nmse']:.4f})",
            flush=True,
        )
    best = min(rows, key=lambda r: r["validation_nmse"])
    print(f"chosen by validation: v_s = {best['stribeck_velocity']}")
    out = Path(args.out or f"benchmarks/results/stribeck_scan_{name}.json")
    out.write_text(json.dumps({"rows": rows, "chosen": best}, indent=1))


if __name__ == "__main__":
    main()
