"""kbm-bench end to end on a tiny configuration: files and the JSON schema."""

import json

import numpy as np

from sklearn_kbm.experiments import METHODS, main

KEYS = {
    "experiment": str,
    "method": str,
    "n_train": int,
    "noise": float,
    "region": str,
    "nmse": float,
    "rmse_per_joint": list,
    "fit_seconds": float,
}


def test_kbm_bench_tiny(tmp_path, capsys):
    assert main(["--tiny", "--out", str(tmp_path)]) == 0
    results = json.loads((tmp_path / "results.json").read_text())
    rows = results["rows"]
    assert {r["experiment"] for r in rows} == {"fig2", "fig3", "fig5", "table"}
    for r in rows:
        for k, t in KEYS.items():
            assert isinstance(r[k], t), (k, r)
        assert r["region"] in ("interpolation", "extrapolation")
        assert r["method"] in METHODS
        assert len(r["rmse_per_joint"]) == 4
        assert "predict_seconds_per_sample" in r
    # every method appears in the comparison table, both regions, both noise levels
    table = [r for r in rows if r["experiment"] == "table"]
    assert len(table) == len(METHODS) * 2 * 2
    # the oracle is exact on noise-free data, and nmse is a real measurement
    oracle = [r for r in table if r["method"] == "rigid-body" and r["noise"] == 0.0]
    assert all(r["nmse"] < 1e-18 for r in oracle)
    assert all(np.isfinite(r["nmse"]) for r in rows)
    speed = results["meta"]["speed"]
    assert speed["paper"]["nlms_updates_per_second"] > 0
    for name in ("fig2", "fig3", "fig5", "table", "speed"):
        assert (tmp_path / f"{name}.png").stat().st_size > 1000
    assert "samples to reach" in capsys.readouterr().out
