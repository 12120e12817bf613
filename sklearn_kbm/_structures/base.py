"""The interface of every structure, the forward-kinematics structure and
what the two inverse-dynamics structures share."""

from __future__ import annotations

import numpy as np

from .._basis import check_n_columns, tensor_basis
from .._columns import ColumnLayout
from .._joint_arrays import split_joint_columns

__all__ = ["KinematicsStructure", "PREDICT_CHUNK_BYTES", "in_chunks"]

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
    #: whether the columns can be cut to those of a serial chain's inertia
    #: matrix (``serial_chain=True``; the Lagrangian structure)
    serial_chain_columns = False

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
