"""One base class for every KBM estimator: validation, the batch and the
incremental update path, the three estimation modes (ridge, Bayesian with
group priors, sparse), predictive standard deviations, NLMS and RLS."""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from scipy import linalg
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_is_fitted, validate_data

from ._basis import joint_factors
from ._columns import GROUPINGS
from ._estimation._linalg import symmetrize_upper
from ._estimation.evidence import evidence_maximisation
from ._estimation.incremental import nlms_update, rls_init_matrix, rls_update
from ._estimation.least_squares import NormalEquations, solve_least_squares
from ._estimation.matching_pursuit import omp_information_criterion
from ._warnings import warn_user

#: Design matrices larger than this are never formed whole: the batch fit then
#: accumulates normal equations over chunks of samples (``solver="auto"``).
LSTSQ_MAX_BYTES = 2 * 2**30

#: Size of one chunk of design rows on the normal-equations path (at least
#: ``CHUNK_MIN_ROWS`` rows). Small enough for the allocator to reuse the
#: memory of the previous chunk: fresh pages cost more than the arithmetic on
#: some virtual machines (100,000 samples of the 4-joint paper structure:
#: 43 s with 512 MiB chunks, 9 s with 16 MiB, mostly page faults).
CHUNK_BYTES = 16 * 2**20

#: Fewest design rows in one chunk: each chunk reads and writes the whole
#: ``p x p`` Gram matrix, which only many rows amortise (6 joints: 2048 rows,
#: 380 MB of design, against 4 GB of Gram matrix).
CHUNK_MIN_ROWS = 2048

#: Largest normal-equations matrix (``p x p`` float64) a fit may allocate.
NORMAL_MAX_BYTES = 16 * 2**30

#: Widest design on which the Bayesian mode estimates every column; wider
#: designs are first reduced to candidates by the sparse path.
BAYES_DENSE_MAX = 6000

#: Most candidate columns of the Bayesian mode on a wide design.
BAYES_CANDIDATES_MAX = 5000

#: Design rows evaluated at once for predictive standard deviations.
STD_CHUNK_ROWS = 4096

#: ``incremental="auto"`` uses RLS up to this many parameters (its ``P`` then
#: takes at most 128 MiB), NLMS beyond.
RLS_AUTO_MAX = 4096

#: ``rls_init="auto"``: ``P = RLS_AUTO_SCALE / s * I`` with ``s`` the mean
#: squared feature value of the first batch; RLS then equals ridge with an
#: ``alpha`` of ``1e-6`` times the per-sample scale (a negligible bias).
RLS_AUTO_SCALE = 1e6

#: Feature blocks of predict and jacobian are at most this large: memory stays
#: bounded whatever the number of samples (and the allocator reuses it).
PREDICT_CHUNK_BYTES = 16 * 2**20


