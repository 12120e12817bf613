"""The residual change detector: its false-alarm rate on the noise it is
calibrated for, and its delay after a change."""

import numpy as np
import pytest

from sklearn_kbm import ResidualChangeDetector


@pytest.mark.parametrize("n", [3, 7])
def test_false_alarm_rate_at_most_the_asked_one(n):
    """Gaussian residuals at the stated noise: the alarm rate over 2e5 steps
    is at most the asked 1e-3 per step (the approximation is conservative;
    a detector with a wrong threshold scale would raise hundreds)."""
    rng = np.random.default_rng(n)
    sigma = rng.uniform(0.5, 2.0, n)
    detector = ResidualChangeDetector(sigma, false_alarms_per_step=1e-3)
    r = rng.normal(size=(200_000, n)) * sigma
    alarms = sum(detector.update(x) for x in r)
    assert alarms <= 1e-3 * 200_000, alarms
    assert detector.n_alarms == alarms


def test_a_change_is_flagged_soon_and_its_start_found():
    rng = np.random.default_rng(0)
    sigma = np.array([1.0, 0.5, 2.0, 1.0])
    detector = ResidualChangeDetector(sigma)  # one false alarm per 3.6e6
    r = rng.normal(size=(3000, 4)) * sigma
    r[2000:] += 3 * sigma  # three noise levels on every joint
    alarms = [k for k, x in enumerate(r) if detector.update(x)]
    assert alarms and alarms[0] >= 2000
    assert alarms[0] - 2000 <= 10
    # the statistic restarted at the alarm; the first alarm's start:
    d2 = ResidualChangeDetector(sigma)
    for x in r[: alarms[0] + 1]:
        d2.update(x)
    assert 1990 <= d2.change_start <= 2000


def test_errors():
    with pytest.raises(ValueError, match="positive"):
        ResidualChangeDetector([1.0, 0.0])
    with pytest.raises(ValueError, match="false_alarms_per_step"):
        ResidualChangeDetector([1.0], false_alarms_per_step=2.0)
