"""One symmetric ``M(q)`` and one potential ``V(q)`` shared by every torque:
``n`` rows per sample (weighted per joint), one shared column of ``W``."""

from __future__ import annotations

import numpy as np

from .._basis import check_n_columns, tensor_basis
from .._columns import ColumnLayout
from .._joint_arrays import range_weights
from .._lagrangian import LagrangianLayout, inertia_from_params, lagrangian_regressor
from .._paper_map import lagrangian_to_paper
from .base import EVALUATOR_PREDICT_MIN_JOINTS, _DynamicsStructure, in_chunks

__all__ = ["LagrangianStructure"]


class LagrangianStructure(_DynamicsStructure):
    """One inertia matrix and one potential: ``tau = Y(q, qd, qdd) theta``.

    Parameters
    ----------
    layout : LagrangianLayout
        The columns of ``theta``.
    terms : tuple of str
    basis : {"bezier", "fourier"}
    gamma, center : ndarray of shape (n_joints,)
    output_weights : ndarray of shape (n_joints,)
        Weight of each joint's torque rows.
    """

    shared_parameters = True
    serial_chain_columns = True

    def __init__(
        self,
        layout,
        *,
        terms,
        basis,
        gamma,
        center,
        output_weights,
        coulomb_velocity=0.0,
    ):
        self.coulomb_velocity = float(coulomb_velocity)
        self.transmission = layout.transmission
        self.stribeck_velocity = layout.stribeck_velocity
        super().__init__(
            n_joints=layout.n_joints,
            terms=terms,
            basis=basis,
            gamma=gamma,
            center=center,
        )
        self.layout = layout
        self.output_weights = output_weights
        # a serial chain's model keeps the columns of its support: the
        # solve sees those alone, coef_ holds every column (zero off it)
        self.support = layout.support
        self.n_params = layout.n_params if self.support is None else self.support.size
        self.n_columns = 1
        self.rows_per_sample = layout.n_joints
        if layout.n_joints >= EVALUATOR_PREDICT_MIN_JOINTS:
            # the regressor of one sample has 7 x 134,022 entries at 7 joints
            # (30 ms); the evaluator gives its torques in under 1 ms
            self.evaluator_batch_rows = 256

    @classmethod
    def setup(
        cls,
        X,
        Y,
        *,
        n_joints,
        terms,
        gamma,
        center,
        basis,
        output_weights,
        y_range,
        coulomb_velocity=0.0,
        transmission=None,
        stribeck_velocity=None,
        serial_chain=False,
    ):
        """The fitted attributes of this structure, from the first samples
        and the range ``y_range`` (minimum, maximum) of the training torques."""
        friction = tuple(t for t in terms if t in ("viscous", "coulomb", "stribeck"))
        layout = LagrangianLayout(
            n_joints,
            friction=friction,
            transmission=transmission if friction else None,
            stribeck_velocity=stribeck_velocity,
            serial_chain=serial_chain,
        )
        check_n_columns(layout.n_params, 0, f"Lagrangian model of {n_joints} joints")
        weights = cls.row_weights(output_weights, *y_range, n_joints)
        return {"layout_": layout, "output_weights_": weights}

    @staticmethod
    def row_weights(output_weights, y_min, y_max, n):
        """The weight of each joint's torque rows: ``output_weights``, or for
        ``"auto"`` (and the start of ``"noise"``) ``1 / (max - min)`` of each
        torque, scaled so that the largest joint keeps weight 1."""
        w = output_weights
        if w is None:
            return np.ones(n)
        if isinstance(w, str):  # "auto", "noise"
            return range_weights(np.reshape(y_min, (n,)), np.reshape(y_max, (n,)))
        w = np.asarray(w, dtype=float)
        if w.shape != (n,) or np.any(~np.isfinite(w)) or np.any(w <= 0):
            raise ValueError(
                f"output_weights must be 'auto', None or {n} positive finite "
                f"values (one per joint); got {output_weights!r}."
            )
        return w

    @classmethod
    def from_model(cls, model):
        """The structure of a fitted :class:`KBMInverseDynamics`."""
        return cls(
            model.layout_,
            terms=model.terms_,
            basis=model.basis,
            gamma=model.gamma_,
            center=model.center_,
            output_weights=model.output_weights_,
            coulomb_velocity=getattr(model, "coulomb_velocity_", 0.0),
        )

    @property
    def column_layout(self) -> ColumnLayout:
        if self.support is None:
            return self.layout.columns
        return self.layout.columns.subset(self.support)

    def row_scale(self, n_rows):
        """Each joint's rows weighted by ``output_weights``."""
        return np.tile(self.output_weights, n_rows // self.n_joints)

    def solution(self, coef):
        """``coef_`` (``(p,)``) as the one-column solution (of the support's
        columns, for a serial chain)."""
        if self.support is not None:
            coef = coef[self.support]
        return coef[:, None]

    def coefficients(self, W):
        """The one-column solution stored as the vector ``coef_`` (every
        column of the layout: zero off a serial chain's support)."""
        if self.support is None:
            return W[:, 0].copy()
        coef = np.zeros(self.layout.n_params)
        coef[self.support] = W[:, 0]
        return coef

    def _layout_columns(self, columns):
        """Layout columns of the solve's ``columns`` (None: all of them)."""
        if self.support is None:
            return columns
        if columns is None:
            return self.support
        return self.support[np.asarray(columns, dtype=int)]

    def regressor(self, q, qd, qdd, terms, basis=None, columns=None):
        """``(m, n, p)`` Lagrangian regressor of the parts ``terms`` (of the
        sorted ``columns`` of the solve only, where given; a serial chain's
        solve has the columns of its support)."""
        return lagrangian_regressor(
            q,
            qd,
            qdd,
            self.layout,
            basis=self.basis if basis is None else basis,
            gamma=self.gamma,
            center=self.center,
            terms=terms,
            columns=self._layout_columns(columns),
            coulomb_velocity=self.coulomb_velocity,
        )

    def design_columns(self, X, columns, basis=None):
        """Columns ``columns`` (sorted; None: all) of :meth:`design`, computed
        alone."""
        Y = self.regressor(*self.split(X), self.terms, basis=basis, columns=columns)
        return Y.reshape(-1, Y.shape[2])

    def design(self, X, basis=None):
        """``(m n, n_params)`` design rows in ``basis`` (default: the model's)."""
        Y = self.regressor(*self.split(X), self.terms, basis=basis)
        return Y.reshape(-1, self.n_params)

    def target_rows(self, Y):
        """``(m n, 1)``: every torque a row of the shared system."""
        return super().target_rows(Y).reshape(-1, 1)

    def rows_to_outputs(self, V):
        """``(m n, 1)`` row values to ``(m, n_joints)``."""
        return V.reshape(-1, self.n_joints)

    def predict(self, X, coef):
        """Torques ``(m, n_joints)`` of validated ``X``, in bounded memory."""
        n, p = self.n_joints, self.n_params

        coef = self.solution(coef)[:, 0]  # the solve's columns

        def block(x):
            return self.regressor(*self.split(x), self.terms) @ coef

        # the regressor of a sample (n x p) and its basis factors: ~3 n p
        return in_chunks(block, X, 3 * 8 * n * p)

    def component_rows(self, q, qd, terms, basis, coef):
        """Design rows of the part ``terms`` at ``(q, qd, 0)`` (``coef=None``),
        or its torques."""
        Y = self.regressor(q, qd, np.zeros_like(q), terms, basis=basis)
        if coef is None:
            return Y.reshape(-1, self.n_params)
        return Y @ self.solution(coef)[:, 0]

    def component_variance(self, posterior, rows):
        """``(m, n_joints)`` parameter variance of component rows."""
        return posterior[0].parameter_variance(rows).reshape(-1, self.n_joints)

    def inertia_matrix(self, q, coef):
        """``M(q)`` of shape ``(m, n, n)``, symmetric by construction."""
        return inertia_from_params(
            q,
            coef,
            self.layout,
            basis=self.basis,
            gamma=self.gamma,
            center=self.center,
        )

    def potential(self, q, coef):
        """The learned potential ``V(q)`` (up to a constant: its basis has no
        constant function)."""
        start, stop = self.layout.gravity
        Phi = tensor_basis(
            q, degree=2, gamma=self.gamma, center=self.center, basis=self.basis
        )
        return Phi[:, 1:] @ coef[start:stop]

    def fourier_parameters(self, coef):
        """The shared parameters ``theta`` in Fourier coordinates."""
        return self.to_fourier(coef)

    def paper_coefficients(self, coef):
        """``(n_joints, p_paper)`` Fourier coefficients of ``B_(M,C,h)``: the
        Lagrangian torques lie in that span, mapped exactly."""
        return lagrangian_to_paper(
            self.fourier_parameters(coef), self.layout, self.terms
        )

    def default_evaluator(self, form):
        """``"lagrangian"`` from 5 joints (where it is the cheaper), else
        ``"paper"``; ``form`` other than ``"auto"`` as asked."""
        if form == "auto":
            return "lagrangian" if self.n_joints >= 5 else "paper"
        return form
