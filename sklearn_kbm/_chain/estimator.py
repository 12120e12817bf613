"""KBMChainDynamics: the factored Kinematic Bézier Map of a serial arm."""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin, _fit_context
from sklearn.utils import check_random_state
from sklearn.utils._param_validation import Interval
from sklearn.utils.validation import check_is_fitted, validate_data
from threadpoolctl import threadpool_limits

from .._friction import (
    check_transmission,
    coulomb_columns,
    friction_terms,
    stribeck_factor,
)
from .._joint_arrays import range_weights
from .._warnings import warn_user
from .adapt import ChainAdaptMixin
from .components import ChainComponentsMixin
from .export import ChainExportMixin
from .fit import ChainProblem, free_geometry
from .physical import ChainPhysicalMixin
from .search import ChainSearchMixin

__all__ = ["KBMChainDynamics"]


class KBMChainDynamics(
    ChainSearchMixin,
    ChainAdaptMixin,
    ChainExportMixin,
    ChainPhysicalMixin,
    ChainComponentsMixin,
    RegressorMixin,
    BaseEstimator,
):
    """Inverse dynamics of a serial revolute arm as a product of joint factors.

    :class:`KBMInverseDynamics` with ``structure="lagrangian"`` multiplies the
    chain's per-joint maps out into a tensor-product basis and learns its
    coefficients linearly: ``3^(b-a) 5^(n-1-b)`` of them per inertia entry
    ``M_ab``, 49,374 at seven joints. This estimator keeps the product: each
    joint's factor is a rotation about its own axis, a map affine in
    ``(cos q_k, sin q_k)`` (the degree-2 rational Bézier map of one joint),
    placed by four numbers (modified Denavit-Hartenberg ``alpha, a, theta,
    d``), and each link carries ten inertial parameters. Seven joints have
    24 searched geometric parameters (the last joint's offset and shift are
    its link's frame, which the inertial parameters absorb) and 70 inertial
    ones instead of 49,374. The torques
    are linear in the inertial parameters (and the joint terms: armature,
    friction), so those come from a least-squares solve and only the
    geometry is searched, by variable projection and Levenberg-Marquardt
    with exact (complex-step) derivatives.

    The geometry's search is not convex. Each start draws twists and angle
    offsets at right angles, improves them joint by joint on that lattice,
    then runs Levenberg-Marquardt on every parameter, on ``n_screen`` rows;
    the lowest cost is refined on all rows. On noise-free data the search
    stops at the first start that fits to rounding; on noisy data once
    three starts agree. It is rigid-body identification without a robot
    model (a URDF): exact to rounding on a serial revolute arm once a start
    reaches the right basin (the user guide gives how often one does).

    Parameters
    ----------
    n_starts : int, default=20
        Most random geometries tried on the screening rows. The search ends
        earlier once a start fits to rounding (noise-free data) or three
        starts agree on the lowest cost.
    n_screen : int, default=150
        Rows (samples, drawn at random) the starts are run on; all rows when
        there are fewer.
    max_iter : int, default=100
        Levenberg-Marquardt iterations per start and for the refinement.
    armature : bool, default=True
        A rotor inertia per joint (a term ``J_k qdd_k``).
    friction : bool, default=False
        Viscous friction and a Coulomb level per direction of motion per
        joint.
    coulomb_velocity : float, default=0.0
        With ``friction``: 0 switches the Coulomb levels with ``sign(qd)``; a
        positive value ``v`` blends them with ``tanh(qd / v)`` (rad/s).
    stribeck_velocity : float or None, default=None
        With ``friction``: two more levels per joint (or motor), the Coulomb
        switches times ``exp(-(qd / v_s)^2)``: break-away friction near
        standstill that fades with speed (rad/s). None: no Stribeck term.
    transmission : array-like of shape (n_joints,) or (n_joints, n_joints), default=None
        The motors' transmission ``R`` (``q_motor = R q``). Given, armature
        and friction act at the motors, on ``R qd`` and ``R qdd``, and reach
        the joints through ``R^T`` (a coupled wrist's motor acts on both its
        joints), as in :class:`~sklearn_kbm.KBMInverseDynamics`.
    gravity_magnitude : float, default=9.81
        Gravity's magnitude (m/s^2); its direction is learned.
    length_scale : float, default=0.05
        Typical link length (m) of the random starts (short links start
        near a chain whose axes meet, and reach the right basin more often
        than long ones: 4 of 40 starts at 0.05 m against 1 of 40 at 0.5 m
        on the 7-joint Panda).
    rcond : float, default=1e-10
        Relative singular-value cut of the inertial solve (a serial arm's
        unidentifiable parameter combinations).
    n_jobs : int or None, default=None
        Starts run at once (joblib); None is one unless in a
        ``joblib.parallel_backend`` context, -1 all processors.
    physical : bool, default=True
        Return physically consistent linear parameters: every link a rigid
        body (mass > 0, pseudo-inertia positive definite), armature, viscous
        friction and the Coulomb level ``(c+ - c-) / 2`` nonnegative; among
        the parameters that fit best under these constraints, the one
        closest to a reference body per link (user guide, "Physically
        consistent parameters"). Then ``inertia_matrix`` is positive
        definite at every ``q``. False: the minimum-norm least-squares
        solution, which fits at least as well and need not be a body.
    snap_geometry : bool, default=False
        Put the learned twists, joint offsets and gravity's tilt on right
        angles and short link lengths on zero, where the data cannot tell
        the change (a model selection by the Bayesian information
        criterion; user guide, "Snapping the geometry"). Arms are built
        so; the snapped parameters no longer carry noise into the inertial
        ones (the 7-joint Panda at 5 % noise on +-90 degrees: test nMSE
        4.5e-4 to 3.2e-4 without armature, the identification given the
        URDF 3.1e-4). Axes that are not at right angles stay as learned.
    forgetting : float in (0, 1], default=1.0
        :meth:`partial_fit`'s forgetting factor per sample: 1 weighs every
        sample alike; below 1 a sample's weight halves after
        ``log(0.5) / log(forgetting)`` later samples (0.999: 693), so that
        the model follows a change (a grasped load).
    rls_inflation : float, default=1.0
        Factor on :meth:`partial_fit`'s covariance after the fit: 1 weighs
        new samples against the training rows as one least squares would;
        a large value (1e4) trusts the fit little and follows a change
        within a few samples (the 2.5 kg tool on the paper's figure-eight:
        test nMSE 2.7e-4 after three passes, against 1.75 at 1).
    random_state : int, RandomState instance or None, default=None
        Seeds the screening rows and the starts.

    Attributes
    ----------
    n_joints_ : int
    geometry_ : ndarray of shape (4 * (n_joints - 1) + 2,)
        Gravity's tilt and azimuth, then ``(alpha, a, theta, d)`` per joint
        ``1 .. n-1``.
    snapped_ : ndarray of bool, shape (4 * (n_joints - 1) + 2,)
        The entries of ``geometry_`` put on a right angle or zero by
        ``snap_geometry`` (all False without it).
    dh_ : ndarray of shape (n_joints - 1, 4)
        The modified Denavit-Hartenberg table of joints ``1 .. n-1``.
    gravity_vector_ : ndarray of shape (3,)
        Gravity in the frame of joint 0 (whose axis is ``z``).
    coef_ : ndarray of shape (10 * n_joints + n_extra,)
        The linear parameters (physically consistent, or minimum-norm with
        ``physical=False``): the links' inertial parameters, then
        armature, viscous, Coulomb (``+``, ``-``) and Stribeck (``+``, ``-``)
        per joint as configured.
    rank_ : int
        Identifiable linear parameter combinations at ``geometry_``.
    link_mass_ : ndarray of shape (n_joints,)
        Each link's mass (kg): positive with ``physical=True``.
    link_com_ : ndarray of shape (n_joints, 3)
        Each link's centre of mass in its frame (m).
    link_inertia_ : ndarray of shape (n_joints, 3, 3)
        Each link's inertia about its centre of mass, in its frame (kg m^2):
        positive definite and satisfying the triangle inequalities with
        ``physical=True``.
    unconstrained_cost_ : float
        The weighted cost of the unconstrained (minimum-norm) solution at
        ``geometry_``, relative to the targets' energy; ``cost_`` minus it is
        what physical consistency costs in fit.
    output_weights_ : ndarray of shape (n_joints,)
        Weight of each joint's torque rows: ``max span / span``.
    transmission_ : ndarray of shape (n_joints, n_joints) or None
        ``R`` as a matrix, or None.
    noise_std_ : ndarray of shape (n_joints,)
        Residual standard deviation of each joint's torque (N m), with the
        fitted parameters' degrees of freedom removed.
    start_costs_ : ndarray of shape (n_starts_run,)
        Each start's cost on the screening rows, relative to the targets'
        energy.
    cost_ : float
        The refined weighted cost on all rows, relative to the targets'
        energy.
    n_iter_ : int
        Refinement iterations.
    rls_basis_ : ndarray of shape (n_params, n_directions)
        The directions of the linear parameters that :meth:`partial_fit`
        adapts: those the fit's rows determine (``n_directions`` is
        ``rank_``).
    rls_covariance_ : ndarray of shape (n_directions, n_directions)
        The recursive least squares' covariance along them (weighted rows,
        unit noise).
    n_updates_ : int
        Samples seen by :meth:`partial_fit` since the fit.

    Examples
    --------
    >>> from sklearn_kbm import KBMChainDynamics
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> robot = load_robot("puma560", n_joints=3)
    >>> X, y = make_inverse_dynamics(robot, 100, random_state=0)
    >>> model = KBMChainDynamics(random_state=0).fit(X, y)
    >>> Xt, yt = make_inverse_dynamics(robot, 200, random_state=1)
    >>> bool(abs(model.predict(Xt) - yt).max() < 1e-8)
    True
    """

    _parameter_constraints: dict = {
        "n_starts": [Interval(Integral, 1, None, closed="left")],
        "n_screen": [Interval(Integral, 1, None, closed="left")],
        "max_iter": [Interval(Integral, 1, None, closed="left")],
        "armature": ["boolean"],
        "friction": ["boolean"],
        "coulomb_velocity": [Interval(Real, 0, None, closed="left")],
        "stribeck_velocity": [Interval(Real, 0, None, closed="neither"), None],
        "transmission": ["array-like", None],
        "gravity_magnitude": [Interval(Real, 0, None, closed="left")],
        "length_scale": [Interval(Real, 0, None, closed="neither")],
        "rcond": [Interval(Real, 0, 1, closed="neither")],
        "n_jobs": [Integral, None],
        "physical": ["boolean"],
        "snap_geometry": ["boolean"],
        "forgetting": [Interval(Real, 0, 1, closed="right")],
        "rls_inflation": [Interval(Real, 0, None, closed="neither")],
        "random_state": ["random_state"],
    }

    def __init__(
        self,
        *,
        n_starts=20,
        n_screen=150,
        max_iter=100,
        armature=True,
        friction=False,
        coulomb_velocity=0.0,
        stribeck_velocity=None,
        transmission=None,
        gravity_magnitude=9.81,
        length_scale=0.05,
        rcond=1e-10,
        n_jobs=None,
        physical=True,
        snap_geometry=False,
        forgetting=1.0,
        rls_inflation=1.0,
        random_state=None,
    ):
        self.n_starts = n_starts
        self.n_screen = n_screen
        self.max_iter = max_iter
        self.armature = armature
        self.friction = friction
        self.coulomb_velocity = coulomb_velocity
        self.stribeck_velocity = stribeck_velocity
        self.transmission = transmission
        self.gravity_magnitude = gravity_magnitude
        self.length_scale = length_scale
        self.rcond = rcond
        self.n_jobs = n_jobs
        self.physical = physical
        self.snap_geometry = snap_geometry
        self.forgetting = forgetting
        self.rls_inflation = rls_inflation
        self.random_state = random_state

    # -- data -----------------------------------------------------------------
    def _split(self, X):
        n = self.n_joints_
        return X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]

    def _extra(self, qd, qdd):
        """The geometry-free columns ``(n_samples, n_joints, n_extra)``: per
        motor ``k`` a term ``u_k`` acting on joint ``i`` with ``R[k, i]``."""
        R = getattr(self, "transmission_", None)
        if R is not None:
            qd, qdd = qd @ R.T, qdd @ R.T
        cols = []
        if self.armature:
            cols.append(qdd)
        if self.friction:
            cols.append(qd)
            switches = coulomb_columns(qd, self.coulomb_velocity)
            cols.extend(switches)
            if self.stribeck_velocity is not None:
                g = stribeck_factor(qd, self.stribeck_velocity)
                cols.extend(s * g for s in switches)
        m, n = qd.shape
        out = np.zeros((m, n, len(cols) * n))
        j = np.arange(n)
        for c, u in enumerate(cols):
            if R is None:
                out[:, j, c * n + j] = u
            else:
                out[:, :, c * n : (c + 1) * n] = R.T[None] * u[:, None, :]
        return out

    def _problem(self, X, Y):
        q, qd, qdd = self._split(X)
        return ChainProblem(
            q,
            qd,
            qdd,
            Y,
            self.output_weights_,
            self._extra(qd, qdd),
            g=self.gravity_magnitude,
            rcond=self.rcond,
        )

    # -- fit ------------------------------------------------------------------
    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y):
        """Search the geometry and solve for the inertial parameters.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``: joint angles (rad), velocities (rad/s) and
            accelerations (rad/s^2).
        y : array-like of shape (n_samples, n_joints) or (n_samples,)
            Joint torques (N m).

        Returns
        -------
        self : KBMChainDynamics
            The fitted estimator.
        """
        X, y = validate_data(
            self, X, y, multi_output=True, y_numeric=True, dtype=np.float64
        )
        self._y_1d = y.ndim == 1
        Y = y.reshape(len(y), -1)
        n = Y.shape[1]
        if X.shape[1] != 3 * n:
            raise ValueError(
                f"X has {X.shape[1]} columns and y {n}; inverse dynamics of "
                f"{n} joints needs 3*n_joints = {3 * n} columns [q, qd, qdd]."
            )
        friction_terms(
            bool(self.friction),
            stribeck_velocity=self.stribeck_velocity,
        )
        if not np.any(Y):
            raise ValueError(
                "y is zero everywhere: the factored chain is learned from "
                "measured joint torques, and an all-zero torque log (an empty "
                "channel?) determines no parameter."
            )
        self.n_joints_ = n
        self.transmission_ = check_transmission(self.transmission, n)
        n_params = (
            int(free_geometry(n).sum())
            + 10 * n
            + self._extra(X[:1, n : 2 * n], X[:1, 2 * n :]).shape[2]
        )
        if len(X) * n < n_params:
            warn_user(
                f"X has {len(X)} samples; the factored chain of {n} joints has "
                f"{n_params} parameters and is determined from "
                f"{-(-n_params // n)} samples ({n} torques each) on."
            )
        self.output_weights_ = range_weights(Y.min(axis=0), Y.max(axis=0))
        rng = check_random_state(self.random_state)
        gen = np.random.default_rng(rng.randint(2**31))
        m = len(X)
        if self.n_screen < m:
            rows = np.sort(gen.choice(m, self.n_screen, replace=False))
        else:
            rows = np.arange(m)
        # the solves are small (a few hundred rows by ~100 columns): BLAS
        # threads cost more than they gain there (10x measured on 2 cores)
        with threadpool_limits(limits=1, user_api="blas"):
            self._search(X, Y, rows, gen)
        return self

    # -- predict --------------------------------------------------------------
    def _torques(self, q, qd, qdd, extra):
        """The rigid chain's torques plus the geometry-free columns' (``extra``
        of :meth:`_extra`)."""
        tau = self._rigid(q, qd, qdd)
        if extra.shape[2]:
            tau = tau + extra @ self.coef_[10 * self.n_joints_ :]
        return tau

    def predict(self, X, return_std=False):
        """Joint torques, and their predictive standard deviations if asked.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``.
        return_std : bool, default=False
            Also return each torque's standard deviation: the joint's noise
            (``noise_std_``) and the parameters' uncertainty, linearised at
            the fit (Laplace).

        Returns
        -------
        y : ndarray of shape (n_samples, n_joints) or (n_samples,)
            Torques (N m).
        y_std : ndarray of the same shape
            Only if ``return_std``.
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        q, qd, qdd = self._split(X)
        extra = self._extra(qd, qdd)
        tau = self._torques(q, qd, qdd, extra)
        if not return_std:
            return tau[:, 0] if self._y_1d else tau
        w = self.output_weights_
        problem = ChainProblem(
            q,
            qd,
            qdd,
            np.zeros_like(tau),
            w,
            extra,
            g=self.gravity_magnitude,
            rcond=self.rcond,
        )
        G = np.concatenate(
            [
                problem.torque_jacobian(
                    self.geometry_, self.coef_[: 10 * self.n_joints_]
                ),
                problem.design(self.geometry_),
            ],
            axis=1,
        )
        var = ((G @ self._cov_root) ** 2).sum(axis=1).reshape(tau.shape) / w**2
        std = np.sqrt(var + self.noise_std_**2)
        if self._y_1d:
            return tau[:, 0], std[:, 0]
        return tau, std

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        return tags
