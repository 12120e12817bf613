"""One base class for every KBM estimator: validation, the batch and the
incremental update path, ridge and automatic alpha, NLMS and RLS."""

from __future__ import annotations

import warnings
from numbers import Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ._solvers import NormalEquations, nlms_update, rls_update, solve_least_squares

#: Design matrices larger than this are never formed whole: the batch fit then
#: accumulates normal equations over chunks of samples (``solver="auto"``).
LSTSQ_MAX_BYTES = 2 * 2**30

#: Size of one chunk of design rows on the normal-equations path.
CHUNK_BYTES = 512 * 2**20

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
    * ``_row_scale(n_rows)``: optional per-row weights (``None``: unweighted);
    * ``_set_W(W)`` / ``_get_W()``: store the ``(n_params, n_outputs)`` solution
      as ``coef_`` and read it back;
    * ``_predict_validated(X)``: predictions for a validated X.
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
        "solver": [StrOptions({"auto", "lstsq", "normal"})],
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
        self._check_columns(X, reset=reset)
        return X

    def _validate_Xy(self, X, y, *, reset):
        X, y = validate_data(
            self, X, y, reset=reset, multi_output=True, y_numeric=True, dtype=np.float64
        )
        self._check_columns(X, reset=reset)
        return X, y

    def _check_columns(self, X, *, reset):
        """Hook: semantic checks of the columns of a validated X."""

    def _weighted_rows(self, X, Y):
        Phi = self._design(X)
        T = self._target_rows(Y)
        scale = self._row_scale(Phi.shape[0])
        if scale is not None:
            Phi = Phi * scale[:, None]
            T = T * scale[:, None]
        return Phi, T

    def _warn_if_underdetermined(self, m):
        p = self.n_params_
        if m * self._rows_per_sample < p:
            warnings.warn(
                f"{type(self).__name__} has {p} parameters and got {m} samples; "
                f"at least {self._n_samples_minimum(p)} samples are needed for a "
                f"unique solution. Returning the minimum-norm solution.",
                UserWarning,
                stacklevel=4,
            )

    def _store_batch(self, W, alpha, m):
        self._set_W(W)
        self.alpha_ = alpha
        self.n_samples_seen_ = m
        self._P = None  # RLS restarts from rls_init after a batch fit
        return self

    def _batch_solve(self, X, Y):
        """Least squares of validated data: one ``lstsq`` of the whole design
        when it is small enough (or ``solver="lstsq"``), else normal equations
        accumulated over chunks of samples."""
        p = self.n_params_
        self._warn_if_underdetermined(X.shape[0])
        alpha = self._check_alpha()
        solver = self.solver
        if solver == "auto":
            rows = X.shape[0] * self._rows_per_sample
            solver = "lstsq" if rows * p * 8 <= LSTSQ_MAX_BYTES else "normal"
        if solver == "lstsq":
            return solve_least_squares(*self._weighted_rows(X, Y), alpha)
        ne = NormalEquations(p, self._n_outputs_rows)
        self._accumulate(ne, X, Y)
        return ne.solve(alpha, overwrite=True)

    def _accumulate(self, ne, X, Y):
        p = self.n_params_
        step = max(1, CHUNK_BYTES // (8 * p * self._rows_per_sample))
        for a in range(0, X.shape[0], step):
            ne.add(*self._weighted_rows(X[a : a + step], Y[a : a + step]))

    @_fit_context(prefer_skip_nested_validation=True)
    def fit_batches(self, batches):
        """Exact batch fit of data given as an iterable of ``(X, y)`` blocks.

        The normal equations are accumulated block by block (and in chunks
        within a block), so memory does not grow with the number of samples;
        the solution equals that of :meth:`fit` on the stacked data (up to
        rounding), with the same ``alpha``. Parameters that are estimated from
        the data at the first fit (``output_weights="auto"``) come from the
        first block.

        Parameters
        ----------
        batches : iterable of (X, y)

        Returns
        -------
        self : object
        """
        ne = None
        m = 0
        for X, y in batches:
            X, Y = self._validate_Xy(X, y, reset=ne is None)
            if ne is None:
                self._setup(X, Y)
                ne = NormalEquations(self.n_params_, self._n_outputs_rows)
            self._accumulate(ne, X, Y)
            m += X.shape[0]
        if ne is None:
            raise ValueError("fit_batches got no (X, y) blocks.")
        self._warn_if_underdetermined(m)
        W, alpha = ne.solve(self._check_alpha(), overwrite=True)
        return self._store_batch(W, alpha, m)

    def _update(self, X, Y, *, method):
        if method == "batch":
            return self._store_batch(*self._batch_solve(X, Y), X.shape[0])
        Phi, T = self._weighted_rows(X, Y)
        W = self._get_W().copy()
        if method == "nlms":
            # one normalised step per equation (row): invariant to row weights
            nlms_update(
                W, Phi, T, learning_rate=self.learning_rate, epsilon=self.epsilon
            )
        else:  # rls
            P = getattr(self, "_P", None)
            if P is None:
                P = self.rls_init * np.eye(Phi.shape[1])
            W, self._P = rls_update(
                W,
                P,
                Phi,
                T,
                forgetting_factor=self.forgetting_factor,
                rows_per_step=self._rows_per_sample,
            )
        self._set_W(W)
        self.n_samples_seen_ += X.shape[0]
        return self
