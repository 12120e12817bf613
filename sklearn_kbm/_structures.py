"""One object per model structure: what differs between the KBM models.

(Over 500 lines on purpose: the three structures implement one interface,
which reads best side by side; each class is under 200 lines.)

A KBM model is a linear system ``Phi(X) W = T`` whose rows, column layout and
coefficient shapes depend on its structure:

* :class:`KinematicsStructure` - forward kinematics, ``G B(q) = x``: one row
  per sample, one column of ``W`` per output;
* :class:`PaperStructure` - the paper's inverse dynamics, each torque its own
  linear model of ``B_(M,C,h)``: one row per sample, one column per joint;
* :class:`LagrangianStructure` - one symmetric ``M(q)`` and one potential
  ``V(q)`` shared by every torque: ``n`` rows per sample (weighted per joint),
  one shared column.

The estimators choose the object once (from ``structure``) and delegate to it;
the fit, the estimation modes and the evaluators read the structure's rows and
column layout, never the structure's name. The objects are built on demand
from the fitted attributes (cheap: they hold references), so that a model
file carries only the estimator's own attributes.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import clone

from ._basis import check_n_columns, tensor_basis
from ._columns import ColumnLayout
from ._features import InverseDynamicsFeatures, split_joint_columns
from ._lagrangian import LagrangianLayout, inertia_from_params, lagrangian_regressor
from ._paper_map import lagrangian_to_paper

__all__ = [
    "PREDICT_CHUNK_BYTES",
    "KinematicsStructure",
    "LagrangianStructure",
    "PaperStructure",
    "in_chunks",
]

#: Feature blocks of predict and jacobian are at most this large: memory stays
#: bounded whatever the number of samples (and the allocator reuses it).
PREDICT_CHUNK_BYTES = 16 * 2**20

#: From this many joints the Lagrangian model's ``predict`` uses its evaluator
#: for batches of any size.
EVALUATOR_PREDICT_MIN_JOINTS = 7


def in_chunks(fn, X, row_bytes: int):
    """``fn(X)`` computed on blocks of rows whose features take at most
    ``PREDICT_CHUNK_BYTES`` (``row_bytes`` per sample), stacked."""
    step = max(1, PREDICT_CHUNK_BYTES // max(int(row_bytes), 1))
    if X.shape[0] <= step:
        return fn(X)
    return np.concatenate([fn(X[a : a + step]) for a in range(0, X.shape[0], step)])


class _Structure:
    """The interface every structure gives (documented on each method)."""

    #: design rows that one sample contributes
    rows_per_sample = 1
    #: whether every output shares one parameter vector (one column of ``W``)
    shared_parameters = False
    #: rows per call where ``predict`` of any batch uses the model's evaluator
    #: (None: the design)
    evaluator_batch_rows = None
    #: whether a Bayesian fit too wide for its normal equations runs in sample
    #: space (:mod:`._wide`; the inverse-dynamics structures) or is refused
    wide_bayesian = False

    def excitation_inputs(self, X):
        """The inputs whose ranges :meth:`missing_excitation` reads: ``X``."""
        return X

    def row_scale(self, n_rows):
        """Per-row weights of the design and targets, or None (unweighted)."""
        return None

    def rows_to_outputs(self, V):
        """``(rows, k)`` row values to ``(m, n_outputs)``: one row per sample."""
        return V

    def solution(self, coef):
        """``coef_`` as the ``(n_params, n_columns)`` solution ``W``."""
        return coef.T

    def coefficients(self, W):
        """The solution ``W`` stored as ``coef_``."""
        return np.ascontiguousarray(W.T)

    def to_fourier(self, W):
        """Coefficients ``W`` of the model's basis in Fourier coordinates."""
        return self.column_layout.to_fourier(W, basis=self.basis, gamma=self.gamma)

    def from_fourier(self, W):
        """Fourier coefficients ``W`` in the model's basis."""
        return self.column_layout.from_fourier(W, basis=self.basis, gamma=self.gamma)

    def design_columns(self, X, columns, basis=None):
        """Columns ``columns`` (sorted; None: all) of :meth:`design`."""
        Phi = self.design(X, basis)
        return Phi if columns is None else Phi[:, columns]


