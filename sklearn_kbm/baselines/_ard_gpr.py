"""A GaussianProcessRegressor whose ARD likelihood gradient costs O(n^2 d), not O(n^2 d) memory."""

from __future__ import annotations

import numpy as np
from scipy import linalg
from scipy.linalg import lapack
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import (
    RBF,
    ConstantKernel,
    Product,
    Sum,
    WhiteKernel,
)

__all__ = ["ARDGaussianProcessRegressor"]


def _is_ard_kernel(kernel) -> bool:
    """``ConstantKernel * RBF + WhiteKernel`` with every hyper-parameter free."""
    return (
        isinstance(kernel, Sum)
        and isinstance(kernel.k1, Product)
        and isinstance(kernel.k1.k1, ConstantKernel)
        and isinstance(kernel.k1.k2, RBF)
        and isinstance(kernel.k2, WhiteKernel)
        and not any(h.fixed for h in kernel.hyperparameters)
    )


class ARDGaussianProcessRegressor(GaussianProcessRegressor):
    """scikit-learn's ``GaussianProcessRegressor`` with a faster exact gradient
    of the log marginal likelihood for the kernel ``C * RBF(l) + White(s)``.

    The model, the likelihood, the optimiser and every attribute are those of
    the parent class. Only :meth:`log_marginal_likelihood` differs, and only
    for that kernel: scikit-learn forms the ``n x n x (d + 2)`` array of
    kernel derivatives (448 MB at 2,000 samples and 12 inputs) and ``K^-1`` by
    two triangular solves; here, with ``W = a a^T - K^-1`` (``a = K^-1 y``)
    and ``M = W o K_f`` (``K_f = C * RBF``, ``o`` elementwise), the gradient
    with respect to ``log l_d`` is ``sum_i z_id^2 (M 1)_i - (Z^T M Z)_dd``
    (``Z = X / l``), that to ``log C`` is ``sum(M) / 2`` and that to ``log s``
    is ``s tr(W) / 2``: matrix products of ``O(n^2 d)`` and ``K^-1`` from the
    Cholesky factor (``potri``). Any other kernel uses the parent's code.

    Parameters
    ----------
    kernel : kernel instance, default=None
        As in ``GaussianProcessRegressor``; the fast gradient applies to
        ``ConstantKernel * RBF(length_scale=array) + WhiteKernel`` with
        every hyper-parameter free.
    alpha : float or ndarray of shape (n_samples,), default=1e-10
        Value added to the diagonal of the kernel matrix.
    optimizer : "fmin_l_bfgs_b" or callable, default="fmin_l_bfgs_b"
        The optimiser of the kernel's hyper-parameters.
    n_restarts_optimizer : int, default=0
        Restarts of the optimiser from random hyper-parameters.
    normalize_y : bool, default=False
        Standardise the targets before fitting.
    copy_X_train : bool, default=True
        Store a copy of the training inputs.
    n_targets : int, default=None
        Number of target dimensions (for sampling before ``fit``).
    random_state : int, RandomState instance or None, default=None
        Seed of the optimiser's restarts.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
    >>> from sklearn_kbm.baselines import ARDGaussianProcessRegressor
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, (40, 2))
    >>> k = ConstantKernel() * RBF([1.0, 1.0]) + WhiteKernel(1e-2)
    >>> gpr = ARDGaussianProcessRegressor(kernel=k, random_state=0).fit(X, np.sin(3 * X[:, 0]))
    >>> bool(abs(gpr.predict([[0.2, 0.0]])[0] - np.sin(0.6)) < 0.05)
    True
    """

    def log_marginal_likelihood(
        self, theta=None, eval_gradient=False, clone_kernel=True
    ):
        """Log marginal likelihood of ``theta`` (and its gradient), as in the
        parent class; see the class docstring for how the gradient is formed.

        Parameters
        ----------
        theta : array-like of shape (n_kernel_params,) or None
            Log-transformed kernel hyper-parameters; None: those of the
            fitted ``kernel_`` (the parent's cached value).
        eval_gradient : bool, default=False
            Also return the gradient with respect to ``theta``.
        clone_kernel : bool, default=True
            Evaluate on a copy of the kernel (False: ``kernel_``'s own
            hyper-parameters are set to ``theta``).

        Returns
        -------
        log_likelihood : float
            Log marginal likelihood of the training data at ``theta``.
        log_likelihood_gradient : ndarray of shape (n_kernel_params,)
            Only if ``eval_gradient``.
        """
        d = self.X_train_.shape[1]
        if (
            theta is None
            or not _is_ard_kernel(self.kernel_)
            or len(theta) != d + 2  # an isotropic RBF: the parent's code
        ):
            return super().log_marginal_likelihood(theta, eval_gradient, clone_kernel)
        theta = np.asarray(theta, dtype=float)
        c = np.exp(theta[0])
        ls = np.exp(theta[1 : 1 + d])
        s = np.exp(theta[1 + d])
        if not clone_kernel:
            self.kernel_.theta = theta
        Z = self.X_train_ / ls
        sq = np.einsum("ij,ij->i", Z, Z)
        D2 = Z @ Z.T
        D2 *= -2.0
        D2 += sq[:, None]
        D2 += sq[None, :]
        np.maximum(D2, 0.0, out=D2)
        D2 *= -0.5
        Kf = np.exp(D2, out=D2)
        Kf *= c
        n = Kf.shape[0]
        L = Kf.copy()
        L.flat[:: n + 1] += s + self.alpha
        try:
            L = linalg.cholesky(L, lower=True, overwrite_a=True, check_finite=False)
        except np.linalg.LinAlgError:
            return (-np.inf, np.zeros_like(theta)) if eval_gradient else -np.inf
        y = self.y_train_
        Y = y[:, None] if y.ndim == 1 else y
        A = linalg.cho_solve((L, True), Y, check_finite=False)
        k = Y.shape[1]
        logdet_half = np.log(np.diag(L)).sum()
        ll = float(
            np.sum(-0.5 * np.einsum("ik,ik->k", Y, A) - logdet_half)
            - k * n / 2 * np.log(2 * np.pi)
        )
        if not eval_gradient:
            return ll
        # K^-1 from the factor; lower triangle, then both
        Kinv, info = lapack.dpotri(L, lower=1, overwrite_c=1)
        if info != 0:
            return -np.inf, np.zeros_like(theta)
        Kinv = np.tril(Kinv)
        Kinv += np.tril(Kinv, -1).T
        W = A @ A.T
        W -= k * Kinv
        trW = np.trace(W)
        W *= Kf  # M = W o K_f
        r = W.sum(axis=1)
        grad = np.empty(d + 2)
        grad[0] = 0.5 * r.sum()
        grad[1 : 1 + d] = (Z * Z).T @ r - np.einsum("id,id->d", Z, W @ Z)
        grad[1 + d] = 0.5 * s * trW
        return ll, grad
