"""Forward dynamics, energy and rollouts of a learned inverse-dynamics model.

The learned model gives ``tau = M(q) qdd + b(q, qd)`` with ``b`` every other
term (Coriolis, gravity, friction): so ``qdd = M(q)^-1 (tau - b(q, qd))``, with
``b`` the model's torques at ``qdd = 0`` and ``M`` its inertia matrix.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ForwardDynamicsMixin", "RolloutMixin"]


class RolloutMixin:
    """``simulate``: a rollout of ``forward_dynamics`` (RK4 or semi-implicit
    Euler), for any model that has ``forward_dynamics(q, qd, tau)`` and
    ``_check_q(q, what)`` (validated 2-D angles): the learned models and the
    datasets' robots."""

    def _states(self, *arrays, names):
        """Validated 2-D arrays of the same shape, and whether the input was
        one sample (1-D)."""
        single = np.ndim(arrays[0]) == 1
        out = [self._check_q(np.atleast_2d(a), n) for a, n in zip(arrays, names)]
        if any(a.shape != out[0].shape for a in out):
            raise ValueError(
                f"{', '.join(names)} must have the same shape; got "
                f"{[a.shape for a in out]}."
            )
        return out, single

    def simulate(self, q0, qd0, tau_fn, dt, steps, *, method="rk4"):
        """Roll the learned forward dynamics out from ``(q0, qd0)``.

        Parameters
        ----------
        q0 : array-like of shape (n_joints,)
            Initial joint angles (radians).
        qd0 : array-like of shape (n_joints,)
            Initial joint velocities (radians per second).
        tau_fn : callable
            ``tau_fn(t, q, qd)`` -> the applied torques (shape (n_joints,))
            at time ``t``; ``None`` for no torque.
        dt : float
            Time step (seconds).
        steps : int
            Number of steps.
        method : {"rk4", "euler"}, default="rk4"
            Classical Runge-Kutta of order 4, or semi-implicit Euler
            (``qd += dt qdd``, then ``q += dt qd``).

        Returns
        -------
        t : ndarray of shape (steps + 1,)
            Times (seconds).
        Q : ndarray of shape (steps + 1, n_joints)
            Joint angles along the rollout.
        Qd : ndarray of shape (steps + 1, n_joints)
            Joint velocities along the rollout.
        """
        if method not in ("rk4", "euler"):
            raise ValueError(f"method must be 'rk4' or 'euler'; got {method!r}.")
        dt, steps = float(dt), int(steps)
        if not dt > 0 or steps < 0:
            raise ValueError(f"dt must be > 0 and steps >= 0; got {dt}, {steps}.")
        (q, qd), _ = self._states(q0, qd0, names=("q0", "qd0"))
        q, qd = q[0].copy(), qd[0].copy()
        n = q.size
        zero = np.zeros(n)

        def accel(t, q, qd):
            tau = zero if tau_fn is None else np.asarray(tau_fn(t, q, qd), float)
            return self.forward_dynamics(q, qd, tau)

        t = np.arange(steps + 1) * dt
        Q, Qd = np.empty((steps + 1, n)), np.empty((steps + 1, n))
        Q[0], Qd[0] = q, qd
        for k in range(steps):
            tk = t[k]
            if method == "euler":
                qd = qd + dt * accel(tk, q, qd)
                q = q + dt * qd
            else:
                a1 = accel(tk, q, qd)
                q2, v2 = q + 0.5 * dt * qd, qd + 0.5 * dt * a1
                a2 = accel(tk + 0.5 * dt, q2, v2)
                q3, v3 = q + 0.5 * dt * v2, qd + 0.5 * dt * a2
                a3 = accel(tk + 0.5 * dt, q3, v3)
                q4, v4 = q + dt * v3, qd + dt * a3
                a4 = accel(tk + dt, q4, v4)
                q = q + dt / 6 * (qd + 2 * v2 + 2 * v3 + v4)
                qd = qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            Q[k + 1], Qd[k + 1] = q, qd
        return t, Q, Qd


class ForwardDynamicsMixin(RolloutMixin):
    """``forward_dynamics``, ``kinetic_energy``, ``potential_energy`` and
    ``simulate`` of a fitted torque model.

    A model provides ``predict`` (torques of rows ``[q, qd, qdd]``),
    ``inertia_matrix(q)``, ``_check_q(q, what)`` (validated 2-D angles),
    ``_require(term)`` (refuses a term the model lacks) and
    ``_potential(q)``: :class:`~sklearn_kbm.KBMInverseDynamics` and
    :class:`~sklearn_kbm.KBMChainDynamics` do."""

    def _potential(self, q):
        """The learned potential at validated angles ``q`` (a model's hook)."""
        return self._structure.potential(q, self.coef_)

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """Joint accelerations ``qdd = M(q)^-1 (tau - b(q, qd))`` of the model.

        ``b`` is every learned term but inertia (Coriolis and centrifugal,
        gravity, friction): the model's torques at ``qdd = 0``.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians); 1-D for one sample.
        qd : array-like of the shape of ``q``
            Joint velocities (radians per second).
        tau : array-like of the shape of ``q``
            Applied joint torques (N m).

        Returns
        -------
        qdd : ndarray of the shape of ``q``
            Joint accelerations (radians per second squared).

        Raises
        ------
        ValueError
            Where the learned inertia matrix is singular (the model cannot be
            inverted there), or the model has no inertia term.
        """
        (q, qd, tau), single = self._states(q, qd, tau, names=("q", "qd", "tau"))
        self._require("inertia")
        bias = self.predict(np.hstack([q, qd, np.zeros_like(q)]))
        bias = bias.reshape(q.shape)
        M = self.inertia_matrix(q)
        try:
            qdd = np.linalg.solve(M, (tau - bias)[..., None])[..., 0]
        except np.linalg.LinAlgError as exc:
            raise ValueError(
                "the learned inertia matrix is singular at some of these joint "
                "angles: forward dynamics is not defined there."
            ) from exc
        return qdd[0] if single else qdd

    def kinetic_energy(self, q, qd) -> np.ndarray:
        """Kinetic energy ``qd^T M(q) qd / 2`` of the model's inertia matrix.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians).
        qd : array-like of the shape of ``q``
            Joint velocities (radians per second).

        Returns
        -------
        T : ndarray of shape (n_samples,) or float
            Kinetic energy (J).
        """
        (q, qd), single = self._states(q, qd, names=("q", "qd"))
        self._require("inertia")
        T = 0.5 * np.einsum("mi,mij,mj->m", qd, self.inertia_matrix(q), qd)
        return float(T[0]) if single else T

    def potential_energy(self, q) -> np.ndarray:
        """The learned potential ``V(q)``, up to an additive constant
        (Lagrangian structure).

        Torques determine the potential only up to a constant: differences
        ``V(q1) - V(q2)`` are the physical ones.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians).

        Returns
        -------
        V : ndarray of shape (n_samples,) or float
            Potential energy (J), up to a constant.
        """
        (q,), single = self._states(q, names=("q",))
        self._require("gravity")
        V = self._potential(q)
        return float(V[0]) if single else V
