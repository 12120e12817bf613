"""kbm-bench end to end on a tiny configuration: files, the JSON schema, the table."""

import json

import numpy as np
import pytest

from sklearn_kbm.experiments import DEFAULT_METHODS, METHODS, main, summary_table
from sklearn_kbm.experiments._methods import has_std
from sklearn_kbm.experiments._plots import _STYLE

KEYS = {
    "robot": str,
    "experiment": str,
    "method": str,
    "n_train": int,
    "noise": float,
    "region": str,
    "nmse": float,
    "rmse_per_joint": list,
    "fit_seconds": float,
}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    assert main(["--tiny", "--quiet", "--out", str(out)]) == 0
    return out, json.loads((out / "results.json").read_text())


def test_kbm_bench_tiny_rows(tiny):
    out, results = tiny
    rows = results["rows"]
    assert {r["experiment"] for r in rows} == {"fig2", "fig3", "fig5", "table"}
    for r in rows:
        for k, t in KEYS.items():
            assert isinstance(r[k], t), (k, r)
        assert r["region"] in ("interpolation", "extrapolation")
        assert r["method"] in METHODS
        assert len(r["rmse_per_joint"]) == 4
    # every default method in the table, both regions, both noise levels
    table = [r for r in rows if r["experiment"] == "table"]
    assert len(table) == len(DEFAULT_METHODS) * 2 * 2
    for r in table:
        # the per-joint view: the worst joint's nMSE is the largest of the joints
        assert r["worst_joint_nmse"] == pytest.approx(max(r["nmse_per_joint"]))
        assert r["nmse"] == pytest.approx(np.mean(r["nmse_per_joint"]))
        noisy = r["noise"] > 0
        # coverage of the 95 % intervals where a std is predicted (noisy data)
        assert ("coverage95" in r) == (noisy and has_std(r["method"]))
        if "coverage95" in r:
            assert all(0.0 <= c <= 1.0 for c in r["coverage95"])
        if noisy:
            assert len(r["rmse_over_sigma"]) == 4
    # capped methods report the samples they were given
    caps = results["meta"]["robots"]["puma560"]["config"]["caps"]
    assert all(r["n_train"] == caps["gpr"] for r in table if r["method"] == "gpr")
    # the oracle is exact on noise-free data, and nmse is a real measurement
    oracle = [r for r in table if r["method"] == "rigid-body" and r["noise"] == 0.0]
    assert all(r["nmse"] < 1e-18 for r in oracle)
    assert all(np.isfinite(r["nmse"]) for r in rows)


def test_kbm_bench_tiny_meta_and_figures(tiny):
    out, results = tiny
    meta = results["meta"]["robots"]["puma560"]
    assert meta["speed"]["paper"]["nlms_updates_per_second"] > 0
    # expected warnings are counted, not printed
    assert isinstance(meta["warnings"], dict)
    assert sum(meta["warnings"].values()) > 0
    path = meta["path"]
    assert set(path["methods"]) == {m for m in DEFAULT_METHODS if has_std(m)}
    for d in path["methods"].values():
        assert np.shape(d["std"]) == (len(path["s"]), 4)
        assert np.all(np.asarray(d["std"]) > 0)
    for name in ("fig2", "fig3", "fig5", "table", "path", "speed"):
        assert (out / "puma560" / f"{name}.png").stat().st_size > 1000


def test_summary_table_says_what_dominates_and_what_was_capped(tiny):
    _, results = tiny
    text = summary_table(results)
    assert "gpr stops at 60" in text
    # the Lagrangian ridge's joint 4 (torques 1e4 smaller) dominates its mean
    assert "holds" in text and "of the mean nMSE" in text
    assert "samples to reach" in text


def test_every_method_has_a_plot_style():
    assert set(_STYLE) == set(METHODS)


