"""Feature transformers: BezierFeatures (FK) and InverseDynamicsFeatures (B_(M,C,h))."""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context
from sklearn.utils._param_validation import Interval, Options, StrOptions
from sklearn.utils.validation import (
    _check_feature_names_in,
    check_is_fitted,
    validate_data,
)

from ._basis import (
    basis_function_names,
    check_center,
    check_gamma,
    check_n_columns,
    n_basis_functions,
    tensor_basis,
)
from ._columns import ColumnLayout, Segment, paper_segments
from ._friction import (
    check_transmission,
    coulomb_columns,
    motor_velocities,
    stribeck_factor,
)
from ._joint_arrays import check_terms, split_joint_columns

__all__ = ["BezierFeatures", "InverseDynamicsFeatures"]

_GAMMA = [Interval(Real, -1, 1, closed="neither"), "array-like"]
_CENTER = [Interval(Real, None, None, closed="neither"), "array-like"]


class _ColumnLayoutMixin:
    """``column_layout_``, built on first use from the segments of ``fit``."""

    @property
    def column_layout_(self) -> ColumnLayout:
        """The description of the output columns: each column's block, the
        joints its basis functions depend on, their harmonic orders, and the
        exact change between the Bézier and Fourier coefficients."""
        check_is_fitted(self)
        cached = self.__dict__.get("_column_layout")
        if cached is None or cached.segments != self._segments:
            cached = ColumnLayout(self._segments, self._n_joints_of_layout())
            self._column_layout = cached
        return cached


