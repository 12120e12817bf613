"""A change of the dynamics (a grasp, a release, a collision) from torque
residuals: a CUSUM test calibrated on the model's own noise."""

from __future__ import annotations

import numpy as np
from scipy import optimize

__all__ = ["ResidualChangeDetector"]


class ResidualChangeDetector:
    """Flag a change of the arm's dynamics from one torque residual per step.

    Each step's residual ``r`` (measured torques less the model's), scaled
    by the model's noise per joint, gives ``s = sum_j (r_j / sigma_j)^2``:
    chi-squared with ``n_joints`` degrees of freedom while the model holds.
    A one-sided CUSUM on it,

    .. math:: g_k = \\max(0,\\ g_{k-1} + s_k - n - \\nu),

    raises an alarm when ``g_k > h`` and reports the change's start as the
    step after the last one at which ``g`` was 0. The drift ``nu`` is
    ``drift_sd`` standard deviations of ``s`` (``sqrt(2 n)``); the threshold
    ``h`` gives the asked mean run length between false alarms by
    Siegmund's approximation for chi-squared steps. After an alarm the
    statistic restarts at 0 (a change that persists raises more alarms until
    the model follows it).

    Parameters
    ----------
    noise_std : array-like of shape (n_joints,)
        The model's noise per joint (``noise_std_`` of a fitted estimator).
    false_alarms_per_step : float, default=1 / 3.6e6
        Target false-alarm rate per step (default: one per hour at 1 kHz).
    drift_sd : float, default=1.0
        ``nu`` in standard deviations of ``s``: changes that raise the
        mean of ``s`` by less than this are not looked for; smaller values
        find smaller changes sooner and raise more false alarms on real
        residuals, whose model error is correlated along a trajectory
        (measured on a 7-joint Panda learned at 5 % noise, an hour of
        unloaded motion at 1 kHz: 0 false alarms at 1.0, 4 at 0.25 where 1
        was asked; a 0.5 kg grasp flagged after 276 ms and 60 ms). On
        Gaussian residuals the rate is an eighth of the asked one at 1.0,
        half at 0.25.

    Attributes
    ----------
    threshold : float
        ``h``.
    statistic : float
        ``g`` now.
    n_alarms : int
    change_start : int or None
        The step at which the last flagged change began.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm import ResidualChangeDetector
    >>> rng = np.random.default_rng(0)
    >>> detector = ResidualChangeDetector(np.ones(3))
    >>> r = rng.normal(size=(2000, 3))
    >>> r[1000:, 0] += 4.0          # a change at step 1000
    >>> alarms = [k for k, x in enumerate(r) if detector.update(x)]
    >>> first = alarms[0]
    >>> first - 1000 < 20, first >= 1000
    (True, True)
    """

    def __init__(self, noise_std, *, false_alarms_per_step=1 / 3.6e6, drift_sd=1.0):
        sigma = np.asarray(noise_std, dtype=float).reshape(-1)
        if sigma.size == 0 or not np.all(sigma > 0):
            raise ValueError(
                f"noise_std must be positive per joint; got {noise_std!r}."
            )
        if not 0 < false_alarms_per_step < 1:
            raise ValueError(
                f"false_alarms_per_step must be in (0, 1); got {false_alarms_per_step!r}."
            )
        self.noise_std = sigma
        n = sigma.size
        self.n_joints = n
        self.drift = drift_sd * np.sqrt(2.0 * n)
        # Siegmund's approximation of the CUSUM's mean run length between
        # false alarms, ARL = (exp(theta h) - theta h - 1) / (theta nu), with
        # theta > 0 the root of E exp(theta (s - n - nu)) = 1 for chi-squared
        # s: -n/2 log(1 - 2 theta) = theta (n + nu)
        k = n + self.drift
        theta = optimize.brentq(
            lambda t: -0.5 * n * np.log1p(-2 * t) - t * k, 1e-9, 0.5 - 1e-12
        )
        arl = 1.0 / false_alarms_per_step
        self.threshold = float(
            optimize.brentq(
                lambda h: np.expm1(theta * h) - theta * h - arl * theta * self.drift,
                0.0,
                (np.log1p(arl * theta * self.drift) + np.log(arl) + 10.0) / theta,
            )
        )
        self.statistic = 0.0
        self.n_steps = 0
        self.n_alarms = 0
        self.change_start = None
        self._zero = 0

    def update(self, residual) -> bool:
        """One step: ``True`` when a change is flagged.

        Parameters
        ----------
        residual : array-like of shape (n_joints,)
            Measured torques less the model's (N m).

        Returns
        -------
        alarm : bool
            Whether a change is flagged at this step (``change_start`` then
            says where it began).
        """
        z = np.asarray(residual, dtype=float) / self.noise_std
        s = float(z @ z)
        g = self.statistic + s - self.n_joints - self.drift
        if g <= 0:
            g = 0.0
            self._zero = self.n_steps
        self.n_steps += 1
        if g > self.threshold:
            self.n_alarms += 1
            self.change_start = self._zero + 1
            self.statistic = 0.0
            self._zero = self.n_steps
            return True
        self.statistic = g
        return False