@pytest.mark.slow  # 23-34 s; the tiny run above covers the command
def test_kbm_bench_several_robots(tmp_path, capsys):
    methods = "kbm-lagrangian-ridge,rigid-body"
    assert (
        main(
            [
                "--tiny",
                "--quiet",
                "--robot",
                "puma560,ur5",
                "--methods",
                methods,
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    results = json.loads((tmp_path / "results.json").read_text())
    assert {r["robot"] for r in results["rows"]} == {"puma560", "ur5"}
    assert set(results["meta"]["robots"]) == {"puma560", "ur5"}
    printed = capsys.readouterr().out
    assert "puma560 (4 joints)" in printed and "ur5 (4 joints)" in printed
    # the oracle is exact on both robots' noise-free tests
    exact = [
        r for r in results["rows"] if r["method"] == "rigid-body" and r["noise"] == 0
    ]
    assert exact and all(r["nmse"] < 1e-18 for r in exact)


def test_kbm_bench_rejects_unknown_methods(capsys):
    with pytest.raises(SystemExit):
        main(["--tiny", "--methods", "kbm-paper,nope"])
    assert "unknown methods" in capsys.readouterr().err


def test_table_caps_apply_to_the_named_robots_only():
    from sklearn_kbm.datasets import load_robot
    from sklearn_kbm.experiments import Config
    from sklearn_kbm.experiments._suite import _Context

    cfg = Config.full_config()
    assert cfg.table_caps_robots == ("puma560",)
    got = {}
    for name in ("puma560", "ur5"):
        ctx = _Context(load_robot(name, n_joints=2), cfg, progress=None)
        got[name] = (ctx.n_for("gpr", 2000, table=True), ctx.n_for("gpr", 2000))
    assert got == {"puma560": (2000, 1000), "ur5": (1000, 1000)}


def test_kbm_bench_seven_joint_table(tmp_path, monkeypatch, capsys):
    """Robots of 7 or more joints get the 7-joint table (here from 3 joints,
    the threshold lowered: a 7-joint fit takes minutes): KBM Lagrangian
    Bayesian, GPR per joint capped and marked, and the rigid-body oracle,
    exact on the noise-free tests; NAME:K spells a robot's joint count."""
    from sklearn_kbm.experiments import _cli

    monkeypatch.setattr(_cli, "SEVEN_JOINTS_MIN", 3)
    monkeypatch.setattr(_cli, "SEVEN_SIZES", {"tiny": ((60,), {"gpr": 30})})
    out = tmp_path / "seven"
    assert main(["--tiny", "--quiet", "--robot", "puma560:3", "--out", str(out)]) == 0
    rows = json.loads((out / "results.json").read_text())["seven"]
    assert [r["method"] for r in rows] == list(_cli.SEVEN_DEFAULT)
    by = {r["method"]: r for r in rows}
    assert by["gpr"]["capped"] and by["gpr"]["n_train"] == 30
    assert not by["kbm-lagrangian-bayesian"]["capped"]
    for region in ("interpolation", "extrapolation"):
        cov = by["kbm-lagrangian-bayesian"][region]["coverage95"]
        assert len(cov) == 3 and all(0 <= c <= 1 for c in cov)
        assert by["rigid-body"][region]["nmse"] < 1e-2  # 5 % training noise
    printed = capsys.readouterr().out
    assert "capped" in printed and "kbm-lagrangian-bayesian" in printed
    with pytest.raises(SystemExit):
        main(["--tiny", "--robot", "puma560:x"])
    # noise-free, the oracle is exact on both regions
    from sklearn_kbm.datasets import load_robot
    from sklearn_kbm.experiments._seven import run_seven

    (exact,) = run_seven(
        load_robot("puma560", n_joints=3),
        sizes=(40,),
        methods=("rigid-body",),
        noise=0.0,
        n_test=100,
        log=lambda line: None,
    )
    assert max(exact[r]["nmse"] for r in ("interpolation", "extrapolation")) < 1e-18


def test_seven_joint_table_of_the_serial_chain():
    """``kbm-chain-bayesian`` (asked for by name) is the Lagrangian model with
    ``serial_chain_columns=True``: noise-free on 3 joints from 60 samples (180
    torques for 84 of its parameters) it is exact in both regions."""
    from sklearn_kbm.datasets import load_robot
    from sklearn_kbm.experiments import make_method
    from sklearn_kbm.experiments._seven import run_seven

    robot = load_robot("puma560", n_joints=3)
    model = make_method("kbm-chain-bayesian", robot, noise=0.0)
    assert model.serial_chain_columns and model.structure == "lagrangian"
    assert "kbm-chain-bayesian" not in DEFAULT_METHODS
    (row,) = run_seven(
        robot,
        sizes=(60,),
        methods=("kbm-chain-bayesian",),
        noise=0.0,
        n_test=100,
        log=lambda line: None,
    )
    for region in ("interpolation", "extrapolation"):
        assert row[region]["nmse"] < 1e-12, (region, row[region]["nmse"])


def test_seven_joint_table_of_the_factored_chain():
    """``kbm-factored`` (in the 7-joint table by default) is
    :class:`KBMChainDynamics`: noise-free on 3 joints from 60 samples it is
    exact in both regions, and it reports interval coverage."""
    from sklearn_kbm import KBMChainDynamics
    from sklearn_kbm.datasets import load_robot
    from sklearn_kbm.experiments import make_method
    from sklearn_kbm.experiments._seven import SEVEN_DEFAULT, run_seven

    robot = load_robot("puma560", n_joints=3)
    assert isinstance(make_method("kbm-factored", robot, noise=0.0), KBMChainDynamics)
    assert "kbm-factored" in SEVEN_DEFAULT and "kbm-factored" not in DEFAULT_METHODS
    (row,) = run_seven(
        robot,
        sizes=(60,),
        methods=("kbm-factored",),
        noise=0.0,
        n_test=100,
        log=lambda line: None,
    )
    for region in ("interpolation", "extrapolation"):
        assert row[region]["nmse"] < 1e-18
        assert len(row[region]["mean_std_per_joint"]) == 3
