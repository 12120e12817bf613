"""``kbm-bench --log``: a simulated log of a 3-joint PUMA with friction, from
the file to the comparison, against Pinocchio's torques."""

import json

import numpy as np
import pytest

from sklearn_kbm.datasets import load_robot
from sklearn_kbm.experiments import log_kbm_params, log_method, main, split_log


def _write_log(path, torques):
    """Five sum-of-sines trajectories of 3 joints at 500 Hz, torques
    ``torques(X)`` of the rows ``[q, qd, qdd]``."""
    t = np.arange(1500) * 2e-3
    parts = []
    for k in range(5):
        rng = np.random.default_rng(k)
        amp, w, ph = rng.uniform(0.3, 1, 3), rng.uniform(1, 4, 3), rng.uniform(0, 6, 3)
        q = amp * np.sin(w * t[:, None] + ph)
        qd = amp * w * np.cos(w * t[:, None] + ph)
        qdd = -amp * w**2 * np.sin(w * t[:, None] + ph)
        parts.append((q, qd, torques(np.hstack([q, qd, qdd]))))
    np.savez(
        path,
        t=np.tile(t, 5),
        q=np.vstack([p[0] for p in parts]),
        qd=np.vstack([p[1] for p in parts]),
        tau=np.vstack([p[2] for p in parts]),
        trajectory=np.repeat(np.arange(5), t.size),
    )
    return path


@pytest.fixture(scope="module")
def log_file(tmp_path_factory):
    """Torques by RNEA with the arm's viscous and Coulomb friction."""
    robot = load_robot("puma560", n_joints=3, friction=True)
    return _write_log(
        tmp_path_factory.mktemp("log") / "arm.npz", robot.inverse_dynamics
    )


def test_kbm_bench_log_scores_held_out_trajectories(log_file, tmp_path):
    """The last two of five trajectories (40 % of the rows, the fewest that
    hold 30 %) test; the identification with friction and KBM, which span
    these torques, are exact on them, and so is the gated semi-parametric
    model; GPR stops at its cap, marked."""
    argv = ["--log", str(log_file), "--urdf", "puma560:3", "--sizes", "300"]
    argv += ["--methods", "rigid-body,kbm,semi-gate,gpr", "--gpr-max", "40"]
    assert main(argv + ["--quiet", "--out", str(tmp_path)]) == 0
    res = json.loads((tmp_path / "log_results.json").read_text())
    assert res["filter"]["n_trajectories"] == 5
    rows = {r["method"]: r for r in res["rows"]}
    assert set(rows) == {"rigid-body", "kbm", "semi-gate", "gpr"}
    # the one-sample predict time, beside the fit time
    assert all(0 < r["predict_one_s"] < r["fit_s"] + 1 for r in rows.values())
    for name in ("rigid-body", "kbm", "semi-gate"):
        tests = rows[name]["tests"]
        assert list(tests) == ["all test trajectories", "3", "4"]
        n = [tests[k]["n_test"] for k in tests]
        assert n[0] == n[1] + n[2] and n[1] == n[2]
        for scores in tests.values():
            assert max(scores["nmse_per_joint"]) < 1e-12, (name, scores)
    assert rows["kbm"]["tests"]["3"]["coverage_per_joint"] is not None
    assert rows["rigid-body"]["tests"]["3"]["coverage_per_joint"] is None
    assert rows["gpr"]["n_train"] == 40 and rows["gpr"]["capped"]
    assert not rows["kbm"]["capped"] and rows["kbm"]["n_train"] == 300
    assert len(rows["semi-gate"]["gate"]) == 3


def test_one_trajectory_splits_by_time():
    X = np.arange(200.0)[:, None] * np.ones((1, 6))
    y = np.arange(200.0)[:, None] * np.ones((1, 2))
    data = split_log(X, y, np.zeros(200, int))
    (Xtr, _), [(name, (Xt, _))] = data["train"], data["tests"].items()
    assert name == "last 30 %" and Xt.shape[0] == 60
    assert Xtr[:, 0].max() < Xt[:, 0].min()
    assert data["train_groups"] is None  # a time split has no trajectories


