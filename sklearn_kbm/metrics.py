"""Scale-free errors for multi-joint torques.

Joint torques of one arm differ by orders of magnitude (PUMA 560: about 30 N m
on joint 2, 0.01 N m on joint 4). scikit-learn's uniform R² and MSE are then
dominated by one joint; the normalised MSE of each joint (its MSE over the
variance of its true torques) is scale-free, and its mean or worst value over
the joints is what the benchmarks report.

A log's samples are not independent: :func:`autocorrelation_time` says how
many samples of a residual count as one (its integrated autocorrelation time),
per joint, within trajectories.
"""

from __future__ import annotations

import numpy as np
from sklearn.metrics import make_scorer
from sklearn.utils.validation import check_consistent_length

__all__ = [
    "autocorrelation_time",
    "nmse_scorer",
    "normalized_mean_squared_error",
    "worst_joint_nmse_scorer",
]

#: Sokal's window: the sum of autocorrelations stops at the first lag ``M``
#: with ``M >= AUTOCORR_WINDOW * tau(M)``.
AUTOCORR_WINDOW = 5.0


def normalized_mean_squared_error(y_true, y_pred, *, multioutput="uniform_average"):
    """MSE of each output divided by the variance of its true values.

    Parameters
    ----------
    y_true : array-like of shape (n_samples,) or (n_samples, n_outputs)
        True targets.
    y_pred : array-like of shape (n_samples,) or (n_samples, n_outputs)
        Predictions.
    multioutput : {"uniform_average", "max", "raw_values"}, default="uniform_average"
        Mean over the outputs, the worst output, or one value per output.

    Returns
    -------
    nmse : float or ndarray of shape (n_outputs,)
        0 is perfect; 1 is as good as predicting each output's mean.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm.metrics import normalized_mean_squared_error
    >>> y = np.c_[[0.0, 1.0, 2.0], [0.0, 0.01, 0.02]]
    >>> normalized_mean_squared_error(y, y + [0.0, 0.01], multioutput="raw_values")
    array([0. , 1.5])
    """
    y_true = np.asarray(y_true, dtype=float)
    y_pred = np.asarray(y_pred, dtype=float)
    check_consistent_length(y_true, y_pred)
    if y_true.shape != y_pred.shape:
        raise ValueError(
            f"y_true has shape {y_true.shape} and y_pred {y_pred.shape}; "
            f"they must be equal."
        )
    Yt = y_true.reshape(len(y_true), -1)
    Yp = y_pred.reshape(len(y_pred), -1)
    var = np.var(Yt, axis=0)
    if np.any(var <= 0):
        raise ValueError(
            "an output of y_true is constant; its normalised MSE is undefined."
        )
    raw = np.mean((Yp - Yt) ** 2, axis=0) / var
    if multioutput == "raw_values":
        return raw
    if multioutput == "max":
        return float(raw.max())
    if multioutput == "uniform_average":
        return float(raw.mean())
    raise ValueError(
        f"multioutput must be 'uniform_average', 'max' or 'raw_values'; "
        f"got {multioutput!r}."
    )


#: Scorer for ``GridSearchCV(scoring=...)``: minus the mean normalised MSE
#: over the joints (greater is better, as scikit-learn's scorers are).
nmse_scorer = make_scorer(normalized_mean_squared_error, greater_is_better=False)

#: Scorer of the worst joint's normalised MSE (negated).
worst_joint_nmse_scorer = make_scorer(
    normalized_mean_squared_error, greater_is_better=False, multioutput="max"
)


def autocorrelation_time(residuals, *, groups=None) -> np.ndarray:
    """Integrated autocorrelation time of each column of a time series.

    ``tau = 1 + 2 sum_{k=1}^{M} rho_k``, with ``rho_k`` the autocorrelation at
    lag ``k`` (pooled over trajectories, never across their boundaries) and
    Sokal's window: the first ``M >= 5 tau(M)``. A residual of ``n`` samples
    in time order holds about ``n / tau`` independent ones: what the noise
    model of a Bayesian fit assumes it has. Rows of a 1 kHz log, or rows
    picked from it in time order, have ``tau`` far above 1 where a model's
    error is a slow function of the motion.

    Parameters
    ----------
    residuals : array-like of shape (n_samples,) or (n_samples, n_outputs)
        In time order within each trajectory (e.g. torques minus a model's
        predictions).
    groups : array-like of shape (n_samples,) or None, default=None
        Trajectory of each row (as returned by
        :func:`~sklearn_kbm.datasets.inverse_dynamics_from_log`); None: one
        trajectory.

    Returns
    -------
    tau : ndarray of shape (n_outputs,)
        At least 1 (white noise: 1; an AR(1) process of coefficient ``a``:
        ``(1 + a) / (1 - a)``).

    Examples
    --------
    White noise, and an AR(1) process ``e_t = 0.8 e_(t-1) + w_t`` (``tau`` 9):

    >>> import numpy as np
    >>> from scipy.signal import lfilter
    >>> from sklearn_kbm.metrics import autocorrelation_time
    >>> w = np.random.default_rng(0).normal(size=(100000, 2))
    >>> e = np.c_[w[:, 0], lfilter([1.0], [1.0, -0.8], w[:, 1])]
    >>> autocorrelation_time(e).round(1)
    array([1. , 9.3])
    """
    R = np.asarray(residuals, dtype=float)
    R = R.reshape(R.shape[0], -1)
    n = R.shape[0]
    if n < 2:
        raise ValueError(
            f"residuals has {n} rows; an autocorrelation needs at least 2."
        )
    labels = np.zeros(n, dtype=int) if groups is None else np.asarray(groups)
    if labels.shape != (n,):
        raise ValueError(
            f"groups has shape {labels.shape}; it needs one trajectory label per "
            f"row ({n},)."
        )
    _, labels = np.unique(labels, return_inverse=True)
    longest = int(np.bincount(labels).max())
    acov = np.zeros((longest, R.shape[1]))
    for g in range(labels.max() + 1):  # a loop over trajectories, not samples
        x = R[labels == g]
        x = x - x.mean(axis=0)
        size = 1 << int(2 * x.shape[0] - 1).bit_length()  # zero-padded: no wrap
        f = np.fft.rfft(x, n=size, axis=0)
        acov[: x.shape[0]] += np.fft.irfft(f * np.conj(f), n=size, axis=0)[: x.shape[0]]
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = acov / acov[0]
    rho = np.nan_to_num(rho)  # a column that is constant: no correlation
    taus = 2.0 * np.cumsum(rho, axis=0) - 1.0
    lags = np.arange(longest)[:, None]
    inside = lags < AUTOCORR_WINDOW * taus
    window = np.where(inside.all(axis=0), longest - 1, np.argmin(inside, axis=0))
    tau = taus[window, np.arange(R.shape[1])]
    return np.maximum(tau, 1.0)
