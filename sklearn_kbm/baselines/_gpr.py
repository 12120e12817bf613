"""make_gpr: Gaussian process regression as the inverse-dynamics literature tunes it."""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from ._ard_gpr import ARDGaussianProcessRegressor

__all__ = ["PerOutputRegressor", "make_gpr"]


class PerOutputRegressor(RegressorMixin, BaseEstimator):
    """One clone of ``estimator`` per output column, with ``return_std``.

    Like scikit-learn's ``MultiOutputRegressor`` (each output gets its own
    hyper-parameters: for a GPR its own length scales and noise level), and
    ``predict(X, return_std=True)`` stacks the outputs' standard deviations.

    Parameters
    ----------
    estimator : estimator
        A regressor whose ``predict`` accepts ``return_std`` if that is used.

    Attributes
    ----------
    estimators_ : list of estimators
        One fitted clone per output.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.linear_model import BayesianRidge
    >>> from sklearn_kbm.baselines import PerOutputRegressor
    >>> X = np.arange(20.0)[:, None]
    >>> m = PerOutputRegressor(BayesianRidge()).fit(X, np.c_[X, -3 * X])
    >>> m.predict([[1.0]], return_std=True)[0].round(3)
    array([[ 1., -3.]])
    """

    def __init__(self, estimator):
        self.estimator = estimator

    def fit(self, X, y):
        """Fit one clone per column of ``y``.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Training inputs.
        y : array-like of shape (n_samples, n_outputs)
            Training targets, one clone per column.

        Returns
        -------
        self : PerOutputRegressor
            The fitted model.
        """
        y = np.asarray(y)
        Y = y.reshape(len(y), -1)
        self.estimators_ = [
            clone(self.estimator).fit(X, Y[:, j]) for j in range(Y.shape[1])
        ]
        return self

    def predict(self, X, return_std=False):
        """Stack the outputs' predictions (and standard deviations).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        return_std : bool, default=False
            Also return each output's predictive standard deviation (the
            clones must support ``return_std``).

        Returns
        -------
        y : ndarray of shape (n_samples, n_outputs)
            The predictions.
        y_std : ndarray of shape (n_samples, n_outputs)
            Their standard deviations; only if ``return_std``.
        """
        if not return_std:
            return np.column_stack([e.predict(X) for e in self.estimators_])
        parts = [e.predict(X, return_std=True) for e in self.estimators_]
        return (
            np.column_stack([p[0] for p in parts]),
            np.column_stack([p[1] for p in parts]),
        )


def make_gpr(
    n_features: int,
    *,
    n_restarts_optimizer: int = 2,
    length_scale: float = 1.0,
    noise_level: float = 1e-2,
    per_output: bool = False,
    random_state=None,
):
    """Standardised inputs -> GPR with ``C * ARD-RBF + white noise``, ``normalize_y``.

    One length scale per input (automatic relevance determination), signal
    variance and noise level all learned by maximising the log marginal
    likelihood with ``n_restarts_optimizer`` random restarts (the set-up of
    Rasmussen & Williams and of Nguyen-Tuong et al. for inverse dynamics).
    With ``per_output=True`` each output (joint torque) gets its own GPR, its
    own length scales and its own noise level: the set-up of the
    inverse-dynamics literature (one GP per joint), and the strongest
    baseline; with ``False`` the outputs share the kernel hyper-parameters
    (scikit-learn's multi-output GPR). The regressor is scikit-learn's
    ``GaussianProcessRegressor`` with an exact likelihood gradient that
    needs no ``n x n x d`` array (:class:`ARDGaussianProcessRegressor`; at
    2,000 samples and 12 inputs one evaluation took 0.29 s against 15.4 s),
    so that the hyper-parameters are learned on every training sample.

    Parameters
    ----------
    n_features : int
        Number of inputs (one length scale each).
    n_restarts_optimizer : int, default=2
        Random restarts of the likelihood optimiser, besides the start at the
        initial values.
    length_scale : float, default=1.0
        Initial length scale (standardised units).
    noise_level : float, default=1e-2
        Initial noise variance (in units of the normalised targets).
    per_output : bool, default=False
        One GPR per output column (:class:`PerOutputRegressor`).
    random_state : int or None
        Seed of the optimiser's random restarts.

    Returns
    -------
    model : Pipeline or PerOutputRegressor
        ``StandardScaler`` then ``ARDGaussianProcessRegressor``; the fitted kernel is
        ``model[-1].kernel_`` (per output: ``model.estimators_[j][-1].kernel_``).

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm.baselines import make_gpr
    >>> X = np.linspace(0, 1, 20)[:, None]
    >>> gpr = make_gpr(1, n_restarts_optimizer=0, random_state=0).fit(X, np.sin(6 * X[:, 0]))
    >>> bool(abs(gpr.predict([[0.5]])[0] - np.sin(3.0)) < 0.05)
    True
    """
    kernel = ConstantKernel(1.0, (1e-3, 1e3)) * RBF(
        length_scale=[float(length_scale)] * int(n_features),
        length_scale_bounds=(1e-2, 1e3),
    ) + WhiteKernel(noise_level=noise_level, noise_level_bounds=(1e-10, 1e1))
    gpr = ARDGaussianProcessRegressor(
        kernel=kernel,
        normalize_y=True,
        n_restarts_optimizer=n_restarts_optimizer,
        random_state=random_state,
    )
    pipe = Pipeline([("scale", StandardScaler()), ("gpr", gpr)])
    return PerOutputRegressor(pipe) if per_output else pipe
