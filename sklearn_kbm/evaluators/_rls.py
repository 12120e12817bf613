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

from .._estimation import incremental
from .._estimation._linalg import single_threaded_blas
from .._estimation.incremental import rls_init_matrix, rls_update
from .._paper_map import lagrangian_to_paper
from ._snapshot import fitted_structure
from ._torque import TorqueEvaluator

__all__ = ["RLSTorqueEvaluator"]


class RLSTorqueEvaluator(TorqueEvaluator):
    """A :class:`TorqueEvaluator` that adapts by recursive least squares.

    Built from a fitted Lagrangian :class:`~sklearn_kbm.KBMInverseDynamics`
    (also by its :meth:`~sklearn_kbm.KBMInverseDynamics.adaptive_predictor`).
    ``rls_step(q, qd, qdd, tau)`` takes one RLS step on the model's
    Lagrangian parameters from a measured sample, with the rows weighted by
    the model's ``output_weights_``, and returns the prediction before it;
    ``__call__`` and ``predict_rows`` use the adapted parameters. No input
    validation, as for :class:`TorqueEvaluator`. The Lagrangian columns are
    mapped once, exactly, to a sparse map into the evaluator's coefficients,
    so a step costs two passes over the ``p x p`` matrix ``P`` and no
    Lagrangian design.

    RLS starts from the fitted parameters with ``P`` the covariance of their
    change. ``rls_init="posterior"`` takes it from the Bayesian fit:
    ``P = inflation * beta * Sigma`` (``Sigma`` the posterior covariance,
    ``beta`` the noise precision), so that with ``inflation=1`` and
    ``forgetting_factor=1`` the RLS steps continue the Bayesian fit exactly
    (its posterior mean on the batch and the new samples, at the fitted
    precisions); ``inflation > 1`` lets a changed load (a tool) move the
    parameters faster, and most in the directions the batch data determined
    least. ``P = c * I`` (``rls_init=c``) ignores how differently the
    parameters are determined and scaled.

    To follow a load that changes (a tool picked up), let the parameters
    drift: ``drift=q`` adds ``q * P0`` to ``P`` after every step (a Kalman
    filter whose parameters follow a random walk). Exponential forgetting
    (``forgetting_factor < 1``) also adapts, but it divides ``P`` by
    ``lambda`` in every direction at every step, also in those that one
    trajectory never excites: ``P`` grows there without bound and the steps
    become ill-conditioned. What each setting achieves in a 1 kHz loop is
    measured in the user guide (:ref:`control-rate`).

    ``P`` is dense, ``p x p``: models of more than 4,096 parameters (a
    Lagrangian model of more than 5 joints) are refused.

    Parameters
    ----------
    model : KBMInverseDynamics
        A fitted model with ``structure="lagrangian"``.
    forgetting_factor : float, default=1.0
        RLS's ``lambda`` in (0, 1]; below 1 old samples fade.
    rls_init : float or {"auto", "posterior"}, default="auto"
        ``P`` at the start: ``"posterior"`` (a model fitted with
        ``estimation="bayesian"``) as above; a float ``c``: ``P = c * I``
        (in Fourier coordinates, with torques scaled by ``output_weights_``);
        ``"auto"``: ``"posterior"`` where the model has a posterior, else
        ``1.0``.
    inflation : float, default=100.0
        Factor on the posterior covariance (``rls_init="posterior"``).
    drift : float, default=0.0
        ``P += drift * P0`` after every step (``P0``: ``P`` at the start):
        the parameters' random walk per step; 0 for a load that does not
        change.

    Attributes
    ----------
    theta : ndarray of shape (p,)
        The adapted Lagrangian parameters, in Fourier coordinates.
    P : ndarray of shape (p, p)
        RLS's inverse information matrix (upper triangle; Fortran order).
    forgetting_factor : float
        RLS's ``lambda``.
    drift : float
        The random-walk factor.
    """

    def __init__(
        self,
        model,
        *,
        forgetting_factor: float = 1.0,
        rls_init: float | str = "auto",
        inflation: float = 100.0,
        drift: float = 0.0,
    ):
        structure = fitted_structure(model, type(self).__name__)
        if not structure.shared_parameters:
            raise ValueError(
                "adaptive_predictor needs structure='lagrangian' (its RLS runs on "
                f"its {structure.n_params} shared parameters); the paper structure's "
                "evaluator adapts by fast_predictor().nlms_step."
            )
        if structure.support is not None:
            raise ValueError(
                "adaptive_predictor runs RLS on every column of the Lagrangian "
                "layout; a serial_chain_columns model keeps a subset of them. Adapt it by "
                "partial_fit, or fit it with serial_chain_columns=False."
            )
        p = structure.n_params
        if p > incremental.RLS_MAX_PARAMS:
            raise ValueError(
                f"adaptive_predictor keeps RLS's {p} x {p} matrix P "
                f"({p * p * 8 / 1e9:.1f} GB) and passes over it at every step; it "
                f"supports at most {incremental.RLS_MAX_PARAMS} parameters (a Lagrangian model "
                "of up to 5 joints). Adapt this model by NLMS on the folded "
                "evaluator, fast_predictor(form='paper').nlms_step, or refit it."
            )
        if not 0.0 < forgetting_factor <= 1.0:
            raise ValueError(
                f"forgetting_factor must be in (0, 1]; got {forgetting_factor}."
            )
        if isinstance(rls_init, str):
            if rls_init not in ("auto", "posterior"):
                raise ValueError(
                    f"rls_init must be a positive float, 'auto' or 'posterior'; "
                    f"got {rls_init!r}."
                )
            has = bool(getattr(model, "_posterior", None))
            if rls_init == "posterior" and not has:
                model._require_posterior()  # the error that says why
            rls_init = (
                posterior_covariance(model._posterior, p, inflation) if has else 1.0
            )
        elif not rls_init > 0:
            raise ValueError(f"rls_init must be > 0; got {rls_init}.")
        if not drift >= 0:
            raise ValueError(f"drift must be >= 0; got {drift}.")
        theta = structure.fourier_parameters(model.coef_)
        coef = lagrangian_to_paper(theta, structure.layout, structure.terms)
        self._build(
            coef,
            _lagrangian_map(coef, structure),
            theta,
            structure.output_weights,
            n_joints=structure.n_joints,
            terms=structure.terms,
            center=structure.center,
            coulomb_velocity=structure.coulomb_velocity,
            transmission=structure.transmission,
            stribeck_velocity=structure.stribeck_velocity,
            forgetting_factor=forgetting_factor,
            rls_init=rls_init,
            drift=drift,
        )

    def _build(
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
        coulomb_velocity=0.0,
        transmission=None,
        stribeck_velocity=None,
    ):
        super()._build(
            coef,
            n_joints=n_joints,
            terms=terms,
            center=center,
            coulomb_velocity=coulomb_velocity,
            transmission=transmission,
            stribeck_velocity=stribeck_velocity,
        )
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
            coulomb_velocity=self.coulomb_velocity,
            transmission=self.transmission,
            stribeck_velocity=self.stribeck_velocity,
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


