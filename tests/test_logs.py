"""Measured-log data path: derivatives against closed forms, trajectory
boundaries, resampling, file round trips, errors; a simulated arm's log to a
model exact against Pinocchio."""

import numpy as np
import pytest
from sklearn.model_selection import GroupKFold, cross_val_score

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import (
    JointLog,
    inverse_dynamics_from_log,
    load_robot,
    noise_std,
    read_joint_log,
)


def _cubic(t, n=2, seed=0):
    """q = a + b t + c t^2 + d t^3 per joint, with its exact derivatives."""
    a, b, c, d = np.random.default_rng(seed).normal(size=(4, n))
    q = a + b * t[:, None] + c * t[:, None] ** 2 + d * t[:, None] ** 3
    qd = b + 2 * c * t[:, None] + 3 * d * t[:, None] ** 2
    qdd = 2 * c + 6 * d * t[:, None]
    return q, qd, qdd


def test_cubic_trajectories_are_differentiated_exactly():
    """A cubic Savitzky-Golay filter differentiates a cubic exactly (to
    rounding), from logged velocities and from positions alone; the edges
    are trimmed by half a window."""
    t = np.arange(500) * 1e-3
    q, qd, qdd = _cubic(t)
    tau = np.ones_like(q)
    for logged in (qd, None):
        X, y, groups, report = inverse_dynamics_from_log(
            JointLog(t=t, q=q, qd=logged, tau=tau)
        )
        w = report["window"][0]
        assert w == 21  # 20 ms at 1 kHz, odd
        keep = slice(w // 2, 500 - w // 2)
        np.testing.assert_allclose(X[:, :2], q[keep], rtol=0, atol=1e-12)
        np.testing.assert_allclose(X[:, 2:4], qd[keep], rtol=0, atol=1e-8)
        np.testing.assert_allclose(X[:, 4:], qdd[keep], rtol=0, atol=1e-6)
        assert report["trimmed"] == w - 1 and report["kept"] == 500 - (w - 1)
        assert np.all(groups == 0)


def test_trajectories_are_filtered_apart():
    """Two trajectories back to back (a jump between them): each comes out as
    it does alone, labelled by its trajectory."""
    t = np.arange(300) * 1e-3
    q1, qd1, _ = _cubic(t, seed=1)
    q2, qd2, _ = _cubic(t, seed=2)
    q2 += 5.0
    log = JointLog(
        t=np.r_[t, t],
        q=np.vstack([q1, q2]),
        qd=np.vstack([qd1, qd2]),
        tau=np.ones((600, 2)),
        trajectory=np.r_[np.zeros(300), np.ones(300)],
    )
    X, _, groups, report = inverse_dynamics_from_log(log)
    alone = [
        inverse_dynamics_from_log(JointLog(t=t, q=a, qd=b, tau=np.ones((300, 2))))[0]
        for a, b in ((q1, qd1), (q2, qd2))
    ]
    np.testing.assert_array_equal(X, np.vstack(alone))
    assert report["n_trajectories"] == 2
    np.testing.assert_array_equal(np.unique(groups), [0.0, 1.0])


def test_irregular_time_is_resampled():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.8e-3, 1.2e-3, 400))
    q = np.c_[0.5 + 2.0 * t, -1.0 + 0.3 * t]  # linear: interpolation is exact
    X, _, _, report = inverse_dynamics_from_log(JointLog(t=t, q=q, tau=np.ones_like(q)))
    assert report["resampled"] == [0]
    np.testing.assert_allclose(X[:, 2:4], np.broadcast_to([2.0, 0.3], (len(X), 2)))
    np.testing.assert_allclose(X[:, 4:], 0.0, atol=1e-8)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_files_round_trip(tmp_path, suffix):
    t = np.arange(50) * 0.01
    q, qd, _ = _cubic(t, n=3)
    tau, traj = q * 2.0, (t > 0.25).astype(float)
    path = tmp_path / f"log{suffix}"
    if suffix == ".npz":
        np.savez(path, t=t, q=q, qd=qd, tau=tau, trajectory=traj)
    else:
        header = (
            ["t"]
            + [f"q{j}" for j in range(3)]
            + [f"qd{j}" for j in range(3)]
            + [f"tau{j}" for j in range(3)]
            + ["trajectory"]
        )
        rows = np.column_stack([t, q, qd, tau, traj])
        np.savetxt(path, rows, delimiter=",", header=",".join(header), comments="")
    log = read_joint_log(path)
    for name, ref in (
        ("t", t),
        ("q", q),
        ("qd", qd),
        ("tau", tau),
        ("trajectory", traj),
    ):
        np.testing.assert_allclose(getattr(log, name), ref, rtol=1e-15)


