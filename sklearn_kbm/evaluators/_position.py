"""The control-rate evaluator of a fitted forward-kinematics model."""

from __future__ import annotations

import numpy as np

from ._frequency import FrequencyBasis
from ._snapshot import Snapshot, fitted_structure

__all__ = ["PositionEvaluator"]


class PositionEvaluator(Snapshot):
    """One-sample forward kinematics (and its Jacobian) of a fitted model.

    Built from a fitted :class:`~sklearn_kbm.KBMForwardKinematics` (also by
    its :meth:`~sklearn_kbm.KBMForwardKinematics.fast_predictor`); no input
    validation
    (``q``: a float64 array of ``n_joints`` angles; ``predict_rows``: an array
    of shape ``(m, n_joints)``). A snapshot of the model; not thread-safe
    (calls share buffers: one evaluator per thread, e.g. by
    ``copy.deepcopy``).
    It evaluates the map in the frequency basis ``cos(k . theta)``,
    ``sin(k . theta)`` (``|k_j| <= degree / 2``), to which the coefficients
    are mapped exactly: one ``cos`` and one ``sin`` call per sample and a
    matrix-vector product; the Jacobian is one more product (the derivative
    of each pair is the pair swapped, times ``k``).

    Parameters
    ----------
    model : KBMForwardKinematics
        A fitted model (any basis, degree 2 or 4, any estimation mode); its
        coefficients are mapped exactly.

    Attributes
    ----------
    coef : ndarray of shape (n_outputs, (degree + 1) ** n_joints)
        Fourier coefficients of the map: output ``i`` is ``coef[i]`` times
        the tensor product over the joints of ``[1, cos, sin(, cos 2, sin
        2)](q_j - center_j)`` (joint 0 most significant).
    center : ndarray of shape (n_joints,)
        The angle (radians) that each joint's factors are centred on.
    degree : int
        The degree of each joint's factors (2 or 4), from ``coef``'s width.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm import KBMForwardKinematics
    >>> from sklearn_kbm.evaluators import PositionEvaluator
    >>> Q = np.random.default_rng(0).uniform(-2, 2, size=(30, 2))
    >>> P = np.c_[np.cos(Q[:, 0]) + np.cos(Q.sum(1)), np.sin(Q[:, 0]) + np.sin(Q.sum(1))]
    >>> ev = PositionEvaluator(KBMForwardKinematics().fit(Q, P))
    >>> bool(np.allclose(ev(Q[0]), P[0], atol=1e-12))
    True
    """

    def __init__(self, model):
        structure = fitted_structure(model, type(self).__name__)
        if not hasattr(structure, "degree"):
            raise TypeError(
                f"PositionEvaluator needs a fitted KBMForwardKinematics; got "
                f"{type(model).__name__}."
            )
        W = structure.to_fourier(structure.solution(model.coef_))
        self._build(W.T, center=structure.center)

    def _build(self, coef, *, center):
        self.coef = np.array(coef, dtype=float)
        self.center = np.asarray(center, dtype=float).copy()
        n = self.center.shape[0]
        self.n_joints = n
        width = self.coef.shape[1]
        degrees = [d for d in (2, 4) if (d + 1) ** n == width]
        if not degrees:
            raise ValueError(
                f"coef has {width} columns; {n} joints need 3**{n} = {3**n} "
                f"(degree 2) or 5**{n} = {5**n} (degree 4)."
            )
        self.degree = degrees[0]
        self._basis = FrequencyBasis(self.center, max_freq=self.degree // 2)
        self._W = np.ascontiguousarray(self._basis.from_product(self.coef))
        nb = self._basis.size
        # derivatives: d b / d theta_l = K[:, l] * (each pair (c, s) -> (-s, c))
        self._swap = np.empty(nb)
        self._sign = np.tile([-1.0, 1.0], nb // 2)
        self._WK = np.empty_like(self._W)

    def _init_args(self):
        return dict(coef=self.coef, center=self.center)

    def __call__(self, q):
        """Predicted outputs (e.g. the position) at ``q``.

        Parameters
        ----------
        q : ndarray of shape (n_joints,)
            Float64 joint angles (radians). Not validated.

        Returns
        -------
        y : ndarray of shape (n_outputs,)
            The predicted outputs (e.g. the position, in metres).
        """
        return self._W @ self._basis(q)

    def predict_rows(self, Q):
        """Predicted outputs of the rows of ``Q`` (a small batch).

        Parameters
        ----------
        Q : ndarray of shape (n_samples, n_joints)
            Float64 joint angles (radians), one configuration per row. Not
            validated.

        Returns
        -------
        Y : ndarray of shape (n_samples, n_outputs)
            The predicted outputs of each row (e.g. positions, in metres).
        """
        B, _ = self._basis.rows(Q)
        return B @ self._W.T

    def jacobian(self, q):
        """Jacobian ``d outputs / d q`` of the fitted map at ``q``.

        Parameters
        ----------
        q : ndarray of shape (n_joints,)
            Float64 joint angles (radians). Not validated.

        Returns
        -------
        J : ndarray of shape (n_outputs, n_joints)
            ``J[i, j]`` is the derivative of output ``i`` with respect to
            ``q_j`` (output units per radian, e.g. metres per radian).
        """
        b = self._basis(q)
        sw = self._swap
        np.multiply(
            b.reshape(-1, 2)[:, ::-1], self._sign.reshape(-1, 2), out=sw.reshape(-1, 2)
        )
        np.multiply(self._W, sw, out=self._WK)
        return self._WK @ self._basis.K