class KinematicsStructure(_Structure):
    """Forward kinematics: ``Phi`` = :class:`BezierFeatures`, one row per sample.

    Parameters
    ----------
    features : BezierFeatures
        The fitted feature map.
    n_outputs : int
        Columns of the targets.
    """

    def __init__(self, features, n_outputs: int):
        self.features = features
        self.n_outputs = n_outputs
        self.basis = features.basis
        self.degree = features.degree
        self.gamma = features.gamma_
        self.center = features.center_
        self.n_params = features.n_output_features_
        self.n_columns = n_outputs

    @property
    def column_layout(self) -> ColumnLayout:
        return self.features.column_layout_

    def design(self, X, basis=None):
        """``(m, n_params)`` design rows in ``basis`` (default: the model's)."""
        if basis is None or basis == self.basis:
            return self.features._transform(X)
        check_n_columns(self.n_params, X.shape[0], "BezierFeatures output")
        return tensor_basis(
            X, degree=self.degree, gamma=self.gamma, center=self.center, basis=basis
        )

    def target_rows(self, Y):
        """``(m, n_outputs)`` targets of the design rows."""
        if Y.ndim == 1:
            Y = Y[:, None]
        if Y.shape[1] != self.n_outputs:
            raise ValueError(
                f"y has {Y.shape[1]} output columns, but the model was fitted "
                f"with {self.n_outputs}."
            )
        return Y

    def joint_angles(self, X):
        """The joint angles of ``X`` and the joints' centres."""
        return X, self.center

    def missing_excitation(self, lo, hi):
        """What the input ranges ``[lo, hi]`` leave undetermined."""
        return [
            f"joint {j} never moves (X[:, {j}] is constant)"
            for j in np.flatnonzero(hi <= lo)
        ]

    def predict(self, X, coef):
        """Predictions ``(m, n_outputs)`` of validated ``X``, in bounded memory."""
        return in_chunks(lambda x: self.design(x) @ coef.T, X, 8 * self.n_params)

    @staticmethod
    def evaluate(evaluator, X):
        """Predictions ``(m, n_outputs)`` of a few samples by a
        :class:`~sklearn_kbm.evaluators.PositionEvaluator`."""
        if X.shape[0] == 1:
            return evaluator(X[0])[None, :]
        return evaluator.predict_rows(X)


class _DynamicsStructure(_Structure):
    """What both inverse-dynamics structures share: ``X = [q, qd, qdd]``."""

    wide_bayesian = True
    #: ``R`` of friction at the motors (None: at the joints)
    transmission = None
    #: ``v_s`` of the Stribeck columns (None: none)
    stribeck_velocity = None

    def __init__(self, *, n_joints, terms, basis, gamma, center):
        self.n_joints = n_joints
        self.terms = terms
        self.basis = basis
        self.gamma = gamma
        self.center = center

    def split(self, X):
        """``q, qd, qdd`` of a validated ``X``."""
        return split_joint_columns(X, self.n_joints)

    def excitation_inputs(self, X):
        """``X``, and with a transmission the motor velocities ``R qd``."""
        if self.transmission is None:
            return X
        n = self.n_joints
        return np.hstack([X, X[:, n : 2 * n] @ self.transmission.T])

    def evaluate(self, evaluator, X):
        """Torques ``(m, n_joints)`` of a few samples by a torque evaluator."""
        if X.shape[0] == 1:
            n = self.n_joints
            x = X[0]
            return evaluator(x[:n], x[n : 2 * n], x[2 * n :])[None, :]
        return evaluator.predict_rows(X)

    def joint_angles(self, X):
        """The joint angles of ``X`` and the joints' centres."""
        return X[:, : self.n_joints], self.center

    def missing_excitation(self, lo, hi):
        """What the input ranges ``[lo, hi]`` leave undetermined."""
        n = self.n_joints
        still = hi <= lo
        zero = still & (lo == 0)
        out = [
            f"joint {j} never moves (q{j} is constant)" for j in range(n) if still[j]
        ]
        needs = {
            "coriolis": "qd",
            "viscous": "qd",
            "coulomb": "qd",
            "stribeck": "qd",
            "inertia": "qdd",
        }
        offset = {"qd": n, "qdd": 2 * n}
        for what in ("qd", "qdd"):
            terms = [t for t in self.terms if needs.get(t) == what]
            dead = [j for j in range(n) if zero[offset[what] + j]]
            if terms and dead:
                names = ", ".join(f"{what}{j}" for j in dead)
                out.append(
                    f"{names} always 0, so the {'/'.join(terms)} terms "
                    f"that multiply {'them' if len(dead) > 1 else 'it'} are unseen"
                )
        if "coulomb" in self.terms:
            # the levels are the joints', or with a transmission the motors'
            # (whose velocities follow X's columns)
            what, at = ("qd", n) if self.transmission is None else ("qdm", 3 * n)
            kind = "joint" if self.transmission is None else "motor"
            for j in range(n):
                a, b = lo[at + j], hi[at + j]
                if not (a == b == 0) and (a >= 0 or b <= 0):
                    side = "negative" if a >= 0 else "positive"
                    out.append(
                        f"{what}{j} is never {side}, so the Coulomb friction level "
                        f"of {kind} {j} for {side} velocities is unseen"
                    )
        return out

    def target_rows(self, Y):
        """Targets of the design rows (``(m, n)`` or ``(m n, 1)``)."""
        Y = Y.reshape(len(Y), -1)
        if Y.shape[1] != self.n_joints:
            raise ValueError(
                f"y has {Y.shape[1]} columns; the model has {self.n_joints} joints."
            )
        return Y

    def component(self, q, qd, terms, coef, *, return_design=False):
        """The torques of the part ``terms`` of the model at ``(q, qd, qdd=0)``,
        and its design rows in Fourier coordinates if asked."""
        value = self.component_rows(q, qd, terms, self.basis, coef)
        if not return_design:
            return value
        return value, self.component_rows(q, qd, terms, "fourier", None)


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
            span = np.reshape(y_max, (n,)) - np.reshape(y_min, (n,))
            ok = span > 0
            ref = span[ok].max() if ok.any() else 1.0
            return np.where(ok, ref / np.where(ok, span, 1.0), 1.0)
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


#: ``KBMInverseDynamics(structure=...)`` -> its structure class
DYNAMICS_STRUCTURES = {"paper": PaperStructure, "lagrangian": LagrangianStructure}
