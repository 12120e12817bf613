"""Time alignment of a log's signals: the velocities' delay measured against
the injected one, and a simulated arm's delayed log aligned back to the
torques Pinocchio gives."""

import numpy as np
import pytest

from sklearn_kbm.datasets import (
    JointLog,
    estimate_velocity_delay,
    inverse_dynamics_from_log,
    load_robot,
)


def _sines(t, n=3, seed=0, delay=0.0):
    """Sums of two sines per joint at time ``t - delay``, with their exact
    first and second derivatives."""
    rng = np.random.default_rng(seed)
    amp = rng.uniform(0.2, 0.8, (2, n))
    w = rng.uniform(0.5, 3.0, (2, n))
    ph = rng.uniform(0, 6, (2, n))
    s = (t - delay)[:, None, None] * w + ph  # (n_t, 2, n)
    q = (amp * np.sin(s)).sum(1)
    qd = (amp * w * np.cos(s)).sum(1)
    qdd = (-amp * w**2 * np.sin(s)).sum(1)
    return q, qd, qdd


def _log(t, position_delay, velocity_delay, n_traj=2, noise=0.0):
    """A PUMA-3 log whose positions lag the torques by ``position_delay`` and
    whose velocities lag the positions by ``velocity_delay`` (seconds)."""
    robot = load_robot("puma560", n_joints=3)
    rng = np.random.default_rng(1)
    parts = []
    for k in range(n_traj):
        q, qd, qdd = _sines(t, seed=k)
        tau = robot.inverse_dynamics(np.hstack([q, qd, qdd]))
        q_log = _sines(t, seed=k, delay=position_delay)[0]
        qd_log = _sines(t, seed=k, delay=position_delay + velocity_delay)[1]
        qd_log = qd_log + noise * rng.normal(size=qd_log.shape)
        parts.append((q_log, qd_log, tau))
    return robot, JointLog(
        t=np.tile(t, n_traj),
        q=np.vstack([p[0] for p in parts]),
        qd=np.vstack([p[1] for p in parts]),
        tau=np.vstack([p[2] for p in parts]),
        trajectory=np.repeat(np.arange(n_traj), len(t)),
    )


@pytest.mark.parametrize("delay", [0.014, -0.007, 0.0])
def test_velocity_delay_is_measured(delay):
    """At 100 Hz, a velocity delay of a fraction of a sample is recovered to
    1e-5 s pooled and per joint; the positions' delay does not enter."""
    t = np.arange(3000) * 0.01
    _, log = _log(t, position_delay=0.02, velocity_delay=delay)
    pooled, per_joint = estimate_velocity_delay(log, window=21)
    assert abs(pooled - delay) < 1e-5
    np.testing.assert_allclose(per_joint, delay, rtol=0, atol=1e-5)


def test_velocity_delay_under_noise():
    """White velocity noise (about 2 % of the velocities' RMS) moves the
    estimate by less than a twentieth of a sample."""
    t = np.arange(3000) * 0.01
    _, log = _log(t, position_delay=0.0, velocity_delay=0.014, noise=0.01)
    pooled, _ = estimate_velocity_delay(log, window=21)
    assert abs(pooled - 0.014) < 5e-4


def test_delays_align_the_log_with_its_torques():
    """A 1 kHz log with positions 5 ms and velocities 8.5 ms behind the
    torques: aligned (given delays, or the velocities' delay measured),
    Pinocchio's torques of the aligned ``X`` are the logged ones to 1e-9
    nMSE; unaligned they miss by orders of magnitude more."""
    t = np.arange(4000) * 1e-3
    robot, log = _log(t, position_delay=0.005, velocity_delay=0.0035)

    def nmse(X, y):
        return np.mean((robot.inverse_dynamics(X) - y) ** 2, 0) / np.var(y, 0)

    X0, y0, _, report0 = inverse_dynamics_from_log(log)
    assert report0["dropped_by_delays"] == 0
    for vd in (0.0035, "auto"):
        X, y, groups, report = inverse_dynamics_from_log(
            log, position_delay=0.005, velocity_delay=vd
        )
        assert nmse(X, y).max() < 1e-9
        assert nmse(X0, y0).min() > 1e3 * nmse(X, y).max()
        # ceil(8.5) samples at each trajectory's end, where the velocities
        # read later would be extrapolated
        assert report["dropped_by_delays"] == 2 * 9
        assert X.shape[0] == X0.shape[0] - 2 * 9
        assert report["position_delay"] == 0.005
        assert abs(report["velocity_delay"] - 0.0035) < 1e-6
        assert np.bincount(groups).tolist() == [X.shape[0] // 2] * 2
    assert len(report["velocity_delay_per_joint"]) == 3


def test_negative_position_delay_drops_the_start():
    """Positions that lead the torques (a negative delay) are read earlier:
    the first rows go."""
    t = np.arange(2000) * 1e-3
    robot, log = _log(t, position_delay=-0.003, velocity_delay=0.0, n_traj=1)
    X, y, _, report = inverse_dynamics_from_log(log, position_delay=-0.003)
    assert report["dropped_by_delays"] == 3
    err = np.mean((robot.inverse_dynamics(X) - y) ** 2, 0) / np.var(y, 0)
    assert err.max() < 1e-9


def test_delays_that_cannot_work_are_refused():
    t = np.arange(500) * 1e-3
    q, qd, _ = _sines(t)
    no_velocities = JointLog(t=t, q=q, qd=None, tau=q)
    with pytest.raises(ValueError, match="no velocities"):
        estimate_velocity_delay(no_velocities)
    with pytest.raises(ValueError, match="needs logged velocities"):
        inverse_dynamics_from_log(no_velocities, velocity_delay="auto")
    log = JointLog(t=t, q=q, qd=qd, tau=q)
    with pytest.raises(ValueError, match="number of seconds or 'auto'"):
        inverse_dynamics_from_log(log, velocity_delay="median")
    with pytest.raises(ValueError, match="position_delay is 5.0 s"):
        inverse_dynamics_from_log(log, position_delay=5.0)
    # without logged velocities a velocity delay has nothing to act on
    X, *_, report = inverse_dynamics_from_log(no_velocities, velocity_delay=0.01)
    assert report["velocity_delay"] == 0.0