def in_chunks(fn, X, row_bytes: int):
    """``fn(X)`` computed on blocks of rows whose features take at most
    ``PREDICT_CHUNK_BYTES`` (``row_bytes`` per sample), stacked."""
    step = max(1, PREDICT_CHUNK_BYTES // max(int(row_bytes), 1))
    if X.shape[0] <= step:
        return fn(X)
    return np.concatenate([fn(X[a : a + step]) for a in range(0, X.shape[0], step)])


#: Fitted attributes that only some estimation modes set.
_MODE_ATTRIBUTES = (
    "alpha_",
    "lambda_",
    "scores_",
    "n_iter_",
    "groups_",
    "n_nonzero_coefs_",
    "support_",
)

__all__ = ["KBMRegressorBase"]


class KBMRegressorBase(RegressorMixin, BaseEstimator):
    """Shared machinery of the KBM regressors (not public).

    A subclass defines the model as rows of a linear system
    ``Phi(X) w = Y`` through these hooks:

    * ``_check_X(X, reset)``: validated float array;
    * ``_setup(X, Y)``: model-specific fitted attributes, at the first fit;
    * ``_design(X, basis=None)``: ``(rows, n_params)`` design matrix, in the
      estimator's basis or the one given;
    * ``_column_layout()``: the :class:`~sklearn_kbm._columns.ColumnLayout`
      of the design (blocks, joints, orders, change of basis);
    * ``_gamma_per_joint``: the KBM weights, one per joint;
    * ``_rows_to_outputs(V)``: ``(rows, k)`` row values to ``(m, n_outputs)``;
    * ``_target_rows(Y)``: ``(rows, n_outputs)`` targets;
    * ``_rows_per_sample``: rows that one sample contributes;
    * ``_row_scale(n_rows)``: optional per-row weights (``None``: unweighted);
    * ``_set_W(W)`` / ``_get_W()``: store the ``(n_params, n_outputs)`` solution
      as ``coef_`` and read it back;
    * ``_predict_validated(X)``: predictions for a validated X;
    * ``_missing_excitation(lo, hi)``: what the input ranges leave undetermined.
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
        """Batch fit on all samples, by the rule of ``estimation``.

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
        a call after :meth:`fit` refines the fitted model (whatever its
        ``estimation``; a Bayesian posterior is then dropped, as it no longer
        describes the parameters).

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
        self._posterior = None
        return self._update(X, Y, method=self.incremental)

    def predict(self, X, return_std=False):
        """Predict the targets, and their standard deviations if asked.

        Parameters
        ----------
        X : array-like of shape (m, n_features)
        return_std : bool, default=False
            Also return the predictive standard deviation of each output (the
            noise and the parameter uncertainty), as scikit-learn's
            ``BayesianRidge`` and ``GaussianProcessRegressor`` do. Needs a
            model fitted with ``estimation="bayesian"``.

        Returns
        -------
        y : ndarray of shape (m,) or (m, n_outputs)
        y_std : ndarray of the same shape
            Only if ``return_std``.
        """
        check_is_fitted(self)
        X = self._check_X(X, reset=False)
        y = self._predict_validated(X)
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
        X : array-like of shape (m, n_features)
        y : array-like of shape (m,) or (m, n_outputs)
        sample_weight : array-like of shape (m,), default=None

        Returns
        -------
        score : float
        """
        return super().score(X, y, sample_weight=sample_weight)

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

    def _weighted_rows(self, X, Y, *, basis=None):
        Phi = self._design(X, basis=basis)
        T = self._target_rows(Y)
        scale = self._row_scale(Phi.shape[0])
        if scale is not None:
            Phi = Phi * scale[:, None]
            T = T * scale[:, None]
        return Phi, T

    @property
    def _solve_basis(self):
        """Basis of the batch solve. The Bayesian and sparse modes work in
        Fourier coordinates (their groups and supports are defined there);
        so does plain least squares (``alpha=0``), whose solution does not
        depend on the basis but whose conditioning does: the Fourier design
        is orthogonal on the full circle, while the Bezier one of 6 joints is
        too ill-conditioned for a Cholesky factor. The coefficients are then
        mapped exactly to ``basis``. A ridge penalty (``alpha > 0`` or
        ``"auto"``) is a statement about the coefficients of ``basis`` itself,
        so it is solved there; so is the minimum-norm solution of a ``fit``
        on fewer equations than parameters."""
        if self.estimation != "ridge":
            return "fourier"
        if getattr(self, "_minimum_norm_fit", False):
            return self.basis
        return "fourier" if self._plain_least_squares else self.basis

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

    def _to_basis(self, W):
        """Coefficients solved in ``_solve_basis`` to those of ``basis``."""
        if self._solve_basis == self.basis:
            return W
        return self._column_layout().from_fourier(
            W, basis=self.basis, gamma=self._gamma_per_joint
        )

    def _warn_if_underdetermined(self, m):
        p = self.n_params_
        if self.estimation == "ridge" and m * self._rows_per_sample < p:
            warn_user(
                f"{type(self).__name__} has {p} parameters and got {m} samples; "
                f"at least {self._n_samples_minimum(p)} samples are needed for a "
                f"unique solution. Returning the minimum-norm solution "
                f"(estimation='sparse' or 'bayesian' can do with fewer)."
            )

    def _warn_if_rank_deficient(self, m, rank=None, null_space=None):
        """Warn when enough samples still leave parameters undetermined,
        naming the terms that weigh most in the undetermined directions."""
        p = self.n_params_
        if rank is None or rank >= p or m * self._rows_per_sample < p:
            return  # full rank, or the sample count already warned
        where = ""
        if null_space is not None and self._solve_basis == "fourier":
            layout = self._column_layout()
            # The two Coulomb levels of a joint (qd > 0, qd < 0) and a constant
            # torque are one function wherever qd != 0: with no sample at
            # qd = 0 their split is undetermined but predicts nothing else.
            benign = (layout.block == "coulomb") | (
                (layout.block == "h") & (layout.joints == 0)
            )
            outside = null_space[~benign]
            if not outside.size or np.linalg.norm(outside, 2) < 1e-6:
                return
            where = (
                f"; the {p - rank} undetermined combinations weigh most on "
                + layout.describe(null_space)
            )
        warn_user(
            f"the {m} samples determine only {rank} of the {p} parameters of "
            f"{type(self).__name__} (numerical rank){where}. Returning the "
            f"minimum-norm solution: predictions that need the undetermined "
            f"terms are not determined by the data (sample where they act, or "
            f"use estimation='bayesian' or alpha > 0)."
        )

    def _check_mode_parameters(self):
        """Cross-parameter checks of the estimation mode (in ``fit``)."""
        if self.estimation == "bayesian":
            self._column_layout().groups(self.prior_groups)  # raises if nonsense

    def _check_normal_size(self):
        """Refuse, before allocating, normal equations beyond NORMAL_MAX_BYTES."""
        p = self.n_params_
        if (self.estimation != "ridge" or self.solver == "normal") and (
            8 * p * p > NORMAL_MAX_BYTES
        ):
            raise ValueError(
                f"estimation={self.estimation!r} with {p} parameters needs "
                f"{8 * p * p / 2**30:.1f} GiB of normal equations, more than the "
                f"limit of {NORMAL_MAX_BYTES / 2**30:.0f} GiB; use fewer joints "
                f"(or estimation='ridge' with solver='lstsq')."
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

    def _batch_solve(self, X, Y):
        """Validated data to ``(W, fitted attributes)``: for ridge one
        ``lstsq`` of the whole design when it is small enough (or
        ``solver="lstsq"``), else normal equations accumulated over chunks of
        samples; the Bayesian and sparse modes always take the latter."""
        self._minimum_norm_fit = X.shape[0] * self._rows_per_sample < self.n_params_
        try:
            return self._batch_solve_in(X, Y)
        finally:
            del self._minimum_norm_fit

    def _batch_solve_in(self, X, Y):
        p = self.n_params_
        self._check_mode_parameters()
        self._check_normal_size()
        solver = self.solver
        if solver == "auto":
            rows = X.shape[0] * self._rows_per_sample
            solver = "lstsq" if rows * p * 8 <= LSTSQ_MAX_BYTES else "normal"
        if solver == "lstsq" and self.estimation == "ridge":
            self._warn_if_underdetermined(X.shape[0])
            report = {}
            W, alpha = solve_least_squares(
                *self._weighted_rows(X, Y, basis=self._solve_basis),
                self._check_alpha(),
                report=report,
            )
            self._warn_if_rank_deficient(X.shape[0], **report)
            return self._to_basis(W), {"alpha_": alpha, "n_iter_": 1}
        ne = NormalEquations(p, self._n_outputs_rows)
        if solver == "lstsq" and self.estimation == "bayesian":
            # the design fits in memory: its residuals are exact, where those
            # of the normal equations cancel (noise-free data stay exact)
            design = self._weighted_rows(X, Y, basis="fourier")
            ne.add(*design)
            return self._solve_normal(ne, X.shape[0], design=design)
        self._prepare_normal(X)
        self._accumulate(ne, X, Y)
        return self._solve_normal(ne, X.shape[0])

    def _accumulate(self, ne, X, Y):
        step = self._chunk_samples()
        maps = getattr(self, "_solve_maps", None)
        layout = self._column_layout() if maps else None
        for a in range(0, X.shape[0], step):
            sl = slice(a, a + step)
            Phi, T = self._weighted_rows(X[sl], Y[sl], basis=self._solve_basis)
            if maps:
                Phi = layout.map_design(Phi, maps)
            ne.add(Phi, T)

    def _chunk_samples(self):
        """Samples per chunk of the normal-equations accumulation."""
        rps = self._rows_per_sample
        rows = max(CHUNK_BYTES // (8 * self.n_params_), CHUNK_MIN_ROWS)
        return max(rows // rps, 1)

    def _prepare_normal(self, X):
        """Before normal equations are accumulated (``X``: the first samples).

        Plain least squares from normal equations is solved in a basis of
        each joint that is orthonormal over the samples' angles (from the
        Fourier one by an upper-triangular map): the Gram matrix of Fourier
        functions on a range like +-45 deg has a condition number near 1e17
        (the squared one of the design), which no factorisation survives;
        in the orthonormal basis it is that of the design's correlations.
        The coefficients are mapped back exactly (the bases span the same
        functions)."""
        self._solve_maps = None
        if self._plain_least_squares and self._solve_basis == "fourier":
            self._solve_maps = _orthonormal_maps(
                self._column_layout(), *self._joint_angles(X)
            )

    def _solve_normal(self, ne, m, design=None):
        """Solve accumulated normal equations by the rule of ``estimation``."""
        self._warn_if_underdetermined(m)
        maps = self.__dict__.pop("_solve_maps", None)  # set by _prepare_normal
        if self.estimation == "ridge":
            W, alpha = ne.solve(self._check_alpha(), overwrite=True)
            null = ne.null_space
            if maps:  # back to Fourier coefficients (and directions)
                layout = self._column_layout()
                W = layout.map_coefficients(W, maps)
                if null is not None:
                    null = np.linalg.qr(layout.map_coefficients(null, maps))[0]
            if alpha == 0.0:
                self._warn_if_rank_deficient(m, ne.rank, null)
            return self._to_basis(W), {"alpha_": alpha, "n_iter_": 1}
        layout = self._column_layout()
        A = symmetrize_upper(ne.A)
        if self.estimation == "bayesian":
            groups = layout.groups(self.prior_groups)
            W_F, info = self._bayesian_solution(A, ne, groups, design)
        else:
            W_F, info = self._sparse_solution(A, ne, m)
        return self._to_basis(W_F), info

    def _bayesian_solution(self, A, ne, groups, design=None):
        """Evidence maximisation per output on symmetric normal equations
        (with the design ``(Phi, T)`` for exact residuals, if given)."""
        k = ne.B.shape[1]
        fits = [
            evidence_maximisation(
                A,
                ne.B[:, j],
                ne.yy[j],
                ne.n_rows,
                groups,
                max_iter=self.max_iter,
                tol=self.tol,
                candidates=_bayes_candidates(A, ne.B[:, j], ne.yy[j], ne.n_rows),
                design=None if design is None else (design[0], design[1][:, j]),
            )
            for j in range(k)
        ]
        if not all(f.converged for f in fits):
            warn_user(
                f"the evidence maximisation did not converge in max_iter="
                f"{self.max_iter} iterations; increase max_iter.",
                ConvergenceWarning,
            )
        single = k == 1
        info = {
            "alpha_": _one(np.array([f.noise_precision for f in fits]), single),
            "lambda_": _one(np.array([f.group_precision for f in fits]), single),
            "scores_": fits[0].scores if single else [f.scores for f in fits],
            "n_iter_": _one(np.array([f.n_iter for f in fits]), single),
            "groups_": groups,
            "_posterior": [f.posterior for f in fits],
        }
        return np.column_stack([f.coef for f in fits]), info

    def _sparse_solution(self, A, ne, m):
        """Matching pursuit per output on symmetric normal equations."""
        rows = ne.n_rows
        if self.max_terms is not None and self.max_terms > rows:
            raise ValueError(
                f"max_terms={self.max_terms} exceeds the {rows} equations of "
                f"the data ({m} samples x {self._rows_per_sample} rows each): "
                f"a sparse model cannot have more terms than equations."
            )
        k = ne.B.shape[1]
        fits = [
            omp_information_criterion(
                A,
                ne.B[:, j],
                ne.yy[j],
                rows,
                max_terms=self.max_terms,
                criterion=self.criterion,
            )
            for j in range(k)
        ]
        single = k == 1
        support = np.array([f.support for f in fits])
        info = {
            "alpha_": 0.0,
            "support_": _one(support, single),
            "n_nonzero_coefs_": _one(support.sum(axis=1), single),
            "scores_": fits[0].scores if single else [f.scores for f in fits],
            "n_iter_": _one(np.array([f.n_iter for f in fits]), single),
        }
        return np.column_stack([f.coef for f in fits]), info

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
                self._check_mode_parameters()
                self._check_normal_size()
                ne = NormalEquations(self.n_params_, self._n_outputs_rows)
                self._prepare_normal(X)
                lo, hi = X.min(axis=0), X.max(axis=0)
            self._accumulate(ne, X, Y)
            lo, hi = np.minimum(lo, X.min(axis=0)), np.maximum(hi, X.max(axis=0))
            m += X.shape[0]
        if ne is None:
            raise ValueError("fit_batches got no (X, y) blocks.")
        self._warn_if_unexcited(lo, hi)
        return self._store_batch(*self._solve_normal(ne, m), m)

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
        step = max(1, STD_CHUNK_ROWS // self._rows_per_sample)
        parts = []
        for a in range(0, X.shape[0], step):
            Phi = self._design(X[a : a + step], basis="fourier")
            scale = self._row_scale(Phi.shape[0])
            scale = np.ones(Phi.shape[0]) if scale is None else scale
            var = np.column_stack(
                [
                    post.parameter_variance(Phi)
                    + 1.0 / (post.noise_precision * scale**2)
                    for post in posterior
                ]
            )
            parts.append(self._rows_to_outputs(var))
        return np.sqrt(np.concatenate(parts))

    def _warn_if_unexcited(self, lo, hi):
        """Warn when the data leave parameters undetermined, naming the inputs
        that never vary (``lo``/``hi``: column-wise range of X)."""
        missing = self._missing_excitation(lo, hi)
        if missing:
            warn_user(
                f"the samples do not determine every parameter of "
                f"{type(self).__name__}: " + "; ".join(missing) + ". Predictions "
                "that need the missing terms are not determined by the data."
            )

    def _update(self, X, Y, *, method):
        if method == "batch":
            self._warn_if_unexcited(X.min(axis=0), X.max(axis=0))
            return self._store_batch(*self._batch_solve(X, Y), X.shape[0])
        W = self._get_W().copy()
        if method == "auto":
            method = "rls" if self.n_params_ <= RLS_AUTO_MAX else "nlms"
        if method == "nlms":
            # one normalised step per equation (row): invariant to row weights;
            # in Fourier coordinates, where the features are orthogonal over
            # the circle and the steps converge (in Bezier ones they crawl)
            Phi, T = self._weighted_rows(X, Y, basis="fourier")
            layout, g = self._column_layout(), self._gamma_per_joint
            W = layout.to_fourier(W, basis=self.basis, gamma=g)
            nlms_update(
                W, Phi, T, learning_rate=self.learning_rate, epsilon=self.epsilon
            )
            W = layout.from_fourier(W, basis=self.basis, gamma=g)
        else:  # rls
            Phi, T = self._weighted_rows(X, Y)
            P = getattr(self, "_P", None)
            if P is None:
                init = self.rls_init
                if isinstance(init, str):  # "auto": scale-aware
                    s = float(np.mean(np.sum(Phi * Phi, axis=1))) / Phi.shape[1]
                    init = RLS_AUTO_SCALE / s if s > 0 else RLS_AUTO_SCALE
                P = rls_init_matrix(Phi.shape[1], init)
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


def _one(values, single):
    """The first entry for a single-output system, else the whole array."""
    return values[0] if single else values


def _bayes_candidates(A, b, yy, n_rows):
    """Columns for the Bayesian mode on designs wider than BAYES_DENSE_MAX.

    Each evidence iteration factors the ``p x p`` posterior precision; beyond
    BAYES_DENSE_MAX columns (the 6-joint Lagrangian model has 23,189) the
    candidates are the first columns of the orthogonal-matching-pursuit path,
    run on past its BIC optimum (to twice its length, at most
    BAYES_CANDIDATES_MAX), so that the prior, not the greedy path, decides
    which of them stay. ``None`` (all columns) on smaller designs.
    """
    p = A.shape[0]
    if p <= BAYES_DENSE_MAX:
        return None
    path = omp_information_criterion(
        A,
        b,
        yy,
        n_rows,
        max_terms=min(p, max(n_rows - 1, 1), BAYES_CANDIDATES_MAX),
        patience_factor=1.0,
    ).path
    return path


def _orthonormal_maps(layout, Q, center, max_samples=20_000):
    """Per ``(degree, joint)``: the upper-triangular ``T`` for which the
    functions ``f_j(theta) @ T`` of joint ``j`` (``f_j``: its Fourier
    functions) are orthonormal over the angles ``Q[:, j] - center[j]``
    (at most ``max_samples`` of them, evenly strided). Joints whose functions
    are dependent over the samples keep the Fourier ones."""
    Q = np.asarray(Q, dtype=float)
    if Q.shape[0] > max_samples:
        Q = Q[:: -(-Q.shape[0] // max_samples)]
    maps = {}
    degrees = {seg.degree for seg in layout.segments if seg.joints}
    for d in degrees:
        F, _ = joint_factors(Q, degree=d, gamma=0.5, center=center, basis="fourier")
        for j in range(Q.shape[1]):
            G = F[:, j].T @ F[:, j] / len(F)
            try:
                R = linalg.cholesky(G, lower=False)
            except linalg.LinAlgError:
                continue
            if np.linalg.cond(R) < 1e6:  # else dependent: keep Fourier
                maps[(d, j)] = linalg.solve_triangular(R, np.eye(d + 1))
    return maps