def test_split_log_keeps_a_training_trajectory():
    """Trajectories 7, 3, 5 (in order of appearance; 50, 30, 20 rows): 30 % is
    held by the last one and the one before it (20 + 30 rows); asking for 95 %
    still leaves the first one to train."""
    groups = np.repeat([7, 3, 5], [50, 30, 20])
    X, y = np.zeros((100, 6)), np.arange(100.0)[:, None] * np.ones((1, 2))
    data = split_log(X, y, groups, test_fraction=0.3)
    assert list(data["tests"]) == ["all test trajectories", "3", "5"]
    assert data["tests"]["all test trajectories"][0].shape[0] == 50
    np.testing.assert_array_equal(data["train_groups"], np.full(50, 7))
    data = split_log(X, y, groups, test_fraction=0.95)
    np.testing.assert_array_equal(data["train"][1][:, 0], np.arange(50.0))


def test_kbm_bench_log_says_what_is_missing(log_file, tmp_path, capsys):
    argv = ["--log", str(log_file), "--out", str(tmp_path), "--quiet", "--tiny"]
    with pytest.raises(SystemExit):
        main(argv + ["--methods", "semi"])
    assert "need the arm's kinematics: pass --urdf" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(argv + ["--urdf", "puma560:4"])
    assert "the log has 3 joints and --urdf puma560:4 has 4" in capsys.readouterr().err
    with pytest.raises(ValueError, match="needs the arm's kinematics"):
        log_method("rigid-body", 3)


def test_kbm_bench_log_with_friction_at_coupled_motors(tmp_path, capsys):
    """RNEA plus the friction and rotor inertia of motors behind a coupled
    transmission (motor 2 turns with joints 1 and 2), ``R`` given as a file:
    the identification, KBM and the semi-parametric model with that
    transmission are exact on the held-out trajectories."""
    robot = load_robot("puma560", n_joints=3)
    R = np.diag([62.6, -107.8, 53.7])
    R[2, 1] = 53.7
    J, fv, fc = np.array([3e-5, 5e-5, 4e-5]), np.array([4e-4, 6e-4, 5e-4]), 0.05

    def torques(X):
        u, a = X[:, 3:6] @ R.T, X[:, 6:] @ R.T
        return robot.inverse_dynamics(X) + (J * a + fv * u + fc * np.sign(u)) @ R

    log = _write_log(tmp_path / "motors.npz", torques)
    np.save(tmp_path / "R.npy", R)
    argv = ["--log", str(log), "--urdf", "puma560:3", "--sizes", "300", "--quiet"]
    argv += ["--out", str(tmp_path), "--transmission", str(tmp_path / "R.npy")]
    assert main(argv + ["--methods", "rigid-body,kbm,semi"]) == 0
    res = json.loads((tmp_path / "log_results.json").read_text())
    for row in res["rows"]:
        per = row["tests"]["all test trajectories"]["nmse_per_joint"]
        assert max(per) < 1e-12, (row["method"], per)
    with pytest.raises(SystemExit):
        main(argv[:-2] + ["--transmission", "1,2", "--methods", "kbm"])
    assert "3 finite reduction ratios" in capsys.readouterr().err


def test_kbm_bench_log_with_stribeck_friction(tmp_path):
    """RNEA plus break-away friction ``(c + d exp(-(qd / 0.4)^2)) sign(qd)``:
    with ``--stribeck-velocity 0.4`` the identification and KBM are exact on
    the held-out trajectories."""
    robot = load_robot("puma560", n_joints=3)
    c, d = np.array([0.9, 1.4, 0.6]), np.array([1.2, 0.8, 0.5])

    def torques(X):
        qd = X[:, 3:6]
        return robot.inverse_dynamics(X) + (
            c + d * np.exp(-((qd / 0.4) ** 2))
        ) * np.sign(qd)

    log = _write_log(tmp_path / "stribeck.npz", torques)
    argv = ["--log", str(log), "--urdf", "puma560:3", "--sizes", "300", "--quiet"]
    argv += ["--out", str(tmp_path), "--methods", "rigid-body,kbm"]
    assert main(argv + ["--stribeck-velocity", "0.4"]) == 0
    res = json.loads((tmp_path / "log_results.json").read_text())
    for row in res["rows"]:
        per = row["tests"]["all test trajectories"]["nmse_per_joint"]
        assert max(per) < 1e-12, (row["method"], per)