class BezierFeatures(_ColumnLayoutMixin, TransformerMixin, BaseEstimator):
    r"""Tensor-product rational Bézier (or Fourier) features of joint angles.

    Maps ``(m, n)`` joint angles ``theta`` to the ``(degree + 1) ** n`` KBM basis
    functions ``phi_i(theta) = prod_j phi_{i_j}(theta_j)`` of
    the user guide, :ref:`kbm-basis`. With ``degree=2`` every position and
    rotation entry of a serial revolute chain is a linear combination of these
    features (``G B(Theta) = X``, eq. (3) of the paper).

    Parameters
    ----------
    degree : {2, 4}, default=2
        Degree of the rational Bézier basis of each joint. Degree 4 spans the
        squares and products of the trigonometric terms (inertia matrix).
    gamma : float or array-like of shape (n_features,), default=0.5
        KBM weight parameter ``gamma = cos(a)``, ``0 < |gamma| < 1``; the map is
        best conditioned for ``|theta - center| <= a``. Ignored by the Fourier basis.
    center : float or array-like of shape (n_features,), default=0.0
        Angular centre of each joint's well-conditioned range.
    basis : {"bezier", "fourier"}, default="bezier"
        ``"fourier"`` uses ``(1, cos, sin[, cos 2, sin 2])``, which spans exactly
        the same functions (a model fitted in either basis predicts the same).

    Attributes
    ----------
    n_features_in_ : int
        Number of joints ``n``.
    feature_names_in_ : ndarray of str
        Joint names, when ``X`` had string column names.
    n_output_features_ : int
        ``(degree + 1) ** n``.
    gamma_ : ndarray of shape (n_joints,)
    center_ : ndarray of shape (n_joints,)
    column_layout_ : ColumnLayout
        Per-column description: ``column_layout_.joints`` is the bit mask of
        the joints each basis function depends on (in Fourier coordinates),
        ``column_layout_.order`` its harmonic order.

    Notes
    -----
    A feature matrix of more than ``MAX_FEATURES = 5**10`` columns, or of more
    than 16 GiB, is refused with a ValueError before anything is allocated.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm import BezierFeatures
    >>> Q = np.array([[0.1, -0.4], [1.0, 2.0]])
    >>> F = BezierFeatures(degree=2, gamma=0.5).fit_transform(Q)
    >>> F.shape
    (2, 9)
    >>> np.allclose(F.sum(axis=1), 1.0)  # partition of unity
    True
    >>> BezierFeatures(basis="fourier").fit(Q).get_feature_names_out()[:4].tolist()
    ['1', 'cos(x1)', 'sin(x1)', 'cos(x0)']
    """

    _parameter_constraints: dict = {
        "degree": [Options(Integral, {2, 4})],
        "gamma": _GAMMA,
        "center": _CENTER,
        "basis": [StrOptions({"bezier", "fourier"})],
    }

    def __init__(self, *, degree=2, gamma=0.5, center=0.0, basis="bezier"):
        self.degree = degree
        self.gamma = gamma
        self.center = center
        self.basis = basis

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Check the joint count and the parameters against it.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_joints)
            Joint angles in radians.
        y : None
            Ignored.

        Returns
        -------
        self : BezierFeatures
            The fitted transformer.
        """
        X = validate_data(self, X, dtype=np.float64)
        n = X.shape[1]
        _check_degree(self.degree)
        self.gamma_ = check_gamma(self.gamma, n)
        self.center_ = check_center(self.center, n)
        p = n_basis_functions(self.degree, n)
        check_n_columns(p, 0, f"BezierFeatures(degree={self.degree}) of {n} joints")
        self.n_output_features_ = p
        self._segments = [Segment("B", tuple(range(n)), self.degree)]
        return self

    def transform(self, X):
        """Evaluate the tensor-product basis.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_joints)
            Joint angles in radians, the columns of :meth:`fit`.

        Returns
        -------
        Phi : ndarray of shape (n_samples, (degree + 1) ** n_joints)
            The tensor-product basis at each sample.
        """
        check_is_fitted(self)
        return self._transform(validate_data(self, X, dtype=np.float64, reset=False))

    def _transform(self, X):
        """``transform`` of an already validated X (used by the estimators)."""
        check_n_columns(self.n_output_features_, X.shape[0], "BezierFeatures output")
        return tensor_basis(
            X,
            degree=self.degree,
            gamma=self.gamma_,
            center=self.center_,
            basis=self.basis,
        )

    def _n_joints_of_layout(self):
        return self.n_features_in_

    def get_feature_names_out(self, input_features=None):
        """Names of the basis functions, e.g. ``"B2_0(q0) B2_2(q1)"``.

        Parameters
        ----------
        input_features : array-like of str or None
            Joint names; defaults to ``feature_names_in_`` or ``x0, x1, ...``.

        Returns
        -------
        names : ndarray of str
            One name per output column.
        """
        check_is_fitted(self)
        names = _check_feature_names_in(self, input_features)
        return np.asarray(
            basis_function_names(names, degree=self.degree, basis=self.basis),
            dtype=object,
        )

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.transformer_tags.preserves_dtype = ["float64"]
        return tags


def _check_degree(degree):
    if degree not in (2, 4):
        raise ValueError(f"degree must be 2 or 4; got {degree}.")


class InverseDynamicsFeatures(_ColumnLayoutMixin, TransformerMixin, BaseEstimator):
    r"""The paper's coefficient matrix ``B_(M,C,h)(theta, theta_d, theta_dd)``.

    For ``X = [q, qd, qdd]`` with ``n`` joints (paper, Sec. III.B;
    user guide, :ref:`paper-structure`) the columns are, in this order:

    * ``B_M`` (``"inertia"``): the degree-4 tensor basis over joints
      ``2..n`` (1-based; ``M`` does not depend on ``theta_1``) times each
      ``qdd_j``: ``n * 5**(n-1)`` columns;
    * ``B_C`` (``"coriolis"``): the same basis times each of the
      ``n(n+1)/2`` products ``qd_j qd_k``, ``j <= k``;
    * ``B_h`` (``"gravity"``): the degree-2 tensor basis over all joints,
      ``3**n`` columns;
    * optionally ``"viscous"`` (``qd_j``, ``n`` columns) and ``"coulomb"``
      (``[qd_j > 0]`` and ``[qd_j < 0]``, or their smooth versions
      ``(1 +- tanh(qd_j / v)) / 2``; ``2 n`` columns: a Coulomb level for
      each direction) and ``"stribeck"`` (the Coulomb columns times
      ``exp(-(qd_j / v_s)^2)``, ``2 n`` columns): friction, which the paper
      leaves out.

    All three rigid-body terms: ``p = n(n+3)/2 * 5**(n-1) + 3**n`` columns
    (1831 for 4 joints). The torques are ``Q = G B`` with ``G`` of shape
    ``(n, p)``: each joint's torque is one linear model of these features.

    Parameters
    ----------
    terms : tuple of str, default=("inertia", "coriolis", "gravity")
        Any non-empty subset of ``"inertia"``, ``"coriolis"``, ``"gravity"``,
        ``"viscous"``, ``"coulomb"``, ``"stribeck"`` (with
        ``stribeck_velocity``).
    gamma : float or array-like of shape (n_joints,), default=0.5
        KBM weight ``0 < |gamma| < 1`` of each joint's basis (see
        :class:`BezierFeatures`); no effect with ``basis="fourier"``.
    center : float or array-like of shape (n_joints,), default=0.0
        Centre (radians) of each joint's basis: the Bézier basis is best
        conditioned around it, the Fourier basis is a function of
        ``q - center``.
    basis : {"bezier", "fourier"}, default="bezier"
        Per-joint functions: rational Bézier, or ``1, cos, sin, cos 2, sin 2``
        (the same span).
    n_joints : int or None, default=None
        If given, X must have exactly ``3 * n_joints`` columns; otherwise
        ``n`` is inferred (the column count must be a multiple of 3).
    coulomb_velocity : float, default=0.0
        Velocity scale ``v`` (rad/s) of smooth Coulomb columns; 0: the sign
        of the velocity.
    stribeck_velocity : float or None, default=None
        Velocity scale ``v_s`` (rad/s) of the ``"stribeck"`` columns.
    transmission : array-like of shape (n_joints,) or (n_joints, n_joints), default=None
        The motors' transmission ``R`` (``q_motor = R q``; reduction ratios
        alone for a diagonal one). Given, the friction columns are those of
        the motor velocities ``u = R qd`` (``u_k`` and its Coulomb columns
        instead of ``qd_j``'s): friction that acts at the motors.

    Attributes
    ----------
    n_joints_ : int
    n_output_features_ : int
    transmission_ : ndarray of shape (n_joints, n_joints) or None
        ``R`` as a matrix.
    term_slices_ : dict of str to slice
        Columns of each term.
    column_layout_ : ColumnLayout
        Per-column description: ``block`` (``"qdd0"``, ``"qd0*qd1"``, ``"h"``,
        ``"viscous"``, ``"coulomb"``), ``joints`` (bit mask of the joints the
        basis function depends on, Fourier coordinates) and ``order``.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm import InverseDynamicsFeatures
    >>> X = np.random.default_rng(0).normal(size=(3, 12))  # 4 joints
    >>> f = InverseDynamicsFeatures().fit(X)
    >>> f.n_output_features_
    1831
    >>> {k: (s.stop - s.start) for k, s in f.term_slices_.items()}
    {'inertia': 500, 'coriolis': 1250, 'gravity': 81}
    """

    _parameter_constraints: dict = {
        "terms": [tuple, list, str],
        "gamma": _GAMMA,
        "center": _CENTER,
        "basis": [StrOptions({"bezier", "fourier"})],
        "n_joints": [Interval(Integral, 1, None, closed="left"), None],
        "coulomb_velocity": [Interval(Real, 0, None, closed="left")],
        "stribeck_velocity": [Interval(Real, 0, None, closed="neither"), None],
        "transmission": ["array-like", None],
    }

    def __init__(
        self,
        *,
        terms=("inertia", "coriolis", "gravity"),
        gamma=0.5,
        center=0.0,
        basis="bezier",
        n_joints=None,
        coulomb_velocity=0.0,
        stribeck_velocity=None,
        transmission=None,
    ):
        self.terms = terms
        self.gamma = gamma
        self.center = center
        self.basis = basis
        self.n_joints = n_joints
        self.coulomb_velocity = coulomb_velocity
        self.stribeck_velocity = stribeck_velocity
        self.transmission = transmission

    def __setstate__(self, state):
        state.setdefault("coulomb_velocity", 0.0)  # files of 0.1.0
        state.setdefault("transmission", None)
        state.setdefault("stribeck_velocity", None)
        if "n_joints_" in state:
            state.setdefault("transmission_", None)
        super().__setstate__(state)

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y=None):
        """Infer the joint count and lay out the columns.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Columns ``[q, qd, qdd]``.
        y : None
            Ignored.

        Returns
        -------
        self : InverseDynamicsFeatures
            The fitted transformer.
        """
        X = validate_data(self, X, dtype=np.float64)
        q, _, _ = split_joint_columns(X, self.n_joints)
        n = q.shape[1]
        self.n_joints_ = n
        self.terms_ = check_terms(self.terms)
        if "stribeck" in self.terms_ and self.stribeck_velocity is None:
            raise ValueError(
                "the 'stribeck' columns need stribeck_velocity, their velocity "
                "scale v_s (rad/s)."
            )
        self.gamma_ = check_gamma(self.gamma, n)
        self.center_ = check_center(self.center, n)
        self.transmission_ = check_transmission(self.transmission, n)
        K = n_basis_functions(4, n - 1)
        sizes = {
            "inertia": n * K,
            "coriolis": n * (n + 1) // 2 * K,
            "gravity": n_basis_functions(2, n),
            "viscous": n,
            "coulomb": 2 * n,
            "stribeck": 2 * n,
        }
        self.term_slices_ = {}
        col = 0
        for t in self.terms_:
            self.term_slices_[t] = slice(col, col + sizes[t])
            col += sizes[t]
        check_n_columns(col, 0, f"InverseDynamicsFeatures of {n} joints")
        self.n_output_features_ = col
        self._segments = paper_segments(self.terms_, n)
        return self

    def transform(self, X):
        """Build ``B_(M,C,h)`` for each sample.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Columns ``[q, qd, qdd]``: joint angles (radians), velocities and
            accelerations.

        Returns
        -------
        B : ndarray of shape (n_samples, n_params)
            The paper's coefficient matrix of each sample, one row per sample
            (``n_params = n_output_features_`` columns).
        """
        check_is_fitted(self)
        return self._transform(validate_data(self, X, dtype=np.float64, reset=False))

    def _transform(self, X):
        """``transform`` of an already validated X (used by the estimators)."""
        q, qd, qdd = split_joint_columns(X, self.n_joints_)
        m, n = q.shape
        check_n_columns(self.n_output_features_, m, "InverseDynamicsFeatures output")
        out = np.empty((m, self.n_output_features_))
        if "inertia" in self.terms_ or "coriolis" in self.terms_:
            B4 = tensor_basis(
                q[:, 1:],
                degree=4,
                gamma=self.gamma_[1:],
                center=self.center_[1:],
                basis=self.basis,
            )
        for t, s in self.term_slices_.items():
            if t == "inertia":
                out[:, s] = (qdd[:, :, None] * B4[:, None, :]).reshape(m, -1)
            elif t == "coriolis":
                j, k = np.triu_indices(n)
                V = qd[:, j] * qd[:, k]
                out[:, s] = (V[:, :, None] * B4[:, None, :]).reshape(m, -1)
            elif t == "gravity":
                out[:, s] = tensor_basis(
                    q,
                    degree=2,
                    gamma=self.gamma_,
                    center=self.center_,
                    basis=self.basis,
                )
            elif t == "viscous":
                out[:, s] = motor_velocities(qd, self.transmission_)
            else:
                u = motor_velocities(qd, self.transmission_)
                out[:, s] = np.hstack(coulomb_columns(u, self.coulomb_velocity))
                if t == "stribeck":
                    out[:, s] *= np.tile(stribeck_factor(u, self.stribeck_velocity), 2)
        return out

    def _n_joints_of_layout(self):
        return self.n_joints_

    def get_feature_names_out(self, input_features=None):
        """Readable names, e.g. ``"qdd0*B4_1(q1) B4_0(q2)"``, ``"qd0*qd2*..."``
        (friction of motor ``k``: ``"qdm{k}"``, ``"[qdm{k}>0]"``).

        Parameters
        ----------
        input_features : array-like of str or None
            Names of the ``3 n`` input columns; the first ``n`` name the joints.

        Returns
        -------
        names : ndarray of str
            One name per output column.
        """
        check_is_fitted(self)
        n = self.n_joints_
        if input_features is None and not hasattr(self, "feature_names_in_"):
            cols = (
                [f"q{i}" for i in range(n)]
                + [f"qd{i}" for i in range(n)]
                + [f"qdd{i}" for i in range(n)]
            )
        else:
            cols = list(_check_feature_names_in(self, input_features))
        q, qd, qdd = cols[:n], cols[n : 2 * n], cols[2 * n :]
        # friction of the motor velocities u = R qd where a transmission is set
        u = qd if self.transmission_ is None else [f"qdm{k}" for k in range(n)]
        b4 = basis_function_names(q[1:], degree=4, basis=self.basis)
        names = []
        for t in self.terms_:
            if t == "inertia":
                names += [f"{qdd[j]}*{b}" for j in range(n) for b in b4]
            elif t == "coriolis":
                j, k = np.triu_indices(n)
                names += [f"{qd[a]}*{qd[c]}*{b}" for a, c in zip(j, k) for b in b4]
            elif t == "gravity":
                names += basis_function_names(q, degree=2, basis=self.basis)
            elif t == "viscous":
                names += list(u)
            else:
                g = "*g" if t == "stribeck" else ""  # g = exp(-(u / v_s)^2)
                names += [f"[{v}>0]{g}" for v in u] + [f"[{v}<0]{g}" for v in u]
        return np.asarray(names, dtype=object)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.transformer_tags.preserves_dtype = ["float64"]
        return tags
