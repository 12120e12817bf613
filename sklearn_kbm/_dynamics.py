"""KBMInverseDynamics: the paper's structure and the Lagrangian structure."""

from __future__ import annotations

from numbers import Integral
from typing import TYPE_CHECKING

import numpy as np
from sklearn.base import clone
from sklearn.utils._param_validation import Interval, StrOptions
from sklearn.utils.validation import check_array, check_is_fitted

from ._base import RLS_AUTO_MAX, KBMRegressorBase, in_chunks
from ._basis import check_center, check_gamma, check_n_columns, tensor_basis
from ._features import (
    _CENTER,
    _GAMMA,
    InverseDynamicsFeatures,
    check_terms,
    split_joint_columns,
)
from .evaluators import LagrangianTorqueEvaluator, TorqueEvaluator
from .evaluators._paper_map import lagrangian_to_paper

if TYPE_CHECKING:
    from .evaluators import RLSTorqueEvaluator
from ._lagrangian import LagrangianLayout, inertia_from_params, lagrangian_regressor

__all__ = ["KBMInverseDynamics"]

_RIGID = ("inertia", "coriolis", "gravity")
_FRICTION = {
    False: (),
    True: ("viscous", "coulomb"),
    "viscous": ("viscous",),
    "coulomb": ("coulomb",),
}


