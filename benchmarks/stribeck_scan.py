"""Choose a Stribeck velocity on the training part of a measured log.

The rigid-body identification with friction (and the Stribeck levels of each
candidate ``v_s``) is fitted on the first 80 % (in time) of the same 2000
training rows ``bench_real_logs.py`` draws, and scored on the last 20 %: the
candidate with the smallest validation nMSE is the one to pass as
``--stribeck-velocity``. The test part is not read for the choice; its
scores are printed after it, for the record.

    python benchmarks/stribeck_scan.py --staubli ../shared/data/real/staubli_tx40
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from bench_real_logs import _physics, _split_staubli

CANDIDATES = (None, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0)


def _nmse(model, X, y):
    per = np.mean((model.predict(X) - y) ** 2, 0) / np.var(y, 0)
    return float(per.mean()), per.round(4).tolist()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--staubli", required=True, help="the folder of the TX40 data")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--out", default="benchmarks/results/stribeck_scan.json")
    args = ap.parse_args(argv)
    data, _ = _split_staubli(args.staubli, 201)
    Xtr, ytr = data["train"]
    ((Xt, yt),) = data["tests"].values()
    pick = np.sort(np.random.default_rng(0).choice(len(Xtr), args.n, replace=False))
    X, y = Xtr[pick], ytr[pick]
    cut = int(0.8 * len(X))
    urdf = str(Path(args.staubli) / "tx40_mdh_modified.urdf")
    rows = []
    for vs in CANDIDATES:
        model = _physics("staubli", urdf, vs).fit(X[:cut], y[:cut])
        val, val_per = _nmse(model, X[cut:], y[cut:])
        test, test_per = _nmse(_physics("staubli", urdf, vs).fit(X, y), Xt, yt)
        rows.append(
            dict(
                stribeck_velocity=vs,
                validation_nmse=val,
                validation_per_joint=val_per,
                test_nmse=test,
                test_per_joint=test_per,
            )
        )
        print(f"v_s {vs!s:>5}: validation {val:.4f}   (test {test:.4f})", flush=True)
    best = min(rows, key=lambda r: r["validation_nmse"])
    print(f"chosen by validation: v_s = {best['stribeck_velocity']}")
    Path(args.out).write_text(json.dumps({"rows": rows, "chosen": best}, indent=1))


if __name__ == "__main__":
    main()