def _lagrangian_map(coef, structure):
    """The sparse map ``S`` from the Lagrangian parameters (Fourier
    coordinates) to the folded coefficients of the :class:`TorqueEvaluator`
    of ``coef``: the folded paper-structure coefficients of every Lagrangian
    column (exact), a chunk of columns at a time so that memory stays
    bounded."""
    n, layout, terms = structure.n_joints, structure.layout, structure.terms
    p = structure.n_params
    ev = TorqueEvaluator._from_arrays(
        coef, n_joints=n, terms=terms, center=structure.center
    )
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
    return sparse.vstack(parts).T.tocsc()


def posterior_covariance(posterior, p, inflation):
    """``inflation * beta * Sigma`` over every parameter (Fourier
    coordinates) of a one-output Bayesian fit; pruned parameters (never
    excited) get the smallest variance of the others, so that RLS can still
    move them."""
    if not inflation > 0:
        raise ValueError(f"inflation must be > 0; got {inflation}.")
    (post,) = posterior
    P = np.zeros((p, p), order="F")
    act = post.active
    if act.size:
        P[np.ix_(act, act)] = post.covariance() * (inflation * post.noise_precision)
    d = np.diag(P)
    floor = d[act].min() if act.size else 1.0
    missing = np.setdiff1d(np.arange(p), act)
    P[missing, missing] = floor
    return P
