"""Feature transformers: BezierFeatures (FK) and InverseDynamicsFeatures (B_(M,C,h))."""

from __future__ import annotations

from numbers import Integral, Real

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin, _fit_context
from sklearn.utils._param_validation import Interval, StrOptions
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

__all__ = ["BezierFeatures"]

_GAMMA = [Interval(Real, -1, 1, closed="neither"), "array-like"]
_CENTER = [Interval(Real, None, None, closed="neither"), "array-like"]


class BezierFeatures(TransformerMixin, BaseEstimator):
    r"""Tensor-product rational Bézier (or Fourier) features of joint angles.

    Maps ``(m, n)`` joint angles ``theta`` to the ``(degree + 1) ** n`` KBM basis
    functions ``phi_i(theta) = prod_j phi_{i_j}(theta_j)`` of
    ``kbm-math.md``, sections 1-2. With ``degree=2`` every position and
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
    gamma_ : ndarray of shape (n_features_in_,)
    center_ : ndarray of shape (n_features_in_,)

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
        "degree": [Interval(Integral, 2, 4, closed="both")],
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
        X : array-like of shape (m, n)
            Joint angles in radians.
        y : None
            Ignored.

        Returns
        -------
        self : BezierFeatures
        """
        X = validate_data(self, X, dtype=np.float64)
        n = X.shape[1]
        _check_degree(self.degree)
        self.gamma_ = check_gamma(self.gamma, n)
        self.center_ = check_center(self.center, n)
        p = n_basis_functions(self.degree, n)
        check_n_columns(p, 0, f"BezierFeatures(degree={self.degree}) of {n} joints")
        self.n_output_features_ = p
        return self

    def transform(self, X):
        """Evaluate the tensor-product basis.

        Parameters
        ----------
        X : array-like of shape (m, n)

        Returns
        -------
        Phi : ndarray of shape (m, (degree + 1) ** n)
        """
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        check_n_columns(self.n_output_features_, X.shape[0], "BezierFeatures output")
        return tensor_basis(
            X,
            degree=self.degree,
            gamma=self.gamma_,
            center=self.center_,
            basis=self.basis,
        )

    def get_feature_names_out(self, input_features=None):
        """Names of the basis functions, e.g. ``"B2_0(q0) B2_2(q1)"``.

        Parameters
        ----------
        input_features : array-like of str or None
            Joint names; defaults to ``feature_names_in_`` or ``x0, x1, ...``.

        Returns
        -------
        names : ndarray of str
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
