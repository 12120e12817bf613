"""Scale-free errors for multi-joint torques.

Joint torques of one arm differ by orders of magnitude (PUMA 560: about 30 N m
on joint 2, 0.01 N m on joint 4). scikit-learn's uniform R² and MSE are then
dominated by one joint; the normalised MSE of each joint (its MSE over the
variance of its true torques) is scale-free, and its mean or worst value over
the joints is what the benchmarks report.
"""

from __future__ import annotations

import numpy as np
from sklearn.metrics import make_scorer
from sklearn.utils.validation import check_consistent_length

__all__ = ["nmse_scorer", "normalized_mean_squared_error", "worst_joint_nmse_scorer"]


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
