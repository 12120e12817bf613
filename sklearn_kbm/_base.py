"""One base class for every KBM estimator: validation, the batch and the
incremental update path, ridge and automatic alpha, NLMS and RLS."""

from __future__ import annotations

import warnings
from numbers import Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ._solvers import nlms_update, rls_update, solve_least_squares

__all__ = ["KBMRegressorBase"]


class KBMRegressorBase(RegressorMixin, BaseEstimator):
    """Shared machinery of the KBM regressors (not public).

    A subclass defines the model as rows of a linear system
    ``Phi(X) w = Y`` through these hooks:

    * ``_check_X(X, reset)``: validated float array;
    * ``_setup(X, Y)``: model-specific fitted attributes, at the first fit;
    * ``_design(X)``: ``(rows, n_params)`` design matrix;
    * ``_target_rows(Y)``: ``(rows, n_outputs)`` targets;
    * ``_rows_per_sample``: rows that one sample contributes;
    * ``_row_scale(rows)``: optional per-row weights (ones by default);
    * ``_coef_to_output(W)``: stores ``W`` as ``coef_``; ``_coef_W()`` reads it back.
    """

    _parameter_constraints: dict = {
        "alpha": [
            Interval(Real, 0, None, closed="left"),
            StrOptions({"auto"}),
            "array-like",
        ],
        "learning_rate": [Interval(Real, 0, 2, closed="neither")],
        "epsilon": [Interval(Real, 0, None, closed="left")],
        "incremental": [StrOptions({"nlms", "rls"})],
        "forgetting_factor": [Interval(Real, 0, 1, closed="right")],
        "rls_init": [Interval(Real, 0, None, closed="neither")],
    }

    _rows_per_sample = 1

    # ------------------------------------------------------------------ hooks
    def _row_scale(self, n_rows):
        return None

    def _n_samples_minimum(self, n_params):
        return int(np.ceil(n_params / self._rows_per_sample))

    def _check_alpha(self):
        a = self.alpha
        if not isinstance(a, str) and np.ndim(a) > 0:
            a = np.asarray(a, dtype=float)
            if a.ndim != 1 or a.size == 0 or np.any(~np.isfinite(a)) or np.any(a < 0):
                raise ValueError(
                    f"alpha as candidates must be a non-empty 1-D array of "
                    f"non-negative finite values; got {self.alpha!r}."
                )
        return a

    # ------------------------------------------------------------ public API
    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """Batch least squares (ridge if ``alpha`` > 0) on all samples.

        Parameters
        ----------
        X : array-like of shape (m, n_features)
        y : array-like of shape (m,) or (m, n_outputs)

        Returns
        -------
        self : object
        """
        X, Y = self._validate_Xy(X, y, reset=True)
        self._setup(X, Y)
        return self._update(X, Y, method="batch")

    @_fit_context(prefer_skip_nested_validation=True)
    def partial_fit(self, X, y):
        """One incremental pass (NLMS or RLS) over the samples, in order.

        The first call (on an unfitted estimator) starts from zero parameters;
        a call after :meth:`fit` refines the fitted model.

        Parameters
        ----------
        X : array-like of shape (m, n_features)
        y : array-like of shape (m,) or (m, n_outputs)

        Returns
        -------
        self : object
        """
        first = not hasattr(self, "coef_")
        X, Y = self._validate_Xy(X, y, reset=first)
        if first:
            self._setup(X, Y)
            self._set_W(np.zeros((self.n_params_, self._n_outputs_rows)))
            self.alpha_ = 0.0
            self.n_samples_seen_ = 0
        return self._update(X, Y, method=self.incremental)

    def predict(self, X):
        """Predict the targets.

        Parameters
        ----------
        X : array-like of shape (m, n_features)

        Returns
        -------
        y : ndarray of shape (m,) or (m, n_outputs)
        """
        check_is_fitted(self)
        X = self._check_X(X, reset=False)
        return self._predict_validated(X)

    # ------------------------------------------------------------ internals
    def _check_X(self, X, *, reset):
        X = validate_data(self, X, reset=reset, dtype=np.float64)
        self._check_columns(X)
        return X

    def _validate_Xy(self, X, y, *, reset):
        X, y = validate_data(
            self, X, y, reset=reset, multi_output=True, y_numeric=True, dtype=np.float64
        )
        self._check_columns(X)
        return X, y

    def _check_columns(self, X):
        """Hook: semantic checks of the columns of a validated X."""

    def _update(self, X, Y, *, method):
        Phi = self._design(X)
        T = self._target_rows(Y)
        scale = self._row_scale(Phi.shape[0])
        if scale is not None:
            Phi = Phi * scale[:, None]
            T = T * scale[:, None]
        if method == "batch":
            p = Phi.shape[1]
            if Phi.shape[0] < p:
                need = self._n_samples_minimum(p)
                warnings.warn(
                    f"{type(self).__name__} has {p} parameters and got "
                    f"{X.shape[0]} samples; at least {need} samples are needed "
                    f"for a unique solution. Returning the minimum-norm solution.",
                    UserWarning,
                    stacklevel=3,
                )
            alpha = self._check_alpha()
            W, self.alpha_ = solve_least_squares(Phi, T, alpha)
            self._set_W(W)
            self.n_samples_seen_ = X.shape[0]
            self._P = None
        elif method == "nlms":
            W = self._get_W().copy()
            nlms_update(
                W,
                Phi,
                T,
                learning_rate=self.learning_rate,
                epsilon=self.epsilon,
                rows_per_step=self._rows_per_sample,
            )
            self._set_W(W)
            self.n_samples_seen_ += X.shape[0]
        else:  # rls
            W = self._get_W().copy()
            P = getattr(self, "_P", None)
            if P is None:
                P = self.rls_init * np.eye(Phi.shape[1])
            W, P = rls_update(
                W,
                P,
                Phi,
                T,
                forgetting_factor=self.forgetting_factor,
                rows_per_step=self._rows_per_sample,
            )
            self._P = P
            self._set_W(W)
            self.n_samples_seen_ += X.shape[0]
        return self
