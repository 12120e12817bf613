"""The paper's inverse dynamics: each torque its own linear model of
``B_(M,C,h)``, one row per sample and one column of ``W`` per joint."""

from __future__ import annotations

import numpy as np
from sklearn.base import clone

from .._basis import tensor_basis
from .._columns import ColumnLayout
from .._features import InverseDynamicsFeatures
from .base import _DynamicsStructure, in_chunks

__all__ = ["PaperStructure"]


class PaperStructure(_DynamicsStructure):
    """The paper's structure: torque ``i`` is ``G_i B_(M,C,h)``.

    Parameters
    ----------
    features : InverseDynamicsFeatures
        The fitted feature map (``B_(M,C,h)`` with the model's terms).
    n_joints : int
    terms : tuple of str
    gamma, center : ndarray of shape (n_joints,)
    """

    def __init__(self, features, *, n_joints, terms, gamma, center):
        super().__init__(
            n_joints=n_joints,
            terms=terms,
            basis=features.basis,
            gamma=gamma,
            center=center,
        )
        self.features = features
        self.coulomb_velocity = features.coulomb_velocity
        self.transmission = getattr(features, "transmission_", None)
        self.stribeck_velocity = getattr(features, "stribeck_velocity", None)
        self.n_params = features.n_output_features_
        self.n_columns = n_joints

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
        (each torque has its own parameters: row weights change nothing)."""
        features = InverseDynamicsFeatures(
            terms=terms,
            gamma=gamma,
            center=center,
            basis=basis,
            coulomb_velocity=coulomb_velocity,
            transmission=transmission,
            stribeck_velocity=stribeck_velocity,
        ).fit(X)
        return {"features_": features, "output_weights_": np.ones(n_joints)}

    @classmethod
    def from_model(cls, model):
        """The structure of a fitted :class:`KBMInverseDynamics`."""
        return cls(
            model.features_,
            n_joints=model.n_joints_,
            terms=model.terms_,
            gamma=model.gamma_,
            center=model.center_,
        )

    @property
    def column_layout(self) -> ColumnLayout:
        return self.features.column_layout_

    def _features_in(self, basis):
        """The fitted features, or their twin in another basis."""
        if basis == self.basis:
            return self.features
        return (
            clone(self.features)
            .set_params(basis=basis)
            .fit(np.zeros((1, 3 * self.n_joints)))
        )

    def design(self, X, basis=None):
        """``(m, n_params)`` design rows in ``basis`` (default: the model's)."""
        return self._features_in(self.basis if basis is None else basis)._transform(X)

    def predict(self, X, coef):
        """Torques ``(m, n_joints)`` of validated ``X``, in bounded memory."""
        return in_chunks(
            lambda x: self.features._transform(x) @ coef.T, X, 8 * self.n_params
        )

    def component_rows(self, q, qd, terms, basis, coef):
        """Design rows of the part ``terms`` at ``(q, qd, 0)`` (``coef=None``),
        or its torques."""
        f = self._features_in(basis)
        B = f._transform(np.hstack([q, qd, np.zeros_like(q)]))
        keep = np.zeros(B.shape[1], dtype=bool)
        for t in terms:
            keep[f.term_slices_[t]] = True
        B[:, ~keep] = 0.0
        return B if coef is None else B @ coef.T

    def component_variance(self, posterior, rows):
        """``(m, n_joints)`` parameter variance of component rows."""
        return np.column_stack([p.parameter_variance(rows) for p in posterior])

    def inertia_matrix(self, q, coef):
        """``M(q)`` of shape ``(m, n, n)`` from the inertia coefficients."""
        n = self.n_joints
        B4 = tensor_basis(
            q[:, 1:],
            degree=4,
            gamma=self.gamma[1:],
            center=self.center[1:],
            basis=self.basis,
        )
        G = coef[:, self.features.term_slices_["inertia"]].reshape(n, n, -1)
        return np.einsum("ijk,mk->mij", G, B4)

    def potential(self, q, coef):
        """The paper's structure has no potential: refused."""
        raise ValueError(
            "potential_energy needs structure='lagrangian': the paper's structure "
            "learns the gravity torques, not a potential."
        )

    def paper_coefficients(self, coef):
        """``(n_joints, p)`` Fourier coefficients of ``B_(M,C,h)``."""
        return self.to_fourier(coef.T).T

    def default_evaluator(self, form):
        """Which evaluator ``fast_predictor(form)`` builds: ``"paper"`` for
        ``"auto"`` (the Lagrangian evaluator refuses this structure)."""
        return "paper" if form == "auto" else form
