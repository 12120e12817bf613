"""RLS inside a control loop: the Lagrangian parameters behind a fast evaluator.

The Lagrangian structure has few parameters (666 for 4 joints) but its
regressor is costly to build per sample; the paper structure's evaluator is
fast but has thousands of coefficients. Here the Lagrangian parameters
``theta`` (in Fourier coordinates) drive the evaluator's coefficient array
through a sparse linear map ``H = S theta`` (exact: every Lagrangian column
is a combination of the paper's columns), so that the regressor of a sample
is one sparse product ``Y = S^T (u (x) b4)`` and an RLS step updates ``theta``,
its ``P`` and ``H`` without building the Lagrangian design.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.linalg import blas

from .._estimation._linalg import single_threaded_blas
from .._estimation.incremental import rls_init_matrix, rls_update
from ._paper_map import lagrangian_to_paper
from ._torque import TorqueEvaluator

__all__ = ["RLSTorqueEvaluator"]


class RLSTorqueEvaluator(TorqueEvaluator):
    """A :class:`TorqueEvaluator` that adapts by recursive least squares.

    Built by :meth:`KBMInverseDynamics.adaptive_predictor` (Lagrangian
    structure). ``rls_step(q, qd, qdd, tau)`` takes one RLS step on the
    model's Lagrangian parameters from a measured sample and returns the
    prediction before it; ``__call__`` and ``predict_rows`` use the adapted
    parameters. No input validation, as for :class:`TorqueEvaluator`.

    Parameters
    ----------
    coef : ndarray of shape (n_joints, p_paper)
        Fourier coefficients of the paper's structure ``B_(M,C,h)`` with
        ``terms`` that ``theta`` maps to (as for :class:`TorqueEvaluator`).
    S : scipy.sparse matrix of shape (n_joints * k * K4, p)
        The exact linear map ``H = S theta`` from the Lagrangian parameters
        to the evaluator's internal (folded) coefficient array.
    theta : array-like of shape (p,)
        The model's Lagrangian parameters, in Fourier coordinates (copied).
    row_weights : array-like of shape (n_joints,)
        Weight of each joint's torque in the RLS steps (the model's
        ``output_weights_``).
    n_joints : int
        Number of joints.
    terms : tuple of str
        The fitted terms, a subset of ``("inertia", "coriolis", "gravity",
        "viscous", "coulomb")``.
    center : float or ndarray of shape (n_joints,)
        The angle (radians) that each joint's Fourier factors are centred on.
    forgetting_factor : float
        RLS's ``lambda`` in (0, 1]; below 1 old samples fade.
    rls_init : float or ndarray of shape (p, p)
        ``P`` at the start (``rls_init * I`` for a float): the covariance of
        the parameters' change.
    drift : float, default=0.0
        After each step ``P += drift * P0`` (``P0`` the initial ``P``): the
        parameters follow a random walk of covariance ``drift * P0`` per
        step (a Kalman filter), so that the filter keeps adapting to a load
        that changes, with ``P`` bounded (exponential forgetting instead
        divides ``P`` by ``lambda`` in every direction, also those the
        trajectory does not excite).

    Attributes
    ----------
    theta : ndarray of shape (p,)
        The adapted Lagrangian parameters, in Fourier coordinates.
    P : ndarray of shape (p, p)
        RLS's inverse information matrix (upper triangle; Fortran order).
    """

    def __init__(
        self,
        coef,
        S,
        theta,
        row_weights,
        *,
        n_joints,
        terms,
        center,
        forgetting_factor,
        rls_init,
        drift=0.0,
    ):
        super().__init__(coef, n_joints=n_joints, terms=terms, center=center)
        self._S = S.tocsr()  # (n * k * K4, p)
        kK = self._k * self._nb
        # per output i, the transposed block of its rows: Y[i] = St_i z
        self._St = [S[i * kK : (i + 1) * kK].T.tocsr() for i in range(self.n_joints)]
        self._Y = np.empty((self.n_joints, S.shape[1]))
        self.theta = np.array(theta, dtype=float)
        self._w = np.asarray(row_weights, dtype=float)
        self.forgetting_factor = float(forgetting_factor)
        if np.ndim(rls_init) == 2:
            self.P = np.array(rls_init, dtype=float, order="F")
        else:
            self.P = rls_init_matrix(self.theta.size, float(rls_init))
        self.drift = float(drift)
        self._P0 = self.P.reshape(-1, order="F").copy() if self.drift > 0 else None
        self._W = self.theta[:, None].copy()

    def _init_args(self):
        P0 = self.P if self._P0 is None else self._P0.reshape(self.P.shape, order="F")
        return dict(
            coef=self.coef,
            S=self._S,
            theta=self.theta,
            row_weights=self._w,
            n_joints=self.n_joints,
            terms=self.terms,
            center=self.center,
            forgetting_factor=self.forgetting_factor,
            rls_init=P0,
            drift=self.drift,
        )

    def _state(self):  # theta, P and the coefficients, which rls_step adapts
        return {**super()._state(), "theta": self.theta, "P": self.P}

    def _set_state(self, state):
        super()._set_state(state)
        self._W = np.array(state["theta"], dtype=float)[:, None]
        self.theta = self._W[:, 0]
        self.P = np.array(state["P"], dtype=float, order="F")

    def regressor(self, q, qd, qdd):
        """The regressor ``d tau / d theta`` at one sample.

        Parameters
        ----------
        q : ndarray of shape (n_joints,)
            Float64 joint angles (radians). Not validated.
        qd : ndarray of shape (n_joints,)
            Joint velocities (radians per second).
        qdd : ndarray of shape (n_joints,)
            Joint accelerations (radians per second squared).

        Returns
        -------
        Y : ndarray of shape (n_joints, p)
            ``tau = Y @ theta``. An internal buffer, overwritten by the next
            call (copy it to keep it).
        """
        b, u = self._factors(q, qd, qdd)
        z = np.multiply.outer(u, b).ravel()
        for i, St in enumerate(self._St):
            self._Y[i] = St @ z
        return self._Y

    def rls_step(self, q, qd, qdd, tau):
        """One RLS step towards the measured torques ``tau``.

        Updates ``theta``, ``P`` and the evaluator's coefficients in place,
        with the joints' rows weighted by ``row_weights``.

        Parameters
        ----------
        q : ndarray of shape (n_joints,)
            Float64 joint angles (radians). Not validated.
        qd : ndarray of shape (n_joints,)
            Joint velocities (radians per second).
        qdd : ndarray of shape (n_joints,)
            Joint accelerations (radians per second squared).
        tau : ndarray of shape (n_joints,)
            The measured joint torques (N m).

        Returns
        -------
        tau_pred : ndarray of shape (n_joints,)
            The prediction before the step.
        """
        Y = self.regressor(q, qd, qdd)
        pred = Y @ self._W[:, 0]
        w = self._w
        before = self._W[:, 0].copy()
        with single_threaded_blas():
            self._W, self.P = rls_update(
                self._W,
                self.P,
                Y * w[:, None],
                (tau * w)[:, None],
                forgetting_factor=self.forgetting_factor,
                rows_per_step=self.n_joints,
            )
            if self._P0 is not None:  # P += drift * P0, in place
                blas.daxpy(self._P0, self.P.reshape(-1, order="F"), a=self.drift)
        self.theta = self._W[:, 0]
        self._H.ravel()[...] += self._S @ (self.theta - before)
        self._groups = None
        return pred


#: entries of one chunk of Lagrangian columns mapped at once (16 MB)
_CHUNK_ENTRIES = 2_000_000


def build_rls_evaluator(model, *, forgetting_factor, rls_init, drift=0.0):
    """The :class:`RLSTorqueEvaluator` of a fitted Lagrangian ``model``."""
    n = model.n_joints_
    layout, terms = model.layout_, model.terms_
    theta = layout.columns.to_fourier(
        model.coef_, basis=model.basis, gamma=model.gamma_
    )
    p = theta.size
    coef = lagrangian_to_paper(theta, layout, terms)
    ev = TorqueEvaluator(coef, n_joints=n, terms=terms, center=model.center_)
    # the folded paper-structure coefficients of every Lagrangian column
    # (exact), a chunk of columns at a time so that memory stays bounded
    step = max(1, _CHUNK_ENTRIES // (n * coef.shape[1]))
    parts = []
    for a in range(0, p, step):
        c = min(step, p - a)
        E = np.zeros((p, c))
        E[a + np.arange(c), np.arange(c)] = 1.0
        Cl = lagrangian_to_paper(E, layout, terms)  # (n, p_paper, c)
        Cl = np.moveaxis(Cl, 2, 0).reshape(c * n, -1)
        F = ev._fold(Cl, n_out=c * n).reshape(c, -1)  # a row per column
        parts.append(sparse.csr_matrix(F))
    S = sparse.vstack(parts).T.tocsc()
    return RLSTorqueEvaluator(
        coef,
        S,
        theta,
        model.output_weights_,
        n_joints=n,
        terms=terms,
        center=model.center_,
        forgetting_factor=forgetting_factor,
        rls_init=rls_init,
        drift=drift,
    )