def test_logs_that_cannot_work_are_refused(tmp_path):
    t = np.arange(100) * 1e-3
    q, qd, _ = _cubic(t)
    bad = q.copy()
    bad[37, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite value at row 37"):
        JointLog(t=t, q=bad, tau=q)
    with pytest.raises(
        ValueError, match="does not increase within trajectory 0 at row 50"
    ):
        inverse_dynamics_from_log(JointLog(t=np.r_[t[:50], t[:50]], q=q, tau=q))
    with pytest.raises(ValueError, match="needs at least 41"):
        inverse_dynamics_from_log(JointLog(t=t[:30], q=q[:30], tau=q[:30]))
    still = q.copy()
    still[:, 1] = 0.2
    with pytest.raises(ValueError, match="joint 1 never moves"):
        inverse_dynamics_from_log(JointLog(t=t, q=still, tau=q))
    with pytest.warns(UserWarning, match="check the units"):
        inverse_dynamics_from_log(JointLog(t=t, q=q, tau=q * 1e6))
    with pytest.raises(ValueError, match="has no tau"):
        np.savez(tmp_path / "x.npz", t=t, q=q)
        read_joint_log(tmp_path / "x.npz")


def test_a_simulated_arms_log_gives_an_exact_model():
    """Sinusoidal trajectories of the 3-joint PUMA logged at 1 kHz (positions,
    velocities, Pinocchio's torques); the accelerations from the filter, the
    model fitted on three trajectories predicts the fourth's true torques."""
    robot = load_robot("puma560", n_joints=3)
    t = np.arange(2000) * 1e-3
    logs = []
    for k in range(4):
        rng = np.random.default_rng(k)
        amp, w, phase = (
            rng.uniform(0.3, 1.0, 3),
            rng.uniform(1, 4, 3),
            rng.uniform(0, 6, 3),
        )
        q = amp * np.sin(w * t[:, None] + phase)
        qd = amp * w * np.cos(w * t[:, None] + phase)
        qdd = -amp * w**2 * np.sin(w * t[:, None] + phase)
        tau = robot.inverse_dynamics(np.hstack([q, qd, qdd]))
        logs.append((q, qd, qdd, tau))
    log = JointLog(
        t=np.tile(t, 4),
        q=np.vstack([a[0] for a in logs]),
        qd=np.vstack([a[1] for a in logs]),
        tau=np.vstack([a[3] for a in logs]),
        trajectory=np.repeat(np.arange(4), len(t)),
    )
    X, y, groups, _ = inverse_dynamics_from_log(log, every=5)
    w = 21
    true_qdd = np.vstack([a[2][w // 2 : len(t) - w // 2][::5] for a in logs])
    assert np.abs(X[:, 6:] - true_qdd).max() < 1e-5 * np.abs(true_qdd).max()
    train = groups != 3
    model = KBMInverseDynamics(structure="lagrangian").fit(X[train], y[train])
    Xt = np.hstack([logs[3][0], logs[3][1], logs[3][2]])
    err = np.mean((model.predict(Xt) - logs[3][3]) ** 2, axis=0) / np.var(
        logs[3][3], axis=0
    )
    assert err.max() < 1e-8
    scores = cross_val_score(
        KBMInverseDynamics(structure="lagrangian"),
        X,
        y,
        groups=groups,
        cv=GroupKFold(4),
    )
    assert np.all(scores > 0.99)


@pytest.mark.parametrize("ros, stamped", [(1, True), (2, True), (2, False)])
def test_ros_bag_round_trip(tmp_path, ros, stamped):
    """A bag of JointState messages written here (joints listed in a
    different order in every other message, as drivers may) reads back to the
    same t, q, qd, tau; through the filter it gives what the arrays give."""
    pytest.importorskip("rosbags")
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
    JointState = store.types["sensor_msgs/msg/JointState"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    t = 1.5 + np.arange(200) * 1e-3
    q, qd, _ = _cubic(t - 1.5, n=3, seed=4)
    tau = 10.0 * q
    names = ["shoulder", "elbow", "wrist"]
    if ros == 1:
        from rosbags.rosbag1 import Writer

        path, serialize = tmp_path / "log.bag", store.serialize_ros1
        writer = Writer(path)
    else:
        from rosbags.rosbag2 import Writer

        path, serialize = tmp_path / "log_bag", store.serialize_cdr
        writer = Writer(path, version=8)
    with writer:
        conn = writer.add_connection(
            "/joint_states", "sensor_msgs/msg/JointState", typestore=store
        )
        for k in range(len(t)):
            order = [0, 1, 2] if k % 2 == 0 else [2, 0, 1]
            sec = int(t[k])
            stamp = Time(sec=sec, nanosec=int(round((t[k] - sec) * 1e9)))
            if not stamped:  # an unstamped header: the bag's time is used
                stamp = Time(sec=0, nanosec=0)
            head = dict(stamp=stamp, frame_id="")
            if ros == 1:
                head["seq"] = k
            msg = JointState(
                header=Header(**head),
                name=[names[j] for j in order],
                position=q[k, order],
                velocity=qd[k, order],
                effort=tau[k, order],
            )
            writer.write(conn, int(t[k] * 1e9), serialize(msg, JointState.__msgtype__))
    log = read_joint_log(path)
    np.testing.assert_allclose(log.t, t, rtol=0, atol=1e-9)
    for name, ref in (("q", q), ("qd", qd), ("tau", tau)):
        np.testing.assert_array_equal(getattr(log, name), ref)
    X, y, groups, _ = inverse_dynamics_from_log(log)
    X_ref, y_ref, _, _ = inverse_dynamics_from_log(JointLog(t=t, q=q, qd=qd, tau=tau))
    np.testing.assert_allclose(X, X_ref, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(y, y_ref)
    with pytest.raises(ValueError, match="no JointState topic '/other'"):
        read_joint_log(path, topic="/other")


def test_motor_side_log_through_a_coupled_wrist():
    """Motor angles and torques of a simulated arm with a coupled wrist (the
    Stäubli TX40's: motor 6 turns with joints 5 and 6) map back to the joint
    side exactly; the power is the same on both sides; the transmission is
    checked."""
    from sklearn_kbm.datasets import joint_side_log

    R = np.diag([32.0, 32.0, 45.0, -48.0, 45.0, 32.0])
    R[5, 4] = 32.0
    t = np.arange(400) * 2e-4
    q, qd, _ = _cubic(t, n=6, seed=3)
    tau = np.random.default_rng(4).normal(size=q.shape)
    offset = np.array([0.0, -np.pi / 2, np.pi / 2, 0.0, 0.0, 0.0])
    qm, qdm = (q - offset) @ R.T, qd @ R.T
    taum = np.linalg.solve(R.T, tau.T).T  # tau = R^T tau_motor
    log = joint_side_log(t, qm, taum, R, offset=offset, qd_motor=qdm)
    np.testing.assert_allclose(log.q, q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(log.qd, qd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(log.tau, tau, rtol=0, atol=1e-12)
    # virtual work: tau^T qd = tau_motor^T qd_motor, sample by sample
    np.testing.assert_allclose(
        np.sum(log.tau * log.qd, 1), np.sum(taum * qdm, 1), rtol=1e-12, atol=1e-12
    )
    # ratios alone: a diagonal transmission, signs kept
    diag = joint_side_log(t, qm, taum, np.diag(R))
    np.testing.assert_allclose(diag.q[:, 3], qm[:, 3] / -48.0)
    np.testing.assert_allclose(diag.tau[:, 5], 32.0 * taum[:, 5])
    with pytest.raises(ValueError, match="6 reduction ratios"):
        joint_side_log(t, qm, taum, [32.0, 32.0])
    with pytest.raises(ValueError, match="singular"):
        joint_side_log(t, qm, taum, np.zeros(6))
    with pytest.raises(ValueError, match="one column per motor"):
        joint_side_log(t, qm, taum[:, :5], R)


def _noisy_sines(sigma, n=30_000, seed=0):
    """Slow sinusoids at 1 kHz, velocities with white noise, and the exact
    accelerations."""
    t = np.arange(n) * 1e-3
    w = np.array([0.5, 1.3, 2.1])
    q = np.sin(w * t[:, None])
    qd = w * np.cos(w * t[:, None])
    qdd = -(w**2) * np.sin(w * t[:, None])
    noisy = qd + sigma * np.random.default_rng(seed).normal(size=qd.shape)
    return JointLog(t=t, q=q, qd=noisy, tau=np.ones_like(q)), qdd


def _qdd_rmse(log, qdd, window):
    """The acceleration error of the filtered log (against the closed form)
    and the filter's report."""
    X, _, _, report = inverse_dynamics_from_log(log, window=window)
    w = report["window"][0]
    err = np.sqrt(np.mean((X[:, 6:] - qdd[w // 2 : len(qdd) - w // 2]) ** 2))
    return float(err), report


def test_noise_std_recovers_white_noise_on_a_smooth_signal():
    for sigma in (1e-4, 2e-3):
        log, _ = _noisy_sines(sigma)
        np.testing.assert_allclose(noise_std(log.qd), sigma, rtol=0.03)
    assert np.all(noise_std(_noisy_sines(0.0)[0].qd) < 1e-10)


@pytest.mark.parametrize("sigma", [2e-4, 2e-3])
def test_auto_window_is_near_the_best_window(sigma):
    """The chosen window's acceleration error (against the closed form) is
    within 1.5x of the best of a grid of windows, and far below the 20 ms
    default's; its own estimate of that error is within a factor 2."""
    log, qdd = _noisy_sines(sigma)
    errors = {w: _qdd_rmse(log, qdd, w)[0] for w in (11, 21, 51, 101, 201, 401, 801)}
    auto, report = _qdd_rmse(log, qdd, "auto")
    assert auto <= 1.5 * min(errors.values())
    assert auto < errors[21] / 10
    choice = report["window_choice"]
    np.testing.assert_allclose(choice["noise_std"], sigma, rtol=0.05)
    estimate = min(choice["estimated_rmse"])
    assert auto / 2 < estimate < 2 * auto
    assert choice["chosen"] == report["window"][0]


def test_auto_window_of_a_noise_free_cubic_is_exact():
    t = np.arange(2000) * 1e-3
    q, qd, qdd = _cubic(t)
    for logged in (qd, None):
        X, _, _, report = inverse_dynamics_from_log(
            JointLog(t=t, q=q, qd=logged, tau=np.ones_like(q)), window="auto"
        )
        w = report["window"][0]
        np.testing.assert_allclose(X[:, 4:], qdd[w // 2 : 2000 - w // 2], atol=1e-6)
    with pytest.raises(ValueError, match="odd integer, None or 'auto'"):
        inverse_dynamics_from_log(JointLog(t=t, q=q, tau=q), window="best")
