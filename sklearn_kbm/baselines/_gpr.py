"""make_gpr: Gaussian process regression as the inverse-dynamics literature tunes it."""

from __future__ import annotations

from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

__all__ = ["make_gpr"]


def make_gpr(
    n_features: int,
    *,
    n_restarts_optimizer: int = 2,
    length_scale: float = 1.0,
    noise_level: float = 1e-2,
    random_state=None,
) -> Pipeline:
    """Standardised inputs -> GPR with ``C * ARD-RBF + white noise``, ``normalize_y``.

    One length scale per input (automatic relevance determination), signal
    variance and noise level all learned by maximising the log marginal
    likelihood with ``n_restarts_optimizer`` random restarts (the set-up of
    Rasmussen & Williams and of Nguyen-Tuong et al. for inverse dynamics).
    Multi-output targets share the kernel hyperparameters.

    Parameters
    ----------
    n_features : int
        Number of inputs (one length scale each).
    n_restarts_optimizer : int, default=2
    length_scale : float, default=1.0
        Initial length scale (standardised units).
    noise_level : float, default=1e-2
        Initial noise variance (in units of the normalised targets).
    random_state : int or None

    Returns
    -------
    model : Pipeline
        ``StandardScaler`` then ``GaussianProcessRegressor``; the fitted kernel is
        ``model[-1].kernel_``.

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
    gpr = GaussianProcessRegressor(
        kernel=kernel,
        normalize_y=True,
        n_restarts_optimizer=n_restarts_optimizer,
        random_state=random_state,
    )
    return Pipeline([("scale", StandardScaler()), ("gpr", gpr)])
