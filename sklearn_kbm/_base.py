"""The scikit-learn API of every KBM estimator (not public).

``fit``, ``fit_batches`` and ``fit_dask`` share one fit path (:mod:`._fit`);
``partial_fit`` takes incremental steps (:mod:`._estimation.incremental`);
``predict`` and everything model-specific delegate to the estimator's
structure object (:mod:`._structures`).
"""

from __future__ import annotations

import math
import threading
from numbers import Integral, Real

import numpy as np
from sklearn import get_config
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ._columns import GROUPINGS
from ._estimation.incremental import (
    RLS_MAX_PARAMS,
    nlms_update,
    rls_init_matrix,
    rls_update,
)
from ._fit import (
    FIT_MAX_BYTES,
    begin_fit,
    chunk_samples,
    fit_from_statistics,
    sample_statistics,
)
from ._noise import fit_joint_noise

#: Design rows evaluated at once for predictive standard deviations (at most
#: ``STD_CHUNK_BYTES`` of design).
STD_CHUNK_ROWS = 4096
STD_CHUNK_BYTES = 64 * 2**20

#: Posteriors over at most this fraction of the columns get their standard
#: deviations from the design of those columns only.
SPARSE_STD_FRACTION = 0.25

#: ``rls_init="auto"``: ``P = RLS_AUTO_SCALE / s * I`` with ``s`` the mean
#: squared feature value of the first batch; RLS then equals ridge with an
#: ``alpha`` of ``1e-6`` times the per-sample scale (a negligible bias).
RLS_AUTO_SCALE = 1e6

#: ``predict`` of at most this many samples runs the model's control-rate
#: evaluator (built once per set of coefficients, in Fourier coordinates;
#: equal to the design's predictions to rounding) instead of building the
#: design: a controller calling ``predict`` once per step pays microseconds.
SMALL_BATCH_ROWS = 16

#: Fitted attributes that only some estimation modes set.
_MODE_ATTRIBUTES = (
    "alpha_",
    "lambda_",
    "scores_",
    "n_iter_",
    "groups_",
    "n_nonzero_coefs_",
    "support_",
    "noise_std_",
    "n_noise_rounds_",
)

__all__ = ["KBMRegressorBase"]


class KBMRegressorBase(RegressorMixin, BaseEstimator):
    """Shared machinery of the KBM regressors (not public).

    A subclass provides its structure object (``_structure``, see
    :mod:`._structures`: design rows, column layout, coefficient shapes) and
    ``_setup(X, Y, y_range)``, which stores the model-specific fitted
    attributes at the first fit; everything else is here.
    """

    _parameter_constraints: dict = {
        "alpha": [
            Interval(Real, 0, None, closed="left"),
            StrOptions({"auto"}),
            "array-like",
        ],
        "learning_rate": [Interval(Real, 0, 2, closed="neither")],
        "epsilon": [Interval(Real, 0, None, closed="left")],
        "incremental": [StrOptions({"auto", "nlms", "rls"})],
        "forgetting_factor": [Interval(Real, 0, 1, closed="right")],
        "rls_init": [Interval(Real, 0, None, closed="neither"), StrOptions({"auto"})],
        "solver": [StrOptions({"auto", "lstsq", "normal"})],
        "estimation": [StrOptions({"ridge", "bayesian", "sparse"})],
        "prior_groups": [StrOptions(set(GROUPINGS)), "array-like"],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "tol": [Interval(Real, 0, None, closed="left")],
        "max_terms": [Interval(Integral, 1, None, closed="left"), None],
        "criterion": [StrOptions({"bic", "aic"})],
    }

    # ------------------------------------------------------------ public API
    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """Batch fit on all samples, by the rule of ``estimation``.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Training inputs (joint angles, or ``[q, qd, qdd]``).
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Training targets (positions, or joint torques).

        Returns
        -------
        self : object
            The fitted estimator.
        """
        X, Y, plan = begin_fit(self, X, y, whole=True)
        stats = sample_statistics(self, plan, X, Y, validate=False)
        warm, noise = {}, self._weights_from_noise()
        fit_from_statistics(self, stats, data=(X, Y), warm=warm, final=not noise)
        del stats
        if noise:
            fit_joint_noise(self, X, Y, plan, warm)
            self._finish_batch()
        return self

    @_fit_context(prefer_skip_nested_validation=True)
    def fit_batches(self, batches):
        """Exact batch fit of data given as an iterable of ``(X, y)`` blocks.

        The normal equations are accumulated block by block (and in chunks
        within a block), so memory does not grow with the number of samples;
        the solution equals that of :meth:`fit` on the stacked data (up to
        rounding), with the same ``alpha`` and in every ``estimation`` mode.
        Parameters that are estimated from the data at the first fit
        (``output_weights="auto"``) come from the first block.

        Parameters
        ----------
        batches : iterable of (X, y)
            Blocks of samples ``X`` of shape ``(n_samples_i, n_features)``
            and targets ``y``, as for :meth:`fit`.

        Returns
        -------
        self : object
            The fitted estimator.
        """
        stats = plan = None
        for X, y in batches:
            if stats is None:
                X, y, plan = begin_fit(self, X, y, solver="normal")
            stats = sample_statistics(self, plan, X, y, out=stats)
        if stats is None:
            raise ValueError("fit_batches got no (X, y) blocks.")
        return fit_from_statistics(self, stats)

    @_fit_context(prefer_skip_nested_validation=True)
    def partial_fit(self, X, y):
        """One incremental pass (NLMS or RLS) over the samples, in order.

        The first call (on an unfitted estimator) starts from zero parameters;
        a call after :meth:`fit` refines the fitted model (whatever its
        ``estimation``; a Bayesian posterior is then dropped, as it no longer
        describes the parameters).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            New inputs, in the order they arrive.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Their targets.

        Returns
        -------
        self : object
            The updated estimator.
        """
        first = not hasattr(self, "coef_")
        X, Y = self._validate_Xy(X, y, reset=first)
        if first:
            self._setup(X, Y, y_range=(np.min(Y, axis=0), np.max(Y, axis=0)))
            self._set_W(np.zeros((self.n_params_, self._structure.n_columns)))
            self.alpha_ = 0.0
            self.n_samples_seen_ = 0
        self._posterior = None
        return self._incremental_update(X, Y)

    def predict(self, X, return_std=False):
        """Predict the targets, and their standard deviations if asked.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs, as for :meth:`fit`.
        return_std : bool, default=False
            Also return the predictive standard deviation of each output (the
            noise and the parameter uncertainty), as scikit-learn's
            ``BayesianRidge`` and ``GaussianProcessRegressor`` do. Needs a
            model fitted with ``estimation="bayesian"``.

        Returns
        -------
        y : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            The predictions.
        y_std : ndarray of the same shape
            Their standard deviations; only if ``return_std``.
        """
        if "coef_" not in self.__dict__:  # (the full check costs microseconds)
            check_is_fitted(self)
        X = self._check_X(X, reset=False)
        batch = self._structure.evaluator_batch_rows
        if X.shape[0] <= SMALL_BATCH_ROWS:
            y = self._outputs(self._small_batch_predict(X))
        elif batch:  # the evaluator costs less than the design (7 joints)
            parts = [
                self._small_batch_predict(X[a : a + batch])
                for a in range(0, X.shape[0], batch)
            ]
            y = self._outputs(np.concatenate(parts))
        else:
            y = self._outputs(self._structure.predict(X, self.coef_))
        if not return_std:
            return y
        return y, self._predict_std(X)

    def score(self, X, y, sample_weight=None):
        """R² of the predictions, averaged uniformly over the outputs.

        As scikit-learn's regressors define it. For inverse dynamics read it
        with care: the joints' torques differ by orders of magnitude, and the
        uniform mean is decided by the joint with the largest relative error.
        :func:`sklearn_kbm.metrics.normalized_mean_squared_error` (and its
        scorers) gives the scale-free error of each joint.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Test inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Their true targets.
        sample_weight : array-like of shape (n_samples,), default=None
            Weight of each sample.

        Returns
        -------
        score : float
            R² of ``self.predict(X)`` against ``y``.
        """
        return super().score(X, y, sample_weight=sample_weight)

    def __getstate__(self):
        state = super().__getstate__()
        state.pop("_small_batch", None)  # a cache (with a lock): rebuilt on use
        return state

    # ------------------------------------------------------------ internals
    def _check_X(self, X, *, reset):
        if not reset and self._is_valid_float_matrix(X):
            # what validate_data checks, for the input it would pass through
            # unchanged (the full path for anything else: its errors, its
            # conversions, its feature-name checks)
            self._check_columns(X, reset=False)
            return X
        X = validate_data(self, X, reset=reset, dtype=np.float64)
        self._check_columns(X, reset=reset)
        return X

    def _is_valid_float_matrix(self, X):
        """Whether ``X`` is an input that ``validate_data(reset=False,
        dtype=float64)`` accepts and returns as it is: a plain 2-D float64
        ndarray with samples, the fitted number of columns, finite values
        (unless scikit-learn's ``assume_finite``), for an estimator fitted
        without feature names."""
        return (
            type(X) is np.ndarray
            and X.dtype == np.float64
            and X.ndim == 2
            and X.shape[0] > 0
            and X.shape[1] == getattr(self, "n_features_in_", -1)
            and not hasattr(self, "feature_names_in_")
            and (get_config()["assume_finite"] or math.isfinite(X.sum()))
        )

    def _small_batch_predict(self, X):
        """Predictions of a few validated samples by the control-rate
        evaluator of the current coefficients (cached; rebuilt when ``coef_``
        is replaced or changed in place)."""
        coef = self.coef_
        key = float(coef.sum())
        cache = self.__dict__.get("_small_batch")
        if cache is None or cache[0] is not coef or cache[1] != key:
            cache = (coef, key, self.fast_predictor(), threading.Lock())
            self._small_batch = cache
        _, _, evaluator, lock = cache
        with lock:  # evaluators share buffers between calls
            return self._structure.evaluate(evaluator, X)

    def _validate_Xy(self, X, y, *, reset):
        X, y = validate_data(
            self, X, y, reset=reset, multi_output=True, y_numeric=True, dtype=np.float64
        )
        self._check_columns(X, reset=reset)
        return X, y

    def _check_columns(self, X, *, reset):
        """Hook: semantic checks of the columns of a validated X."""

    def _outputs(self, V):
        """Per-sample outputs, 1-D where the targets were."""
        return V[:, 0] if self._y_1d else V

    # the structure's rows, for the fit path and the tests
    def _design(self, X, basis=None):
        return self._structure.design(X, basis)

    def _column_layout(self):
        return self._structure.column_layout

    def _set_W(self, W):
        self.coef_ = self._structure.coefficients(W)

    def _get_W(self):
        return self._structure.solution(self.coef_)

    def _weighted_rows(self, X, Y, *, basis=None, columns=None):
        structure = self._structure
        Phi = structure.design_columns(X, columns, basis)
        T = structure.target_rows(Y)
        scale = structure.row_scale(Phi.shape[0])
        if scale is not None:
            Phi *= scale[:, None]
            T = T * scale[:, None]
        return Phi, T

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

    @property
    def _plain_least_squares(self):
        """Ridge mode with ``alpha=0``."""
        a = self.alpha
        return (
            self.estimation == "ridge"
            and not isinstance(a, str)
            and np.ndim(a) == 0
            and float(a) == 0.0
        )

    def _weights_from_noise(self):
        """Whether the row weights are re-estimated from the fit's noise per
        output (:mod:`._noise`)."""
        return False

    def _check_mode_parameters(self):
        """Cross-parameter checks of the estimation mode (in ``fit``)."""
        if self.estimation == "bayesian":
            self._column_layout().groups(self.prior_groups)  # raises if nonsense

    def _check_max_terms(self, rows, m):
        if self.max_terms is not None and self.max_terms > rows:
            raise ValueError(
                f"max_terms={self.max_terms} exceeds the {rows} equations of "
                f"the data ({m} samples x {self._structure.rows_per_sample} rows "
                f"each): a sparse model cannot have more terms than equations."
            )

    def _store_batch(self, W, info, m):
        self._set_W(W)
        for key in _MODE_ATTRIBUTES:  # left from a fit in another mode
            self.__dict__.pop(key, None)
        self._posterior = None
        for key, value in info.items():
            setattr(self, key, value)
        self.n_samples_seen_ = m
        self._P = None  # RLS restarts from rls_init after a batch fit
        return self

    def _finish_batch(self):
        """What a batch fit does once its coefficients are final (nothing
        here; the inverse dynamics' positive-definite inertia)."""
        return self

    def _require_posterior(self):
        """The fitted posteriors (one per output row), or a clear error."""
        posterior = getattr(self, "_posterior", None)
        if not posterior:
            raise ValueError(
                f"return_std=True needs a model fitted with estimation='bayesian'; "
                f"this {type(self).__name__} has estimation={self.estimation!r}"
                + (
                    " and was refined by partial_fit since, which drops the posterior."
                    if self.estimation == "bayesian"
                    else "."
                )
            )
        return posterior

    def _predict_std(self, X):
        posterior = self._require_posterior()
        structure = self._structure
        # the design columns the posteriors cover (a sparse posterior, as the
        # two-stage fit of seven joints gives, needs only those)
        columns = np.unique(np.concatenate([post.active for post in posterior]))
        if columns.size > SPARSE_STD_FRACTION * self.n_params_:
            columns = None
        width = self.n_params_ if columns is None else max(columns.size, 1)
        rows = min(STD_CHUNK_ROWS, max(1, STD_CHUNK_BYTES // (8 * width)))
        step = max(1, rows // structure.rows_per_sample)
        parts = []
        for a in range(0, X.shape[0], step):
            Phi = structure.design_columns(X[a : a + step], columns, basis="fourier")
            scale = structure.row_scale(Phi.shape[0])
            scale = np.ones(Phi.shape[0]) if scale is None else scale
            var = np.column_stack(
                [
                    post.parameter_variance(Phi, columns)
                    + 1.0 / (post.noise_precision * scale**2)
                    for post in posterior
                ]
            )
            parts.append(structure.rows_to_outputs(var))
        return np.sqrt(self._outputs(np.concatenate(parts)))

    def _incremental_update(self, X, Y):
        """NLMS or RLS steps over the samples in order, a chunk of design rows
        at a time (memory independent of the batch size)."""
        structure = self._structure
        W = self._get_W().copy()
        method = self.incremental
        if method == "auto":
            method = "rls" if self.n_params_ <= RLS_MAX_PARAMS else "nlms"
        step = chunk_samples(self)
        chunks = [slice(a, a + step) for a in range(0, X.shape[0], step)]
        if method == "nlms":
            # one normalised step per equation (row): invariant to row weights;
            # in Fourier coordinates, where the features are orthogonal over
            # the circle and the steps converge (in Bezier ones they crawl)
            W = structure.to_fourier(W)
            for sl in chunks:
                Phi, T = self._weighted_rows(X[sl], Y[sl], basis="fourier")
                nlms_update(
                    W, Phi, T, learning_rate=self.learning_rate, epsilon=self.epsilon
                )
            W = structure.from_fourier(W)
        else:  # rls
            P = getattr(self, "_P", None)
            if P is None:
                self._check_rls_size()
            for sl in chunks:
                Phi, T = self._weighted_rows(X[sl], Y[sl])
                if P is None:
                    init = self._rls_init_value(X, Y, chunks, Phi)
                    P = rls_init_matrix(self.n_params_, init)
                W, P = rls_update(
                    W,
                    P,
                    Phi,
                    T,
                    forgetting_factor=self.forgetting_factor,
                    rows_per_step=structure.rows_per_sample,
                )
            self._P = P
        self._set_W(W)
        self.n_samples_seen_ += X.shape[0]
        return self

    def _check_rls_size(self):
        """Refuse, before allocating, an RLS ``P`` beyond the limit of a fit's
        arrays."""
        p = self.n_params_
        if 8.0 * p * p > FIT_MAX_BYTES:
            raise ValueError(
                f"incremental='rls' keeps a {p} x {p} matrix "
                f"({8.0 * p * p / 2**30:.1f} GiB), more than the limit of "
                f"{FIT_MAX_BYTES / 2**30:.0f} GiB; use incremental='nlms' (or "
                f"'auto', which takes NLMS beyond {RLS_MAX_PARAMS} parameters)."
            )

    def _rls_init_value(self, X, Y, chunks, first):
        """RLS's initial ``P = value * I`` (``first``: the design rows of the
        first chunk)."""
        p = self.n_params_
        init = self.rls_init
        if not isinstance(init, str):
            return init
        # "auto": scale-aware, from the mean squared feature value of the batch
        # (a second pass over the design only for a batch of several chunks)
        parts = (
            [first]
            if len(chunks) == 1
            else (self._weighted_rows(X[sl], Y[sl])[0] for sl in chunks)
        )
        total, rows = 0.0, 0
        for Phi in parts:
            total += float(np.sum(Phi * Phi))
            rows += Phi.shape[0]
        s = total / max(rows, 1) / p
        return RLS_AUTO_SCALE / s if s > 0 else RLS_AUTO_SCALE
