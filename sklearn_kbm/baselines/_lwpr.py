"""LWPRRegressor: Locally Weighted Projection Regression with the scikit-learn API."""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ._lwpr_core import LWPRSubmodel, Options

__all__ = ["LWPRRegressor"]


class LWPRRegressor(RegressorMixin, BaseEstimator):
    """Locally Weighted Projection Regression (Vijayakumar, D'Souza & Schaal,
    Neural Computation 17, 2005).

    An incremental local learner: Gaussian receptive fields are created where
    no field is activated above ``w_gen``; each holds a locally linear model fit
    by incremental partial least squares (projections added while they reduce
    the leave-one-out error by ``add_threshold``), and a distance metric
    ``D = M^T M`` adapted by gradient descent on the penalised leave-one-out
    cost (rate ``init_alpha``, optionally meta-learned). Statistics are
    forgotten with a factor that anneals from ``init_lambda`` to
    ``final_lambda``; one of two overlapping fields (activation of the second
    above ``w_prune``) is pruned. The prediction is the activation-weighted mean
    of the trustworthy local models. One model per output.

    Parameters
    ----------
    init_d : float or array-like of shape (n_features, n_features), default=25.0
        Initial distance metric of new fields, in normalised input units (a
        scalar ``a`` means ``a * I``).
    init_alpha : float, default=50.0
        Initial learning rate of the distance metric.
    w_gen : float, default=0.1
        A sample that activates no field above ``w_gen`` creates a new field
        centred on it.
    w_prune : float, default=1.0
        Of two fields that a sample activates above ``w_prune``, the wider
        one is pruned.
    penalty : float, default=1e-6
        Weight of the penalty on large distance metrics in the leave-one-out
        cost (smoothness).
    diag_only : bool, default=True
        Adapt only the diagonal of ``D``.
    update_d : bool, default=True
        Adapt the distance metrics (False: every field keeps ``init_d``).
    meta : bool, default=False
        Meta-learn the rates (incremental delta-bar-delta).
    meta_rate : float, default=250.0
        Learning rate of the meta-learned rates (``meta=True``).
    init_lambda, final_lambda, tau_lambda : float, default=0.999, 0.99999, 0.9999
        Forgetting factor schedule.
    add_threshold : float, default=0.5
        A projection is added while the leave-one-out error of the last one
        falls below ``add_threshold`` times that of the one before.
    init_s2 : float, default=1e-10
        Initial sufficient statistic of the projections' variances (a
        regulariser of the first updates).
    norm_in : "std", None or array-like of shape (n_features,), default="std"
        Inputs are divided by ``norm_in`` (``"std"``: their standard deviation
        at the first fit), as the reference library's ``norm_in``.
    norm_out : "std", None or array-like of shape (n_outputs,), default="std"
        Targets are divided by ``norm_out`` (``"std"``: their standard
        deviation at the first fit), as the reference library's ``norm_out``.
    n_epochs : int, default=3
        Shuffled passes over the data in :meth:`fit`.
    random_state : int, RandomState or None, default=None
        Shuffling of :meth:`fit`: epoch ``e`` visits the samples in the order
        of the ``e``-th ``permutation`` drawn from it.

    Attributes
    ----------
    n_receptive_fields_ : int or list of int
        Per output (an int for a single output).
    norm_in_, norm_out_ : ndarray
    n_features_in_ : int

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm.baselines import LWPRRegressor
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, (500, 1))
    >>> model = LWPRRegressor(init_d=100, n_epochs=5, random_state=0).fit(X, np.sin(3 * X[:, 0]))
    >>> bool(np.abs(model.predict([[0.3]]) - np.sin(0.9)).max() < 0.02)
    True
    """

    _parameter_constraints: dict = {
        "init_d": [Interval(Real, 0, None, closed="neither"), "array-like"],
        "init_alpha": [Interval(Real, 0, None, closed="neither")],
        "w_gen": [Interval(Real, 0, 1, closed="neither")],
        "w_prune": [Interval(Real, 0, 1, closed="right")],
        "penalty": [Interval(Real, 0, None, closed="left")],
        "diag_only": ["boolean"],
        "update_d": ["boolean"],
        "meta": ["boolean"],
        "meta_rate": [Interval(Real, 0, None, closed="left")],
        "init_lambda": [Interval(Real, 0, 1, closed="right")],
        "final_lambda": [Interval(Real, 0, 1, closed="right")],
        "tau_lambda": [Interval(Real, 0, 1, closed="right")],
        "add_threshold": [Interval(Real, 0, 1, closed="right")],
        "init_s2": [Interval(Real, 0, None, closed="neither")],
        "norm_in": [StrOptions({"std"}), None, "array-like"],
        "norm_out": [StrOptions({"std"}), None, "array-like"],
        "n_epochs": [Interval(Integral, 1, None, closed="left")],
        "random_state": ["random_state"],
    }

    def __init__(
        self,
        *,
        init_d=25.0,
        init_alpha=50.0,
        w_gen=0.1,
        w_prune=1.0,
        penalty=1e-6,
        diag_only=True,
        update_d=True,
        meta=False,
        meta_rate=250.0,
        init_lambda=0.999,
        final_lambda=0.99999,
        tau_lambda=0.9999,
        add_threshold=0.5,
        init_s2=1e-10,
        norm_in="std",
        norm_out="std",
        n_epochs=3,
        random_state=None,
    ):
        self.init_d = init_d
        self.init_alpha = init_alpha
        self.w_gen = w_gen
        self.w_prune = w_prune
        self.penalty = penalty
        self.diag_only = diag_only
        self.update_d = update_d
        self.meta = meta
        self.meta_rate = meta_rate
        self.init_lambda = init_lambda
        self.final_lambda = final_lambda
        self.tau_lambda = tau_lambda
        self.add_threshold = add_threshold
        self.init_s2 = init_s2
        self.norm_in = norm_in
        self.norm_out = norm_out
        self.n_epochs = n_epochs
        self.random_state = random_state

    def _norm(self, spec, data, what):
        k = data.shape[1]
        if spec is None:
            return np.ones(k)
        if isinstance(spec, str):
            s = data.std(axis=0)
            return np.where(s > 0, s, 1.0)
        v = np.asarray(spec, dtype=float).reshape(-1)
        if v.shape != (k,) or np.any(~np.isfinite(v)) or np.any(v <= 0):
            raise ValueError(
                f"{what} must be 'std', None or {k} positive values; got {spec!r}."
            )
        return v

    def _setup(self, X, Y):
        d = X.shape[1]
        D = np.asarray(self.init_d, dtype=float)
        D = D * np.eye(d) if D.ndim == 0 else D
        if D.shape != (d, d) or not np.allclose(D, D.T):
            raise ValueError(
                f"init_d must be a scalar or a symmetric {d}x{d} matrix; got shape {D.shape}."
            )
        try:
            np.linalg.cholesky(D)
        except np.linalg.LinAlgError as exc:
            raise ValueError("init_d must be positive definite.") from exc
        self.norm_in_ = self._norm(self.norm_in, X, "norm_in")
        self.norm_out_ = self._norm(self.norm_out, Y, "norm_out")
        self._opt = Options(
            d,
            init_D=D,
            init_alpha=self.init_alpha,
            w_gen=self.w_gen,
            w_prune=self.w_prune,
            penalty=self.penalty,
            diag_only=self.diag_only,
            update_D=self.update_d,
            meta=self.meta,
            meta_rate=self.meta_rate,
            init_lambda=self.init_lambda,
            final_lambda=self.final_lambda,
            tau_lambda=self.tau_lambda,
            init_S2=self.init_s2,
            add_threshold=self.add_threshold,
        )
        self.submodels_ = [LWPRSubmodel(self._opt) for _ in range(Y.shape[1])]
        self.n_samples_seen_ = 0

    def _validate(self, X, y, reset):
        X, y = validate_data(
            self, X, y, reset=reset, multi_output=True, y_numeric=True, dtype=np.float64
        )
        if reset:
            self._y_1d = y.ndim == 1
        Y = y.reshape(len(y), -1)
        if not reset and Y.shape[1] != len(self.submodels_):
            raise ValueError(
                f"y has {Y.shape[1]} outputs; the model was fitted with {len(self.submodels_)}."
            )
        return X, Y

    def _pass(self, X, Y, order):
        Xn = X / self.norm_in_
        Yn = Y / self.norm_out_
        for i in order:
            for k, sub in enumerate(self.submodels_):
                sub.update(Xn[i], Yn[i, k])
        self.n_samples_seen_ += len(order)

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """``n_epochs`` shuffled incremental passes from an empty model.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Training inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Training targets.

        Returns
        -------
        self : LWPRRegressor
            The fitted model.
        """
        X, Y = self._validate(X, y, reset=True)
        self._setup(X, Y)
        rng = check_random_state(self.random_state)
        for _ in range(self.n_epochs):
            self._pass(X, Y, rng.permutation(len(X)))
        return self

    @_fit_context(prefer_skip_nested_validation=True)
    def partial_fit(self, X, y):
        """One incremental pass over the samples, in the order given.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            New inputs, in the order they arrive.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Their targets.

        Returns
        -------
        self : LWPRRegressor
            The updated model.
        """
        first = not hasattr(self, "submodels_")
        X, Y = self._validate(X, y, reset=first)
        if first:
            self._setup(X, Y)
        self._pass(X, Y, np.arange(len(X)))
        return self

    def predict(self, X):
        """Activation-weighted local predictions (0 where no field is active).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.

        Returns
        -------
        y : ndarray of shape (n_samples,) or (n_samples, n_outputs)
            The predictions.
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        Xn = X / self.norm_in_
        out = np.column_stack([s.predict(Xn) for s in self.submodels_]) * self.norm_out_
        return out[:, 0] if self._y_1d else out

    @property
    def n_receptive_fields_(self):
        """Number of receptive fields of the fitted model.

        An int when the model was fitted on a 1-D ``y``, else a list of one
        count per output (each output has its own submodel).
        """
        check_is_fitted(self)
        counts = [len(s.rfs) for s in self.submodels_]
        return counts[0] if self._y_1d else counts

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        # With the reference library's default init_d = 25, the generic 10-D,
        # 200-sample regression check gets one field per sample and none of them
        # trustworthy (each needs > 2 * 10 samples): a local learner's honest
        # result on that data, not a defect.
        tags.regressor_tags.poor_score = True
        return tags
