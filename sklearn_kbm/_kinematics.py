"""KBMForwardKinematics: exact forward kinematics of serial revolute chains."""

from __future__ import annotations

from numbers import Integral

import numpy as np
from sklearn.utils._param_validation import Options, StrOptions
from sklearn.utils.validation import check_is_fitted

from ._base import KBMRegressorBase
from ._basis import check_n_columns, tensor_basis
from ._features import _CENTER, _GAMMA, BezierFeatures
from ._structures import KinematicsStructure, in_chunks
from .evaluators import PositionEvaluator

__all__ = ["KBMForwardKinematics"]


class KBMForwardKinematics(KBMRegressorBase):
    r"""Kinematic Bézier Map of the forward kinematics, ``G B(theta) = x``.

    Every position coordinate and rotation-matrix entry of any frame of a
    serial revolute chain with ``n`` joints is a linear combination of the
    ``3**n`` degree-2 tensor-product basis functions (paper, eq. (2)-(3);
    user guide, :ref:`forward-kinematics`). :meth:`fit` solves for the control points
    ``G`` by least squares: exact for noise-free data with at least ``3**n``
    generic samples. :meth:`partial_fit` adapts them by normalised least mean
    squares (the paper's delta rule) or recursive least squares.

    Parameters
    ----------
    degree : {2, 4}, default=2
        Degree of the per-joint basis; 2 is exact for kinematics.
    gamma : float or array-like of shape (n_joints,), default=0.5
        KBM weight, ``0 < |gamma| < 1`` (see :class:`BezierFeatures`).
    center : float or array-like of shape (n_joints,), default=0.0
        Centre of each joint's well-conditioned range.
    basis : {"bezier", "fourier"}, default="bezier"
    alpha : float, "auto" or array-like, default=0.0
        Ridge penalty ``alpha |G|^2``, used by ``estimation="ridge"`` only. ``0`` is plain
        (minimum-norm) least squares; ``"auto"`` picks alpha by generalised
        cross-validation over a grid relative to the largest squared singular
        value of the features; an array gives the candidates.
    estimation : {"ridge", "bayesian", "sparse"}, default="ridge"
        How :meth:`fit` estimates the parameters (see the user guide,
        :ref:`estimation-modes`):

        * ``"ridge"``: least squares, with the ridge penalty ``alpha``;
        * ``"bayesian"``: a Gaussian prior with one precision per group of
          columns (``prior_groups``) and one noise precision per output, all
          set by maximising the marginal likelihood; gives
          ``predict(X, return_std=True)``;
        * ``"sparse"``: orthogonal matching pursuit, the number of terms
          chosen by ``criterion``; exact from fewer samples than parameters
          when the true map is sparse in the Fourier basis.

        The Bayesian and sparse modes work in Fourier coordinates and map
        ``coef_`` to ``basis``: their predictions do not depend on ``basis``
        or ``gamma``.
    prior_groups : {"block+joints+order", "block+joints", "block", "joints", "single"} or array-like, default="block+joints+order"
        Bayesian mode: which columns share a prior precision.
        ``"block+joints+order"`` groups the basis functions by the set of
        joints they depend on and their harmonic order (``"block+joints"`` and
        ``"joints"`` by the set of joints only); ``"single"`` is one precision
        for all (scikit-learn's ``BayesianRidge``); an array gives one integer
        label per parameter.
    max_iter : int, default=300
        Bayesian mode: most evidence-maximisation iterations.
    tol : float, default=1e-4
        Bayesian mode: stop when the log marginal likelihood changes by less
        than ``tol`` times its magnitude.
    max_terms : int or None, default=None
        Sparse mode: longest selection path (at most the number of samples
        times outputs per sample); ``None`` lets the criterion stop it.
    criterion : {"bic", "aic"}, default="bic"
        Sparse mode: information criterion that picks the number of terms.
    learning_rate : float, default=0.5
        NLMS step ``mu`` in ``w += mu * e * phi / (epsilon + |phi|^2)``,
        ``0 < mu < 2``. The steps are taken in Fourier coordinates (whatever
        ``basis``), where the features are orthogonal over the circle. ``mu``
        trades speed for noise: 1 fits each sample exactly (fastest from
        scratch on noise-free data), smaller values average noise out.
    epsilon : float, default=1e-8
        Regulariser of the NLMS normalisation.
    incremental : {"auto", "nlms", "rls"}, default="auto"
        Rule used by :meth:`partial_fit`. ``"auto"``: RLS up to 4096
        parameters (its ``p x p`` matrix then takes at most 128 MiB; it is
        least squares solved recursively, so a stream converges as a batch
        fit does), NLMS beyond (``p`` per step instead of ``p^2``).
    forgetting_factor : float, default=1.0
        RLS forgetting factor ``lambda`` in (0, 1].
    rls_init : float or "auto", default="auto"
        RLS starts from ``P = rls_init * I``: RLS is then ridge regression with
        ``alpha = 1 / rls_init`` around the current coefficients. ``"auto"``
        scales it to the data: ``1e6 / s`` with ``s`` the mean squared feature
        value of the first batch (a negligible ridge, so that a stream from
        scratch converges to the least-squares fit); a smaller value keeps an
        adapted model closer to its batch fit.
    solver : {"auto", "lstsq", "normal"}, default="auto"
        Batch solver: one LAPACK least squares of the whole design matrix, or
        normal equations accumulated over chunks of samples (memory independent
        of the sample count; squares the condition number). ``"auto"`` uses
        ``"lstsq"`` while the design matrix fits in 2 GiB.

    Attributes
    ----------
    coef_ : ndarray of shape (n_outputs, (degree + 1) ** n_joints)
        The control points ``G`` in the chosen basis (one row per output).
    alpha_ : float or ndarray of shape (n_outputs,)
        Ridge mode: the ridge penalty used. Bayesian mode: the learned noise
        precision of each output (as in ``BayesianRidge``). Sparse mode: 0.
    lambda_ : ndarray of shape (n_outputs, n_groups)
        Bayesian mode: learned prior precision of each group (``inf``: the
        group was pruned, its coefficients are zero).
    groups_ : ndarray of shape (n_params,)
        Bayesian mode: group label of each parameter.
    support_ : ndarray of bool, shape (n_outputs, n_params)
        Sparse mode: the selected Fourier-basis columns of each output.
    n_nonzero_coefs_ : ndarray of shape (n_outputs,)
        Sparse mode: number of selected terms per output.
    scores_ : list of ndarray
        Bayesian mode: the log marginal likelihood after each iteration;
        sparse mode: the criterion after 0, 1, 2, ... terms (per output).
    n_iter_ : ndarray of shape (n_outputs,)
        Iterations (Bayesian) or selection steps (sparse) per output; 1 for
        ridge (one direct solve).
    n_features_in_ : int
        Number of joints.
    n_outputs_ : int
    n_params_ : int
        ``(degree + 1) ** n_joints``.
    n_samples_seen_ : int
    features_ : BezierFeatures
        The fitted feature map.

    Notes
    -----
    Inputs of any float dtype are converted to float64, and predictions are
    float64: the fits are exact to rounding, and float32 joint data would lose
    those digits (scikit-learn's ``Ridge`` keeps float32; this package does
    not, on purpose).

    Examples
    --------
    A planar two-link arm, ``x = l1 cos q0 + l2 cos(q0 + q1)``:

    >>> import numpy as np
    >>> from sklearn_kbm import KBMForwardKinematics
    >>> rng = np.random.default_rng(0)
    >>> Q = rng.uniform(-2, 2, size=(12, 2))
    >>> def fk(Q):
    ...     return np.c_[np.cos(Q[:, 0]) + 0.5 * np.cos(Q.sum(1)),
    ...                  np.sin(Q[:, 0]) + 0.5 * np.sin(Q.sum(1))]
    >>> model = KBMForwardKinematics().fit(Q, fk(Q))
    >>> Q_test = rng.uniform(-2, 2, size=(100, 2))
    >>> bool(np.abs(model.predict(Q_test) - fk(Q_test)).max() < 1e-12)
    True
    >>> model.jacobian(Q_test[:1]).shape  # (samples, outputs, joints)
    (1, 2, 2)
    """

    _parameter_constraints: dict = {
        **KBMRegressorBase._parameter_constraints,
        "degree": [Options(Integral, {2, 4})],
        "gamma": _GAMMA,
        "center": _CENTER,
        "basis": [StrOptions({"bezier", "fourier"})],
    }

    def __init__(
        self,
        *,
        degree=2,
        gamma=0.5,
        center=0.0,
        basis="bezier",
        alpha=0.0,
        estimation="ridge",
        prior_groups="block+joints+order",
        max_iter=300,
        tol=1e-4,
        max_terms=None,
        criterion="bic",
        learning_rate=0.5,
        epsilon=1e-8,
        incremental="auto",
        forgetting_factor=1.0,
        rls_init="auto",
        solver="auto",
    ):
        self.degree = degree
        self.gamma = gamma
        self.center = center
        self.basis = basis
        self.alpha = alpha
        self.learning_rate = learning_rate
        self.epsilon = epsilon
        self.incremental = incremental
        self.forgetting_factor = forgetting_factor
        self.rls_init = rls_init
        self.solver = solver
        self.estimation = estimation
        self.prior_groups = prior_groups
        self.max_iter = max_iter
        self.tol = tol
        self.max_terms = max_terms
        self.criterion = criterion

    # ------------------------------------------------------------- hooks
    def _setup(self, X, Y, *, y_range=None):
        self.features_ = BezierFeatures(
            degree=self.degree, gamma=self.gamma, center=self.center, basis=self.basis
        ).fit(X)
        self.n_params_ = self.features_.n_output_features_
        self._y_1d = Y.ndim == 1
        self.n_outputs_ = 1 if Y.ndim == 1 else Y.shape[1]

    @property
    def _structure(self) -> KinematicsStructure:
        return KinematicsStructure(self.features_, self.n_outputs_)

    def _check_columns(self, X, *, reset):
        if not reset and X.shape[1] != self.features_.n_features_in_:
            raise ValueError(
                f"X has {X.shape[1]} joint columns, but {type(self).__name__} "
                f"was fitted with {self.features_.n_features_in_} joints."
            )

    def fast_predictor(self) -> PositionEvaluator:
        """A control-rate evaluator of the fitted map and its Jacobian.

        The coefficients are mapped once, exactly, to the frequency basis
        ``cos(k . theta)``, ``sin(k . theta)``; the evaluator does no input
        validation and is a snapshot of the model
        (see :class:`~sklearn_kbm.evaluators.PositionEvaluator`).

        Returns
        -------
        evaluator : PositionEvaluator
            ``evaluator(q)`` and ``evaluator.jacobian(q)`` for one sample,
            ``evaluator.predict_rows(Q)`` for a small batch.

        Examples
        --------
        >>> import numpy as np
        >>> from sklearn_kbm import KBMForwardKinematics
        >>> from sklearn_kbm.datasets import load_robot, make_forward_kinematics
        >>> Q, P = make_forward_kinematics(load_robot("ur5", n_joints=3), 60, random_state=0)
        >>> fk = KBMForwardKinematics().fit(Q, P).fast_predictor()
        >>> bool(np.allclose(fk(Q[0]), P[0], atol=1e-9))
        True
        """
        return PositionEvaluator(self)

    def jacobian(self, X):
        """Exact Jacobian of the learned map from the basis derivatives.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_joints)
            Joint angles (radians).

        Returns
        -------
        J : ndarray of shape (n_samples, n_outputs, n_joints)
            ``J[s, k, j] = d prediction_k / d theta_j`` at sample ``s``.
        """
        check_is_fitted(self)
        X = self._check_X(X, reset=False)
        m, n = X.shape
        check_n_columns(
            self.n_params_ * (n + 1), min(m, 1), "KBMForwardKinematics.jacobian"
        )

        def block(x):
            _, dPhi = tensor_basis(
                x,
                degree=self.degree,
                gamma=self.features_.gamma_,
                center=self.features_.center_,
                basis=self.basis,
                derivative=True,
            )
            return np.einsum("spj,kp->skj", dPhi, self.coef_)

        return in_chunks(block, X, 8 * self.n_params_ * (n + 1))

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags
