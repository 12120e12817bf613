"""FIGAROH's identification as a peer (``FigarohIdentification``, the method
``figaroh`` of ``kbm-bench --log``), against Pinocchio's torques of the
simulated arm. Skipped where FIGAROH (the ``figaroh`` extra) is not
installed."""

import json

import numpy as np
import pytest

from sklearn_kbm.baselines import RigidBodyRegressor
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
from sklearn_kbm.experiments import (
    LOG_METHODS,
    FigarohIdentification,
    figaroh_config,
    log_method,
    main,
)

pytest.importorskip("figaroh")


def _relative(p, y):
    return np.abs(p - y).max() / np.abs(y).max()


@pytest.mark.parametrize(
    ("name", "n_joints", "friction"),
    [("puma560", 3, True), ("ur5", 6, False), ("panda", 7, False)],
)
def test_noise_free_torques_are_pinocchios(name, n_joints, friction):
    """Noise-free rows: FIGAROH's base parameters (friction and offsets
    included: an asymmetric Coulomb level is a symmetric one plus an offset)
    reproduce RNEA with friction at new states."""
    robot = load_robot(name, n_joints=n_joints, friction=friction)
    X, y = make_inverse_dynamics(robot, 400, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 200, random_state=1)
    model = FigarohIdentification(robot=robot).fit(X, y)
    assert _relative(model.predict(Xt), yt) < 1e-9
    # the rigid-body parameters are not all identifiable: fewer base
    # parameters than the 10 per link plus 4 per joint of the regressor
    assert 0 < model.n_base_params_ < 14 * n_joints


def test_agrees_with_the_package_identification_on_noisy_rows():
    """On the same noisy rows, ordinary least squares over the same span:
    FIGAROH and RigidBodyRegressor (friction, armature) predict alike."""
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y0 = make_inverse_dynamics(robot, 600, random_state=2)
    y = y0 + np.random.default_rng(3).normal(0, 0.05 * y0.std(0), y0.shape)
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=4)
    fig = FigarohIdentification(robot=robot, wls=False).fit(X, y)
    ours = RigidBodyRegressor(robot=robot, friction=True, armature=True).fit(X, y)
    err_fig = np.mean((fig.predict(Xt) - yt) ** 2)
    err_ours = np.mean((ours.predict(Xt) - yt) ** 2)
    assert err_fig == pytest.approx(err_ours, rel=0.1)


def test_a_log_method_of_kbm_bench(tmp_path):
    """``figaroh`` is a ``--log`` method that needs the kinematics; its row
    on a simulated log with friction is exact."""
    assert "figaroh" in LOG_METHODS
    robot = load_robot("puma560", n_joints=3, friction=True)
    est = log_method(
        "figaroh", 3, physics=RigidBodyRegressor(robot=robot, friction=True)
    )
    assert isinstance(est, FigarohIdentification) and est.robot is robot
    t = np.arange(1500) * 2e-3
    qs, qds, taus = [], [], []
    for k in range(4):
        rng = np.random.default_rng(k)
        amp, w, ph = rng.uniform(0.3, 1, 3), rng.uniform(1, 4, 3), rng.uniform(0, 6, 3)
        q = amp * np.sin(w * t[:, None] + ph)
        qd = amp * w * np.cos(w * t[:, None] + ph)
        qdd = -amp * w**2 * np.sin(w * t[:, None] + ph)
        qs.append(q), qds.append(qd)
        taus.append(robot.inverse_dynamics(np.hstack([q, qd, qdd])))
    path = tmp_path / "arm.npz"
    np.savez(
        path,
        t=np.tile(t, 4),
        q=np.vstack(qs),
        qd=np.vstack(qds),
        tau=np.vstack(taus),
        trajectory=np.repeat(np.arange(4), t.size),
    )
    argv = ["--log", str(path), "--urdf", "puma560:3", "--sizes", "300"]
    argv += ["--methods", "figaroh", "--quiet", "--out", str(tmp_path)]
    assert main(argv) == 0
    rows = json.loads((tmp_path / "log_results.json").read_text())["rows"]
    assert [r["method"] for r in rows] == ["figaroh"]
    # the filter's derivatives, not the model, limit the fit
    assert rows[0]["tests"]["all test trajectories"]["nmse"] < 1e-4


def test_errors_say_what_is_expected():
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 50, random_state=0)
    with pytest.raises(ValueError, match=r"3\*3 = 9 columns \[q, qd, qdd\]"):
        FigarohIdentification(robot=robot).fit(X[:, :6], y)
    with pytest.raises(ValueError, match="needs robot="):
        FigarohIdentification().fit(X, y)


def test_config_names_the_columns():
    text = figaroh_config(name="arm", joints=["a", "b"], friction=False)
    assert 'active_joints: ["a", "b"]' in text
    assert "friction: false" in text and "actuator_inertia: true" in text


def test_pickles_and_predicts_the_same():
    import pickle

    robot = load_robot("ur5", n_joints=2)
    X, y = make_inverse_dynamics(robot, 100, random_state=0)
    model = FigarohIdentification(robot=robot).fit(X, y)
    again = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(again.predict(X), model.predict(X))
    assert _relative(again.predict(X), y) < 1e-9