def test_log_kbm_params_reach_every_kbm_model():
    """``log_kbm_params`` gives only what differs from the defaults, and
    ``log_method`` passes it to the KBM models and the semi-parametric
    residual alike."""
    from sklearn_kbm.baselines import RigidBodyRegressor

    assert log_kbm_params() == {}
    R = np.diag([2.0, 3.0, 4.0])
    params = log_kbm_params(transmission=R, coulomb_velocity=0.03)
    assert set(params) == {"transmission", "coulomb_velocity"}
    assert log_kbm_params(serial_chain=True) == {"serial_chain_columns": True}
    physics = RigidBodyRegressor(robot=load_robot("puma560", n_joints=3))
    kbm = log_method("kbm-noise", 3, kbm_params=params)
    semi = log_method("semi-noise", 3, physics=physics, kbm_params=params)
    for model in (kbm, semi.residual):
        assert model.coulomb_velocity == 0.03
        np.testing.assert_array_equal(model.transmission, R)
        assert model.output_weights == "noise"


def test_kbm_bench_log_with_serial_chain(log_file, tmp_path):
    """``--serial-chain``: KBM and the semi-parametric residual keep the
    serial chain's columns and stay exact on the held-out trajectories."""
    argv = ["--log", str(log_file), "--urdf", "puma560:3", "--sizes", "300"]
    argv += ["--quiet", "--out", str(tmp_path), "--methods", "kbm,semi"]
    assert main(argv + ["--serial-chain"]) == 0
    res = json.loads((tmp_path / "log_results.json").read_text())
    for row in res["rows"]:
        # 84 of the 112 inertia and potential columns, 9 of friction
        assert row["n_params"] == 84 + 9
        per = row["tests"]["all test trajectories"]["nmse_per_joint"]
        assert max(per) < 1e-12, (row["method"], per)


def test_kbm_bench_log_aligns_late_velocities(tmp_path):
    """A log whose velocities are 4 ms (two samples) late: with
    ``--velocity-delay auto`` the identification with friction is exact on
    the held-out trajectories against Pinocchio's torques; without, it is not."""
    robot = load_robot("puma560", n_joints=3, friction=True)
    path = _write_log(tmp_path / "late.npz", robot.inverse_dynamics)
    with np.load(path) as f:
        d = dict(f)
    t, traj = d["t"], d["trajectory"]
    for k in np.unique(traj):  # the velocities of 4 ms earlier: sines shifted
        rows = traj == k
        rng = np.random.default_rng(int(k))
        amp, w, ph = rng.uniform(0.3, 1, 3), rng.uniform(1, 4, 3), rng.uniform(0, 6, 3)
        d["qd"][rows] = amp * w * np.cos(w * (t[rows, None] - 0.004) + ph)
    np.savez(path, **d)
    worst = {}
    for vd in ("0", "auto"):
        out = tmp_path / vd
        argv = ["--log", str(path), "--urdf", "puma560:3", "--sizes", "300"]
        argv += ["--methods", "rigid-body", "--velocity-delay", vd]
        assert main(argv + ["--quiet", "--out", str(out)]) == 0
        res = json.loads((out / "log_results.json").read_text())
        (row,) = res["rows"]
        worst[vd] = max(row["tests"]["all test trajectories"]["nmse_per_joint"])
        delay = res["filter"]["velocity_delay"]
        assert abs(delay - (0.004 if vd == "auto" else 0.0)) < 1e-6
    assert worst["auto"] < 1e-10 < 1e-6 < worst["0"]
    with pytest.raises(SystemExit):
        main(["--log", str(path), "--velocity-delay", "soon", "--out", str(tmp_path)])


def test_kbm_bench_log_exports_a_urdf(log_file, tmp_path, capsys):
    """``--export-urdf``: the factored chain of the log's training rows as a
    URDF that Pinocchio loads: three revolute joints, rigid bodies, the
    learned friction as the joints' damping and friction. (That the file is
    the chain to rounding: test_chain_export.py.)"""
    pin = pytest.importorskip("pinocchio")
    out = tmp_path / "arm.urdf"
    argv = ["--log", str(log_file), "--sizes", "300", "--export-urdf", str(out)]
    assert main(argv + ["--quiet", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "test all test trajectories: nMSE" in printed
    model = pin.buildModelFromUrdf(str(out))
    assert model.nq == 3
    for inertia in model.inertias[1:]:
        J = inertia.toPseudoInertia().toMatrix()
        assert np.linalg.eigvalsh(J)[0] > 0
    # the log's viscous friction is positive on every joint
    assert np.all(model.damping > 0) and np.all(model.friction > 0)