class KBMInverseDynamics(KBMRegressorBase):
    r"""Kinematic Bézier Map of the inverse dynamics ``Q = M qdd + C qd + h``.

    Two structures share this API:

    * ``structure="paper"`` (Sec. III of the paper): each joint torque is its
      own linear model of the coefficient matrix ``B_(M,C,h)`` of
      :class:`InverseDynamicsFeatures`, ``G B = Q`` with ``G`` of shape
      ``(n, p)``, ``p = n(n+3)/2 * 5**(n-1) + 3**n`` (1831 for 4 joints);
      at least ``p`` samples are needed.
    * ``structure="lagrangian"`` (beyond the paper; user guide,
      :ref:`lagrangian-structure`): one symmetric inertia matrix ``M(q)`` and one potential
      ``V(q)`` in KBM bases, ``Q = M qdd + Mdot qd - 1/2 d(qd^T M qd)/dq +
      dV/dq``, linear in one shared parameter vector (666 parameters for 4
      joints, each sample gives ``n`` equations: exact from 167 samples).

    Parameters
    ----------
    structure : {"paper", "lagrangian"}, default="paper"
    terms : tuple of str, default=("inertia", "coriolis", "gravity")
        The rigid-body components to learn; a subset learns a component on its
        own from data that contains only it (paper, Sec. III.A.1-3).
    friction : bool or {"viscous", "coulomb"}, default=False
        Add joint-side viscous (``b_i qd_i``) and/or Coulomb friction
        (``c+_i`` for ``qd_i > 0``, ``c-_i`` for ``qd_i < 0``: asymmetric, as
        the Robotics Toolbox's PUMA 560 has it), each acting on its own torque
        ``i`` only. ``True`` adds both.
    gamma : float or array-like of shape (n_joints,), default=0.5
        KBM weight ``0 < |gamma| < 1``. ``gamma = cos(a)`` makes joint angles
        within ``center +- a`` the best-conditioned part of the basis, which
        helps noise-free least squares on a restricted range. On noisy data it
        does not: ridge extrapolates best in the Fourier basis and worse the
        larger gamma (measured on the PUMA, +-45 deg, 5 % noise: extrapolation
        nMSE 0.16 Fourier, 0.55 at 0.5, 5.8 at cos 45 deg); the Bayesian and
        sparse modes do not depend on gamma (user guide, "Choosing gamma").
    center : float or array-like of shape (n_joints,), default=0.0
    basis : {"bezier", "fourier"}, default="bezier"
    alpha : float, "auto" or array-like, default=0.0
        Ridge penalty, used by ``estimation="ridge"`` only; ``"auto"`` selects it by
        generalised cross-validation (one SVD of the design, or one
        eigendecomposition of the normal equations); the value used is
        ``alpha_``.
    estimation : {"ridge", "bayesian", "sparse"}, default="ridge"
        How :meth:`fit` estimates the parameters (user guide,
        :ref:`estimation-modes`): ridge least squares; ``"bayesian"``, one
        prior precision per group of columns (``prior_groups``) and one noise
        precision per torque (paper) or for the weighted torque rows
        (Lagrangian), set by maximising the marginal likelihood, with
        ``predict(X, return_std=True)``; ``"sparse"``, orthogonal matching
        pursuit stopped by ``criterion``. On noisy torques use
        ``"bayesian"``: with the default groups it is the most accurate mode,
        in interpolation and extrapolation (see the benchmarks). The Bayesian
        and sparse modes work in Fourier coordinates (their predictions do not
        depend on ``basis`` or ``gamma``).
    prior_groups : {"block+joints+order", "block+joints", "block", "joints", "single"} or array-like, default="block+joints+order"
        Bayesian mode: columns that share a prior precision. The default gives
        each block (``M_ab`` or ``V`` in the Lagrangian structure; each
        multiplier ``qdd_j``, ``qd_j qd_k`` or the gravity block ``h`` in the
        paper's) one precision per set of joints its basis functions depend on
        and per harmonic order: distal links are light, so terms in distal
        joints are small, and second harmonics are smaller than first ones; a
        prior shared by all terms cannot know that. ``"block+joints"`` drops
        the order, ``"block"`` and ``"joints"`` keep one criterion,
        ``"single"`` is scikit-learn's ``BayesianRidge``; an array gives one
        integer label per parameter.
    max_iter : int, default=300
        Bayesian mode: most evidence-maximisation iterations.
    tol : float, default=1e-4
        Bayesian mode: relative change of the log marginal likelihood at which
        the iterations stop.
    max_terms : int or None, default=None
        Sparse mode: longest selection path, at most the number of equations
        (samples, times ``n_joints`` in the Lagrangian structure).
    criterion : {"bic", "aic"}, default="bic"
        Sparse mode: information criterion that picks the number of terms.
    output_weights : "auto", None or array-like of shape (n_joints,), default="auto"
        Lagrangian structure only: torque row ``i`` is weighted by
        ``output_weights[i]`` in the shared least-squares problem. ``"auto"``
        uses ``1 / (max - min)`` of each training torque, the inverse of its
        noise scale under the paper's noise model, so that the noise of a large
        joint does not swamp a small one. In the paper structure each joint has
        its own parameters and weighting changes nothing.
    solver : {"auto", "lstsq", "normal"}, default="auto"
        See :class:`KBMForwardKinematics`.
    learning_rate, epsilon, incremental, forgetting_factor, rls_init
        Incremental learning by :meth:`partial_fit`, see
        :class:`KBMForwardKinematics`.
    n_joints : int or None, default=None
        Fix the joint count (X must have ``3 * n_joints`` columns).

    Attributes
    ----------
    coef_ : ndarray
        ``G`` of shape ``(n_joints, p)`` (paper) or the shared parameter
        vector of shape ``(p,)`` (Lagrangian).
    n_joints_ : int
    n_params_ : int
    alpha_ : float or ndarray of shape (n_joints,)
        Ridge mode: the penalty used. Bayesian mode: the learned noise
        precision (one per torque in the paper structure, one for the weighted
        rows in the Lagrangian structure). Sparse mode: 0.
    lambda_ : ndarray
        Bayesian mode: learned prior precision of each group, shape
        ``(n_joints, n_groups)`` (paper) or ``(n_groups,)`` (Lagrangian);
        ``inf`` for a pruned group (coefficients zero).
    groups_ : ndarray of shape (n_params,)
        Bayesian mode: the group label of each parameter.
    support_ : ndarray of bool
        Sparse mode: the selected Fourier-basis columns, ``(n_joints, p)``
        (paper) or ``(p,)`` (Lagrangian).
    n_nonzero_coefs_ : int or ndarray of shape (n_joints,)
        Sparse mode: the number of selected terms.
    scores_ : ndarray or list of ndarray
        Log marginal likelihood per iteration (Bayesian) or criterion per path
        step (sparse), per torque in the paper structure.
    n_iter_ : int or ndarray
        Iterations (Bayesian) or selection steps (sparse); 1 for ridge (one
        direct solve).
    output_weights_ : ndarray of shape (n_joints,)
    features_ : InverseDynamicsFeatures
        Paper structure only.
    layout_ : LagrangianLayout
        Lagrangian structure only.

    Notes
    -----
    Inputs of any float dtype are converted to float64, and predictions are
    float64: the fits are exact to rounding, and float32 joint data would lose
    those digits (scikit-learn's ``Ridge`` keeps float32; this package does
    not, on purpose).

    Examples
    --------
    >>> from sklearn_kbm import KBMInverseDynamics
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> robot = load_robot("puma560", n_joints=3)
    >>> X, y = make_inverse_dynamics(robot, 60, random_state=0)
    >>> model = KBMInverseDynamics(structure="lagrangian").fit(X, y)
    >>> model.n_params_
    112
    >>> Xt, yt = make_inverse_dynamics(robot, 200, random_state=1)
    >>> bool(abs(model.predict(Xt) - yt).max() < 1e-9)
    True
    """

    _parameter_constraints: dict = {
        **KBMRegressorBase._parameter_constraints,
        "structure": [StrOptions({"paper", "lagrangian"})],
        "terms": [tuple, list, str],
        "friction": ["boolean", StrOptions({"viscous", "coulomb"})],
        "gamma": _GAMMA,
        "center": _CENTER,
        "basis": [StrOptions({"bezier", "fourier"})],
        "output_weights": [StrOptions({"auto"}), None, "array-like"],
        "n_joints": [Interval(Integral, 1, None, closed="left"), None],
    }

    def __init__(
        self,
        *,
        structure="paper",
        terms=_RIGID,
        friction=False,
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
        output_weights="auto",
        solver="auto",
        learning_rate=0.5,
        epsilon=1e-8,
        incremental="auto",
        forgetting_factor=1.0,
        rls_init="auto",
        n_joints=None,
    ):
        self.structure = structure
        self.terms = terms
        self.friction = friction
        self.gamma = gamma
        self.center = center
        self.basis = basis
        self.alpha = alpha
        self.output_weights = output_weights
        self.solver = solver
        self.learning_rate = learning_rate
        self.epsilon = epsilon
        self.incremental = incremental
        self.forgetting_factor = forgetting_factor
        self.rls_init = rls_init
        self.n_joints = n_joints
        self.estimation = estimation
        self.prior_groups = prior_groups
        self.max_iter = max_iter
        self.tol = tol
        self.max_terms = max_terms
        self.criterion = criterion

    # ------------------------------------------------------------- hooks
    @property
    def _rows_per_sample(self):
        return self.n_joints_ if self.structure == "lagrangian" else 1

    def _check_columns(self, X, *, reset):
        split_joint_columns(X, self.n_joints if reset else self.n_joints_)

    def _setup(self, X, Y):
        n = X.shape[1] // 3
        rigid = check_terms(self.terms, _RIGID)
        self.terms_ = rigid + _FRICTION[self.friction]
        self._y_1d = Y.ndim == 1
        if Y.ndim == 1 and n != 1:
            raise ValueError(
                f"y is 1-D but X has {n} joints; y must have one torque column per joint."
            )
        k = 1 if Y.ndim == 1 else Y.shape[1]
        if k != n:
            raise ValueError(
                f"y has {k} columns but X has 3*{n} columns: inverse dynamics "
                f"needs one torque per joint ({n})."
            )
        self.n_joints_ = n
        self.gamma_ = check_gamma(self.gamma, n)
        self.center_ = check_center(self.center, n)
        if self.structure == "paper":
            self.features_ = InverseDynamicsFeatures(
                terms=self.terms_,
                gamma=self.gamma_,
                center=self.center_,
                basis=self.basis,
            ).fit(X)
            self.n_params_ = self.features_.n_output_features_
            self._n_outputs_rows = n
            self.output_weights_ = np.ones(n)
            self.__dict__.pop("layout_", None)  # left from a Lagrangian fit
        else:
            self.layout_ = LagrangianLayout(n, friction=_FRICTION[self.friction])
            self.n_params_ = self.layout_.n_params
            check_n_columns(self.n_params_, 0, f"Lagrangian model of {n} joints")
            self._n_outputs_rows = 1
            self.output_weights_ = self._compute_output_weights(Y.reshape(len(Y), n))
            self.__dict__.pop("features_", None)  # left from a paper-structure fit

    def _compute_output_weights(self, Y):
        n = Y.shape[1]
        w = self.output_weights
        if w is None:
            return np.ones(n)
        if isinstance(w, str):  # "auto"
            span = Y.max(axis=0) - Y.min(axis=0)
            ok = span > 0
            ref = span[ok].max() if ok.any() else 1.0
            # 1/range, scaled so the largest joint keeps weight 1
            return np.where(ok, ref / np.where(ok, span, 1.0), 1.0)
        w = np.asarray(w, dtype=float)
        if w.shape != (n,) or np.any(~np.isfinite(w)) or np.any(w <= 0):
            raise ValueError(
                f"output_weights must be 'auto', None or {n} positive finite "
                f"values (one per joint); got {self.output_weights!r}."
            )
        return w

    def _split(self, X):
        return split_joint_columns(X, self.n_joints_)

    def _design(self, X, basis=None):
        basis = self.basis if basis is None else basis
        if self.structure == "paper":
            return self._paper_features(basis)._transform(X)
        q, qd, qdd = self._split(X)
        Y = self._lagrangian(q, qd, qdd, self.terms_, basis=basis)
        return Y.reshape(-1, self.n_params_)

    def _paper_features(self, basis):
        """The fitted ``features_``, or its twin in another basis."""
        if basis == self.basis:
            return self.features_
        return (
            clone(self.features_)
            .set_params(basis=basis)
            .fit(np.zeros((1, 3 * self.n_joints_)))
        )

    def _missing_excitation(self, lo, hi):
        n = self.n_joints_
        still = hi <= lo
        zero = still & (lo == 0)
        out = [
            f"joint {j} never moves (q{j} is constant)" for j in range(n) if still[j]
        ]
        needs = {"coriolis": "qd", "viscous": "qd", "coulomb": "qd", "inertia": "qdd"}
        offset = {"qd": n, "qdd": 2 * n}
        for what in ("qd", "qdd"):
            terms = [t for t in self.terms_ if needs.get(t) == what]
            dead = [j for j in range(n) if zero[offset[what] + j]]
            if terms and dead:
                names = ", ".join(f"{what}{j}" for j in dead)
                out.append(
                    f"{names} always 0, so the {'/'.join(terms)} terms "
                    f"that multiply {'them' if len(dead) > 1 else 'it'} are unseen"
                )
        if "coulomb" in self.terms_:
            for j in range(n):
                a, b = lo[n + j], hi[n + j]
                if not (a == b == 0) and (a >= 0 or b <= 0):
                    side = "negative" if a >= 0 else "positive"
                    out.append(
                        f"qd{j} is never {side}, so the Coulomb friction level "
                        f"of joint {j} for {side} velocities is unseen"
                    )
        return out

    def _joint_angles(self, X):
        return X[:, : self.n_joints_], self.center_

    def _column_layout(self):
        if self.structure == "paper":
            return self.features_.column_layout_
        return self.layout_.columns

    @property
    def _gamma_per_joint(self):
        return self.gamma_

    def _rows_to_outputs(self, V):
        out = V if self.structure == "paper" else V.reshape(-1, self.n_joints_)
        return out[:, 0] if self._y_1d else out

    def _lagrangian(self, q, qd, qdd, terms, basis=None):
        return lagrangian_regressor(
            q,
            qd,
            qdd,
            self.layout_,
            basis=self.basis if basis is None else basis,
            gamma=self.gamma_,
            center=self.center_,
            terms=terms,
        )

    def _target_rows(self, Y):
        Y = Y.reshape(len(Y), -1)
        if Y.shape[1] != self.n_joints_:
            raise ValueError(
                f"y has {Y.shape[1]} columns; the model has {self.n_joints_} joints."
            )
        return Y if self.structure == "paper" else Y.reshape(-1, 1)

    def _row_scale(self, n_rows):
        if self.structure == "paper":
            return None
        return np.tile(self.output_weights_, n_rows // self.n_joints_)

    def _set_W(self, W):
        self.coef_ = (
            np.ascontiguousarray(W.T) if self.structure == "paper" else W[:, 0].copy()
        )

    def _get_W(self):
        return self.coef_.T if self.structure == "paper" else self.coef_[:, None]

    def _predict_validated(self, X):
        if self.structure == "paper":
            out = in_chunks(
                lambda x: self.features_._transform(x) @ self.coef_.T,
                X,
                8 * self.n_params_,
            )
        else:
            n, p = self.n_joints_, self.n_params_

            def block(x):
                return self._lagrangian(*self._split(x), self.terms_) @ self.coef_

            # the regressor of a sample (n x p) and its basis factors: ~3 n p
            out = in_chunks(block, X, 3 * 8 * n * p)
        return out[:, 0] if self._y_1d else out

    # ------------------------------------------------------- components
    def _check_q(self, q, what="q"):
        check_is_fitted(self)
        q = check_array(q, dtype=np.float64, input_name=what)
        if q.shape[1] != self.n_joints_:
            raise ValueError(
                f"{what} has {q.shape[1]} columns; the model has {self.n_joints_} joints."
            )
        return q

    def _require(self, term):
        if term not in self.terms_:
            raise ValueError(f"the model was fitted without the {term!r} term.")

    def fast_predictor(
        self, *, form: str = "auto"
    ) -> TorqueEvaluator | LagrangianTorqueEvaluator:
        """A control-rate evaluator of the fitted torques: one sample in microseconds.

        The model is converted once into explicit Fourier coefficients
        (mapped exactly from any ``basis``). The evaluator does no input
        validation and is a snapshot of the model (see
        :class:`~sklearn_kbm.TorqueEvaluator`); :meth:`predict` keeps its
        checks.

        Parameters
        ----------
        form : {"auto", "paper", "lagrangian"}, default="auto"
            ``"paper"``: a :class:`~sklearn_kbm.TorqueEvaluator`, the
            coefficients of the paper's structure ``B_(M,C,h)`` (the
            Lagrangian structure's torques lie in that span, and its
            parameters are mapped onto it exactly by index arithmetic); it
            also adapts by NLMS (``nlms_step``). ``"lagrangian"`` (Lagrangian
            structure, 3 or more joints): a
            :class:`~sklearn_kbm.LagrangianTorqueEvaluator`, which evaluates
            ``M``, its gradient and ``dV/dq`` from the Lagrangian parameters
            directly, with ten times fewer coefficients at 6 joints.
            ``"auto"``: ``"lagrangian"`` for a Lagrangian model of 5 or more
            joints (where it is the faster: 2.2x at 6 joints), else
            ``"paper"``.

        Returns
        -------
        evaluator : TorqueEvaluator or LagrangianTorqueEvaluator
            ``evaluator(q, qd, qdd)`` for one sample, ``evaluator.predict_rows(X)``
            for a small batch.

        Examples
        --------
        >>> import numpy as np
        >>> from sklearn_kbm import KBMInverseDynamics
        >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
        >>> robot = load_robot("puma560", n_joints=3)
        >>> X, y = make_inverse_dynamics(robot, 400, random_state=0)
        >>> model = KBMInverseDynamics(basis="fourier").fit(X, y)
        >>> tau = model.fast_predictor()(X[0, :3], X[0, 3:6], X[0, 6:])
        >>> bool(np.allclose(tau, model.predict(X[:1])[0], rtol=1e-10, atol=1e-10))
        True
        """
        check_is_fitted(self)
        n = self.n_joints_
        if form not in ("auto", "paper", "lagrangian"):
            raise ValueError(
                f"form must be 'auto', 'paper' or 'lagrangian'; got {form!r}."
            )
        if form == "lagrangian" and (self.structure != "lagrangian" or n < 3):
            raise ValueError(
                "form='lagrangian' needs a model with structure='lagrangian' and "
                f"3 or more joints; this one has structure={self.structure!r} and "
                f"{n} joints."
            )
        if self.structure == "paper":
            W = self._column_layout().to_fourier(
                self.coef_.T, basis=self.basis, gamma=self._gamma_per_joint
            )
            return TorqueEvaluator(
                W.T, n_joints=n, terms=self.terms_, center=self.center_
            )
        theta = self._column_layout().to_fourier(
            self.coef_, basis=self.basis, gamma=self._gamma_per_joint
        )
        if form == "lagrangian" or (form == "auto" and n >= 5):
            return LagrangianTorqueEvaluator(
                theta, layout=self.layout_, terms=self.terms_, center=self.center_
            )
        coef = lagrangian_to_paper(theta, self.layout_, self.terms_)
        return TorqueEvaluator(coef, n_joints=n, terms=self.terms_, center=self.center_)

    def adaptive_predictor(
        self,
        *,
        forgetting_factor: float = 1.0,
        rls_init: float | str = "auto",
        inflation: float = 100.0,
        drift: float = 0.0,
    ) -> RLSTorqueEvaluator:
        """A control-rate evaluator that adapts by RLS (Lagrangian structure).

        As :meth:`fast_predictor`, plus ``rls_step(q, qd, qdd, tau)``: one
        recursive-least-squares step on the model's Lagrangian parameters from
        a measured sample, with the rows weighted by ``output_weights_``. The
        Lagrangian columns are mapped once, exactly, to a sparse map into the
        evaluator's coefficients, so a step costs two passes over the
        ``p x p`` matrix ``P`` and no Lagrangian design.

        RLS starts from the fitted parameters with ``P`` the covariance of
        their change. ``rls_init="posterior"`` takes it from the Bayesian fit:
        ``P = inflation * beta * Sigma`` (``Sigma`` the posterior covariance,
        ``beta`` the noise precision), so that with ``inflation=1`` and
        ``forgetting_factor=1`` the RLS steps continue the Bayesian fit
        exactly (its posterior mean on the batch and the new samples, at the
        fitted precisions); ``inflation > 1`` lets a changed load (a tool)
        move the parameters faster, and most in the directions the batch
        data determined least. ``P = c * I`` (``rls_init=c``) ignores how
        differently the parameters are determined and scaled.

        To follow a load that changes (a tool picked up), let the parameters
        drift: ``drift=q`` adds ``q * P0`` to ``P`` after every step (a
        Kalman filter whose parameters follow a random walk). Exponential
        forgetting (``forgetting_factor < 1``) also adapts, but it divides
        ``P`` by ``lambda`` in every direction at every step, also in those
        that one trajectory never excites: ``P`` grows there without bound
        and the steps become ill-conditioned.

        ``P`` is dense, ``p x p``: models of more than 4,096 parameters are
        refused. At 4 joints (666 parameters) a step takes 0.4-0.8 ms; at
        5 joints (3,953) the evaluator takes 35 s to build and a step 21 ms.

        Measured in the 1 kHz loop of ``closed_loop`` (PUMA 560, Bayesian
        model of 1,000 noisy samples, 2.5 kg tool attached at 3 s; RMS
        tracking error at 5-6 s; the true-model controller: 8.2e-4 rad):
        ``rls_init="posterior"`` with ``drift`` 1e-3 / 1e-2 / 0.02-0.1:
        1.9e-3 / 9.2e-4 / 8.0e-4 to 8.4e-4 rad; without drift or forgetting:
        6.0e-3 (the samples without the tool hold the parameters back);
        forgetting 0.999 / 0.998 / 0.997 instead of drift: 1.5e-3 / 2.1e-3 /
        1.5e-2, and the last two changed by a factor 2-20 with rounding (two
        algebraically equal updates of ``P`` gave 9.1e-4 / 8.1e-4).
        ``rls_init=c`` (``P = c I``) with ``c`` from 0.01 to 100: 1.0e-2 to
        2.9e-1 rad.

        Parameters
        ----------
        forgetting_factor : float, default=1.0
            RLS's ``lambda`` in (0, 1]; below 1 old samples fade (see above:
            ``drift`` tracks a changing load more reliably).
        rls_init : float or {"auto", "posterior"}, default="auto"
            ``P`` at the start: ``"posterior"`` (a model fitted with
            ``estimation="bayesian"``) as above; a float ``c``:
            ``P = c * I`` (in Fourier coordinates, with torques scaled by
            ``output_weights_``); ``"auto"``: ``"posterior"`` where the
            model has a posterior, else ``1.0``.
        inflation : float, default=100.0
            Factor on the posterior covariance (``rls_init="posterior"``).
        drift : float, default=0.0
            ``P += drift * P0`` after every step (``P0``: ``P`` at the
            start): the parameters' random walk per step. 0.02-0.1 at 1 kHz
            for a tool (see above); 0 for a load that does not change.

        Returns
        -------
        evaluator : RLSTorqueEvaluator
            ``evaluator(q, qd, qdd)``, ``evaluator.rls_step(q, qd, qdd, tau)``.
        """
        check_is_fitted(self)
        if self.structure != "lagrangian":
            raise ValueError(
                "adaptive_predictor needs structure='lagrangian' (its RLS runs on "
                f"its {self.n_params_} shared parameters); the paper structure's "
                "evaluator adapts by fast_predictor().nlms_step."
            )
        p = self.n_params_
        if p > RLS_AUTO_MAX:
            raise ValueError(
                f"adaptive_predictor keeps RLS's {p} x {p} matrix P "
                f"({p * p * 8 / 1e9:.1f} GB) and passes over it at every step; it "
                f"supports at most {RLS_AUTO_MAX} parameters (a Lagrangian model "
                "of up to 5 joints). Adapt this model by NLMS on the folded "
                "evaluator, fast_predictor(form='paper').nlms_step, or refit it."
            )
        if not 0.0 < forgetting_factor <= 1.0:
            raise ValueError(
                f"forgetting_factor must be in (0, 1]; got {forgetting_factor}."
            )
        if isinstance(rls_init, str):
            if rls_init not in ("auto", "posterior"):
                raise ValueError(
                    f"rls_init must be a positive float, 'auto' or 'posterior'; "
                    f"got {rls_init!r}."
                )
            has = bool(getattr(self, "_posterior", None))
            if rls_init == "posterior" and not has:
                self._require_posterior()  # the error that says why
            rls_init = self._posterior_covariance(inflation) if has else 1.0
        elif not rls_init > 0:
            raise ValueError(f"rls_init must be > 0; got {rls_init}.")
        if not drift >= 0:
            raise ValueError(f"drift must be >= 0; got {drift}.")
        from .evaluators._rls import build_rls_evaluator

        return build_rls_evaluator(
            self, forgetting_factor=forgetting_factor, rls_init=rls_init, drift=drift
        )

    def _posterior_covariance(self, inflation):
        """``inflation * beta * Sigma`` over every parameter (Fourier
        coordinates); pruned parameters (never excited) get the smallest
        variance of the others, so that RLS can still move them."""
        if not inflation > 0:
            raise ValueError(f"inflation must be > 0; got {inflation}.")
        (post,) = self._posterior
        p = self.n_params_
        P = np.zeros((p, p), order="F")
        act = post.active
        if act.size:
            P[np.ix_(act, act)] = post.covariance() * (inflation * post.noise_precision)
        d = np.diag(P)
        floor = d[act].min() if act.size else 1.0
        missing = np.setdiff1d(np.arange(p), act)
        P[missing, missing] = floor
        return P

    def inertia_matrix(self, q) -> np.ndarray:
        """Learned joint-space inertia matrix ``M(q)``.

        (No ``return_std``: the ``n x n`` entries are correlated, and a
        standard deviation per entry would not describe that; the torque
        standard deviations of :meth:`predict` carry the uncertainty.)

        Parameters
        ----------
        q : array-like of shape (m, n_joints)

        Returns
        -------
        M : ndarray of shape (m, n_joints, n_joints)
            Symmetric by construction in the Lagrangian structure.
        """
        q = self._check_q(q)
        self._require("inertia")
        if self.structure == "lagrangian":
            return inertia_from_params(
                q,
                self.coef_,
                self.layout_,
                basis=self.basis,
                gamma=self.gamma_,
                center=self.center_,
            )
        n = self.n_joints_
        B4 = tensor_basis(
            q[:, 1:],
            degree=4,
            gamma=self.gamma_[1:],
            center=self.center_[1:],
            basis=self.basis,
        )
        G = self.coef_[:, self.features_.term_slices_["inertia"]].reshape(n, n, -1)
        return np.einsum("ijk,mk->mij", G, B4)

    def gravity(self, q, return_std=False):
        """Learned gravity torques ``h(q)``.

        Parameters
        ----------
        q : array-like of shape (m, n_joints)
        return_std : bool, default=False
            Also return the posterior standard deviation of each torque (the
            parameter uncertainty; no sensor noise). Bayesian mode only.

        Returns
        -------
        h : ndarray of shape (m, n_joints)
            Learned gravity torques ``h(q)`` [N m].
        h_std : ndarray of shape (m, n_joints)
            Only if ``return_std``.
        """
        q = self._check_q(q)
        self._require("gravity")
        return self._component(q, np.zeros_like(q), ("gravity",), return_std)

    def coriolis(self, q, qd, return_std=False):
        """Learned centripetal and Coriolis torques ``C(q, qd) qd``.

        Parameters
        ----------
        q, qd : array-like of shape (m, n_joints)
        return_std : bool, default=False
            Also return the posterior standard deviation (Bayesian mode).

        Returns
        -------
        c : ndarray of shape (m, n_joints)
            Learned Coriolis and centrifugal torques ``C(q, qd) qd`` [N m].
        c_std : ndarray of shape (m, n_joints)
            Only if ``return_std``.
        """
        q = self._check_q(q)
        qd = self._check_q(qd, "qd")
        self._require("coriolis")
        return self._component(q, qd, ("coriolis",), return_std)

    def friction_torque(self, qd, return_std=False):
        """Learned friction torques at velocities ``qd``.

        Parameters
        ----------
        qd : array-like of shape (m, n_joints)
        return_std : bool, default=False
            Also return the posterior standard deviation (Bayesian mode).

        Returns
        -------
        f : ndarray of shape (m, n_joints)
            Learned friction torques [N m].
        f_std : ndarray of shape (m, n_joints)
            Only if ``return_std``.
        """
        qd = self._check_q(qd, "qd")
        terms = tuple(t for t in ("viscous", "coulomb") if t in self.terms_)
        if not terms:
            raise ValueError("the model was fitted with friction=False.")
        return self._component(np.zeros_like(qd), qd, terms, return_std)

    def _component(self, q, qd, terms, return_std=False):
        value = self._component_rows(q, qd, terms, self.basis)
        if not return_std:
            return value
        posterior = self._require_posterior()
        rows = self._component_rows(q, qd, terms, "fourier", design=True)
        if self.structure == "lagrangian":
            var = posterior[0].parameter_variance(rows).reshape(-1, self.n_joints_)
        else:
            var = np.column_stack([p.parameter_variance(rows) for p in posterior])
        return value, np.sqrt(var)

    def _component_rows(self, q, qd, terms, basis, design=False):
        """The part ``terms`` of the model at ``(q, qd, qdd = 0)``: its design
        rows (``design=True``) or its torques."""
        z = np.zeros_like(q)
        if self.structure == "lagrangian":
            Y = self._lagrangian(q, qd, z, terms, basis=basis)
            return Y.reshape(-1, self.n_params_) if design else Y @ self.coef_
        f = self._paper_features(basis)
        B = f._transform(np.hstack([q, qd, z]))
        keep = np.zeros(B.shape[1], dtype=bool)
        for t in terms:
            keep[f.term_slices_[t]] = True
        B[:, ~keep] = 0.0
        return B if design else B @ self.coef_.T

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        return tags
