"""The scikit-learn API of every KBM estimator (not public).

``fit``, ``fit_batches`` and ``fit_dask`` share one fit path (:mod:`._fit`);
``partial_fit`` takes incremental steps (:mod:`._estimation.incremental`);
``predict`` and everything model-specific delegate to the estimator's
structure object (:mod:`._structures`).
"""

from __future__ import annotations

import math
import threading
from functools import partial
from numbers import Integral, Real

import numpy as np
from sklearn import get_config
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ._columns import GROUPINGS
from ._estimation.modes import make_mode
from ._fit import FitContext, begin_fit, fit_from_statistics, sample_statistics
from ._noise import fit_joint_noise
from ._partial_fit import IncrementalMixin

#: Design rows evaluated at once for predictive standard deviations (at most
#: ``STD_CHUNK_BYTES`` of design).
STD_CHUNK_ROWS = 4096
STD_CHUNK_BYTES = 64 * 2**20

#: Posteriors over at most this fraction of the columns get their standard
#: deviations from the design of those columns only.
SPARSE_STD_FRACTION = 0.25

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


class KBMRegressorBase(IncrementalMixin, RegressorMixin, BaseEstimator):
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
        stats = sample_statistics(plan, X, Y, validate=False)
        warm, noise = {}, self._weights_from_noise()
        fit_from_statistics(stats, data=(X, Y), warm=warm, final=not noise)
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
            stats = sample_statistics(plan, X, y, out=stats)
        if stats is None:
            raise ValueError("fit_batches got no (X, y) blocks.")
        return fit_from_statistics(stats)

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

    def _begin_fit(self, X, y, *, y_range, whole):
        """Validate the first samples of a fit, set the model up and return
        its fit context (:class:`~._fit.FitContext`), for :mod:`._fit`."""
        self._validate_params()
        X, Y = self._validate_Xy(X, y, reset=True)
        if y_range is None:
            y_range = (np.min(Y, axis=0), np.max(Y, axis=0))
        self._setup(X, Y, y_range=y_range)
        mode = make_mode(self)
        mode.check(self._structure.column_layout, self.n_params_)
        self._check_fit(mode, whole=whole)
        return (
            X,
            Y,
            FitContext(
                name=type(self).__name__,
                structure=self._structure,
                mode_of=partial(make_mode, self),
                n_params=self.n_params_,
                basis=self.basis,
                solver=self.solver,
                validate=partial(self._validate_Xy, reset=False),
                rows=self._weighted_rows,
                store=self._store_fit,
            ),
        )

    def _check_fit(self, mode, *, whole):
        """Hook: cross-parameter checks of a fit in ``mode`` (``whole``: all
        the samples at hand)."""
        if not whole and self._weights_from_noise():
            raise ValueError(
                "output_weights='noise' refits the model with the noise of each "
                "joint, which needs all the samples at hand; use fit, or pass the "
                "output_weights_ of a fit with output_weights='noise' (on a subset "
                "of the samples) as output_weights."
            )

    def _store_fit(self, W, info, m, final):
        """The fit path's store callback: coefficients and fitted attributes,
        then (``final``) the model's last step."""
        self._store_batch(W, info, m)
        return self._finish_batch() if final else self

    def _weights_from_noise(self):
        """Whether the row weights are re-estimated from the fit's noise per
        output (:mod:`._noise`)."""
        return False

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
                f"return_std=True needs a model fitted with estimation='bayesian' "
                f"and not refined by partial_fit since (which drops the "
                f"posterior); this {type(self).__name__} has "
                f"estimation={self.estimation!r}"
                + (
                    ", refined by partial_fit."  # a Bayesian fit's precisions
                    if getattr(self, "lambda_", None) is not None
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
