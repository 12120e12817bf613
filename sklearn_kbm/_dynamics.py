"""KBMInverseDynamics: the paper's structure and the Lagrangian structure."""

from __future__ import annotations

import warnings
from numbers import Integral, Real

import numpy as np
from sklearn.utils._param_validation import Interval, StrOptions

from ._base import KBMRegressorBase
from ._basis import check_center, check_gamma
from ._components import DynamicsComponentsMixin
from ._control_rate import ControlRateMixin
from ._features import _CENTER, _GAMMA
from ._forward_dynamics import ForwardDynamicsMixin
from ._friction import check_transmission, friction_terms
from ._joint_arrays import check_terms, split_joint_columns
from ._legacy import upgrade_dynamics_state
from ._physical import PositiveInertiaMixin
from ._structures import DYNAMICS_STRUCTURES, LagrangianStructure, PaperStructure

__all__ = ["KBMInverseDynamics"]

_RIGID = ("inertia", "coriolis", "gravity")


class KBMInverseDynamics(
    PositiveInertiaMixin,
    ForwardDynamicsMixin,
    DynamicsComponentsMixin,
    ControlRateMixin,
    KBMRegressorBase,
):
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
    coulomb_velocity : float, default=0.0
        Velocity scale ``v`` (rad/s) of a smooth Coulomb term: the levels
        switch as ``(1 +- tanh(qd_i / v)) / 2`` instead of at the sign of
        ``qd_i`` (measured velocities are noisy and their sign flips near
        zero); their mean is then a constant torque offset per joint. 0: the
        sign. Used where ``friction`` includes Coulomb friction.
    stribeck_velocity : float or None, default=None
        Velocity scale ``v_s`` (rad/s) of a Stribeck term: with Coulomb
        friction, two more levels per joint (per motor with a
        ``transmission``), ``d+- s+-(qd_i) exp(-(qd_i / v_s)^2)``: the excess
        of the friction near standstill over its Coulomb level (break-away
        friction), fading with speed. Linear in ``d+-``, so every mode fits
        it. None: no Stribeck term.
    transmission : array-like of shape (n_joints,) or (n_joints, n_joints), default=None
        The motors' transmission ``R`` (``q_motor = R q``; reduction ratios
        alone for a diagonal one), for friction that acts at the motors: the
        friction terms become functions of the motor velocities ``u = R qd``
        and reach the joints through ``R^T``, ``tau_f = R^T f(u)`` with a
        viscous coefficient and two Coulomb levels per motor. On an arm whose
        wrist motors each turn two joints (a coupled wrist), a motor's
        friction then brakes both joints with the sign of its own velocity,
        which joint-side friction cannot represent. Needs ``friction``. The
        rotors' inertia ``R^T J R`` is a constant part of ``M``, which the
        model learns anyway. Diagonal, it spans the same model as None.
    serial_chain_columns : bool, default=False
        With ``structure="lagrangian"``: use what every serial chain of
        revolute joints has, that ``M_ab`` (``a <= b``) holds at most the
        first harmonic of each joint ``a+1 .. b`` (the second only of the
        joints beyond ``b``). The model keeps those columns alone: 410 of
        666 parameters at 4 joints, 9,947 of 23,189 at 6, 49,374 of 134,022
        at 7; the others are zero in ``coef_``. Exact for every serial arm
        (user guide, "The serial chain"), with fewer samples to fit and less
        variance under noise; not for closed chains. Needs
        ``basis="fourier"``.
    gamma : float or array-like of shape (n_joints,), default=0.5
        KBM weight ``0 < |gamma| < 1``. ``gamma = cos(a)`` makes joint angles
        within ``center +- a`` the best-conditioned part of the basis, which
        helps noise-free least squares on a restricted range. On noisy data it
        does not: ridge extrapolates best in the Fourier basis and worse the
        larger gamma; the Bayesian and sparse modes do not depend on gamma
        (user guide, "Choosing gamma", with the measurements).
    center : float or array-like of shape (n_joints,), default=0.0
        Centre (radians) of each joint's basis: the Bézier basis is best
        conditioned around it, the Fourier basis is a function of
        ``q - center``.
    basis : {"bezier", "fourier"}, default="bezier"
        The per-joint functions the coefficients ``coef_`` refer to: rational
        Bézier, or ``1, cos, sin, cos 2, sin 2`` (the same span, so the same
        model; the ridge penalty and the NLMS steps are the only things that
        see the difference).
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
    output_weights : "auto", "noise", None or array-like of shape (n_joints,), default="auto"
        Lagrangian structure only: torque row ``i`` is weighted by
        ``output_weights[i]`` in the shared least-squares problem (one noise
        precision ``alpha_`` covers the weighted rows, so joint ``i``'s noise
        is ``1 / (output_weights_[i] sqrt(alpha_))``). ``"auto"``
        uses ``1 / (max - min)`` of each training torque, the inverse of its
        noise scale under the paper's noise model, so that the noise of a large
        joint does not swamp a small one. ``"noise"`` (Bayesian mode, ``fit``):
        starts from ``"auto"`` and refits with the weights of the noise the
        evidence finds on each joint, until they settle (user guide,
        :ref:`noise-per-joint`): for measured torques, whose sensors differ
        per joint. In the paper structure each joint has
        its own parameters (and noise precision) and weighting changes nothing.
    solver : {"auto", "lstsq", "normal"}, default="auto"
        Batch solver of the ridge mode: one LAPACK least squares of the whole
        design matrix, or normal equations accumulated over chunks of samples
        (memory independent of the sample count; squares the condition
        number, which an orthonormal basis over the samples undoes for plain
        least squares). ``"auto"`` uses ``"lstsq"`` while the design matrix
        fits in 2 GiB. The Bayesian and sparse modes always work from normal
        equations.
    learning_rate : float, default=0.5
        NLMS step ``mu`` in ``w += mu * e * phi / (epsilon + |phi|^2)``,
        ``0 < mu < 2``, for :meth:`partial_fit`; taken in Fourier coordinates
        (whatever ``basis``), one step per torque row. 1 fits each sample
        exactly; smaller values average noise out.
    epsilon : float, default=1e-8
        Regulariser of the NLMS normalisation.
    incremental : {"auto", "nlms", "rls"}, default="auto"
        Rule of :meth:`partial_fit`. ``"auto"``: RLS up to 4096 parameters
        (its ``p x p`` matrix then takes at most 128 MiB; a stream converges
        as a batch fit does), NLMS beyond.
    forgetting_factor : float, default=1.0
        RLS forgetting factor ``lambda`` in (0, 1].
    rls_init : float or "auto", default="auto"
        RLS starts from ``P = rls_init * I`` (ridge with ``alpha = 1 /
        rls_init`` around the current coefficients); ``"auto"`` scales it to
        the data of the first batch so that a stream from scratch converges
        to the least-squares fit.
    n_joints : int or None, default=None
        Fix the joint count (X must have ``3 * n_joints`` columns).
    positive_inertia : {"auto", "enforce", "check", "off"}, default="auto"
        What a batch fit does about the positive definiteness of the learned
        inertia matrix ``M(q)`` on the whole torus of joint angles (user guide,
        :ref:`positive-inertia`). ``"enforce"``: where a search (random angles
        and minimisers of the smallest eigenvalue) finds ``M`` not positive
        definite, the coefficients move to the nearest ones whose ``M`` is
        (linear constraints ``u^T M(q) u > 0`` added until none is violated;
        in the Bayesian mode the constrained maximum a posteriori). A model
        that already is, such as an exact noise-free fit, is not changed.
        ``"check"``: only the search, with a warning where it fails.
        ``"off"``: neither. ``"auto"``: ``"enforce"`` in the Bayesian mode
        (the mode for noisy torques) up to 5 joints and ``"check"`` from 6
        (where the projection did not converge in its rounds), ``"off"`` in the
        ridge and sparse modes, whose results then stay those of their closed
        forms.
        :meth:`certify_inertia` proves the result.

    serial_chain : bool or "deprecated", default="deprecated"
        The former name of ``serial_chain_columns`` (a FutureWarning where
        given; removed in 0.4).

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
    transmission_ : ndarray of shape (n_joints, n_joints) or None
        ``R`` as a matrix (friction at the motors), or None.
    stribeck_velocity_ : float or None
        The Stribeck velocity scale used (None: no Stribeck term).
    noise_std_ : ndarray of shape (n_joints,)
        Bayesian mode: the learned noise standard deviation of each torque,
        in its units (the noise part of ``predict(X, return_std=True)``).
    n_noise_rounds_ : int
        ``output_weights="noise"``: refits after the first fit.
    features_ : InverseDynamicsFeatures
        Paper structure only.
    layout_ : LagrangianLayout
        Lagrangian structure only.
    inertia_certificate_ : InertiaCertificate or None
        What is known about ``M``'s positive definiteness after the last batch
        fit: ``status`` ``"certified"`` (proved), ``"sampled"`` (no angle
        found where it fails), ``"not positive definite"`` (with the angles);
        ``projected`` says whether the fit moved the model. None where
        ``positive_inertia`` is (or ``"auto"`` makes it) ``"off"``, without an
        inertia term, and after
        :meth:`partial_fit` (whose steps are not constrained; see
        :meth:`enforce_positive_inertia`).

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

    Torque sensors whose noise differs per joint (0.5, 0.5 and 0.01 N m), and
    the noise each joint's torques get from the evidence:

    >>> import numpy as np
    >>> X, y = make_inverse_dynamics(robot, 400, random_state=0)
    >>> noisy = y + np.random.default_rng(0).normal(size=y.shape) * [0.5, 0.5, 0.01]
    >>> model = KBMInverseDynamics(
    ...     structure="lagrangian", estimation="bayesian", output_weights="noise"
    ... ).fit(X, noisy)
    >>> model.noise_std_.round(2)
    array([0.5 , 0.49, 0.01])
    """

    _parameter_constraints: dict = {
        **KBMRegressorBase._parameter_constraints,
        "structure": [StrOptions({"paper", "lagrangian"})],
        "terms": [tuple, list, str],
        "friction": ["boolean", StrOptions({"viscous", "coulomb"})],
        "coulomb_velocity": [Interval(Real, 0, None, closed="left")],
        "stribeck_velocity": [Interval(Real, 0, None, closed="neither"), None],
        "transmission": ["array-like", None],
        "serial_chain_columns": ["boolean"],
        "serial_chain": ["boolean", StrOptions({"deprecated"})],
        "gamma": _GAMMA,
        "center": _CENTER,
        "basis": [StrOptions({"bezier", "fourier"})],
        "output_weights": [StrOptions({"auto", "noise"}), None, "array-like"],
        "n_joints": [Interval(Integral, 1, None, closed="left"), None],
        "positive_inertia": [StrOptions({"auto", "enforce", "check", "off"})],
    }

    def __init__(
        self,
        *,
        structure="paper",
        terms=_RIGID,
        friction=False,
        coulomb_velocity=0.0,
        stribeck_velocity=None,
        transmission=None,
        serial_chain_columns=False,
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
        positive_inertia="auto",
        serial_chain="deprecated",
    ):
        self.structure = structure
        self.terms = terms
        self.friction = friction
        self.coulomb_velocity = coulomb_velocity
        self.stribeck_velocity = stribeck_velocity
        self.transmission = transmission
        self.serial_chain_columns = serial_chain_columns
        self.serial_chain = serial_chain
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
        self.positive_inertia = positive_inertia
        self.estimation = estimation
        self.prior_groups = prior_groups
        self.max_iter = max_iter
        self.tol = tol
        self.max_terms = max_terms
        self.criterion = criterion

    def __setstate__(self, state):
        super().__setstate__(upgrade_dynamics_state(state))

    # ------------------------------------------------------------- hooks
    def _weights_from_noise(self):
        # one noise precision covers the rows of every joint only where the
        # joints share their parameters (the Lagrangian structure)
        return isinstance(self.output_weights, str) and (
            self.output_weights == "noise"
            and DYNAMICS_STRUCTURES[self.structure].shared_parameters
        )

    def _check_fit(self, mode, *, whole):
        super()._check_fit(mode, whole=whole)
        if self._weights_from_noise() and not mode.posterior:
            raise ValueError(
                f"output_weights='noise' weights the torques by the noise the "
                f"evidence finds on each joint and needs estimation='bayesian'; "
                f"got estimation={self.estimation!r} (use output_weights='auto' "
                f"or an array of weights)."
            )

    def _store_batch(self, W, info, m):
        super()._store_batch(W, info, m)
        if self._posterior:  # the noise precision of a Bayesian fit
            self.noise_std_ = 1.0 / (self.output_weights_ * np.sqrt(self.alpha_))
        return self

    def _serial_chain_columns(self):
        """``serial_chain_columns``, or the deprecated ``serial_chain`` where
        given (with a FutureWarning)."""
        if self.serial_chain == "deprecated":
            return bool(self.serial_chain_columns)
        warnings.warn(
            "serial_chain is renamed serial_chain_columns (it selects the "
            "columns a serial chain's inertia matrix can have; the model of a "
            "serial chain itself is KBMChainDynamics); serial_chain will be "
            "removed in 0.4.",
            FutureWarning,
            stacklevel=4,
        )
        return bool(self.serial_chain)

    def _check_columns(self, X, *, reset):
        split_joint_columns(X, self.n_joints if reset else self.n_joints_)

    def _setup(self, X, Y, *, y_range):
        n = X.shape[1] // 3
        self.terms_ = check_terms(self.terms, _RIGID) + friction_terms(
            self.friction,
            stribeck_velocity=self.stribeck_velocity,
            transmission=self.transmission,
            allowed="friction=True or 'coulomb'",
        )
        s = self.stribeck_velocity
        self.stribeck_velocity_ = None if s is None else float(s)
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
        self.coulomb_velocity_ = float(self.coulomb_velocity)
        self.transmission_ = check_transmission(self.transmission, n)
        cls = DYNAMICS_STRUCTURES[self.structure]
        chain_columns = self._serial_chain_columns()
        if chain_columns and (not cls.serial_chain_columns or self.basis != "fourier"):
            raise ValueError(
                "serial_chain_columns keeps the Fourier columns of a serial chain's "
                "inertia matrix and needs structure='lagrangian' and "
                f"basis='fourier'; got structure={self.structure!r}, "
                f"basis={self.basis!r}."
            )
        self.gamma_ = check_gamma(self.gamma, n)
        self.center_ = check_center(self.center, n)
        for key in ("features_", "layout_"):  # left from a fit in another structure
            self.__dict__.pop(key, None)
        fitted = cls.setup(
            X,
            Y,
            n_joints=n,
            terms=self.terms_,
            gamma=self.gamma_,
            center=self.center_,
            basis=self.basis,
            output_weights=self.output_weights,
            y_range=y_range,
            coulomb_velocity=self.coulomb_velocity_,
            transmission=self.transmission_,
            stribeck_velocity=self.stribeck_velocity_,
            serial_chain=chain_columns,
        )
        for key, value in fitted.items():
            setattr(self, key, value)
        self.n_params_ = self._structure.n_params

    @property
    def _structure(self) -> PaperStructure | LagrangianStructure:
        return DYNAMICS_STRUCTURES[self.structure].from_model(self)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = False
        return tags
