"""ChainTorqueEvaluator: one sample of a fitted KBMChainDynamics, in microseconds."""

from __future__ import annotations

import math

import numpy as np
from sklearn.utils.validation import check_is_fitted

from .newton_euler import gravity_vector, split_geometry

__all__ = ["ChainRNEAEvaluator", "ChainTorqueEvaluator"]


class ChainTorqueEvaluator:
    """Newton-Euler on Python floats for one sample of a fitted
    :class:`~sklearn_kbm.KBMChainDynamics`.

    ``predict`` of the factored chain is vectorised over samples: on one
    sample its validation and array set-up cost milliseconds. This evaluator
    holds the fitted geometry (each joint's fixed rotation and offset),
    the links' inertial parameters and the joint terms as floats and runs
    the recursive Newton-Euler algorithm on them: two passes over the
    joints, no arrays. It is a snapshot of the model and does no input
    validation; it pickles.

    Parameters
    ----------
    model : KBMChainDynamics
        A fitted model.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm import KBMChainDynamics
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> robot = load_robot("puma560", n_joints=3)
    >>> X, y = make_inverse_dynamics(robot, 100, random_state=0)
    >>> model = KBMChainDynamics(random_state=0).fit(X, y)
    >>> tau = model.fast_predictor()
    >>> q, qd, qdd = X[0, :3], X[0, 3:6], X[0, 6:]
    >>> bool(np.allclose(tau(q, qd, qdd), model.predict(X[:1])[0], atol=1e-10))
    True
    """

    def __init__(self, model):
        check_is_fitted(model)
        n = model.n_joints_
        self.n_joints = n
        beta, gamma, dh = split_geometry(model.geometry_, n)
        g = gravity_vector(beta, gamma, model.gravity_magnitude)
        self._base = tuple(float(-v) for v in g)
        self._F, self._p = [(1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0)], [(0.0, 0.0, 0.0)]
        for alpha, a, th, d in dh:
            ca, sa, ct, st = (
                math.cos(alpha),
                math.sin(alpha),
                math.cos(th),
                math.sin(th),
            )
            # Rx(alpha) Rz(theta), row-major
            F = (ct, -st, 0.0, ca * st, ca * ct, -sa, sa * st, sa * ct, ca)
            self._F.append(tuple(float(v) for v in F))
            self._p.append((float(a), float(-sa * d), float(ca * d)))
        self._links = [
            tuple(float(v) for v in row) for row in model.coef_[: 10 * n].reshape(n, 10)
        ]
        rest = (
            list(model.coef_[10 * n :].reshape(-1, n))
            if model.coef_.size > 10 * n
            else []
        )
        self._armature = (
            tuple(float(v) for v in rest.pop(0)) if model.armature else None
        )
        if model.friction:
            rows = [tuple(float(v) for v in r) for r in rest]
            self._viscous, self._cpos, self._cneg = rows[:3]
            self._vc = float(model.coulomb_velocity)
            vs = getattr(model, "stribeck_velocity", None)
            self._vs = None if vs is None else float(vs)
            # the Stribeck levels, (+, -) per joint or motor, where configured
            self._spos, self._sneg = rows[3:5] if self._vs is not None else (None, None)
        else:
            self._viscous = None
        R = getattr(model, "transmission_", None)
        self._R = None if R is None else np.array(R, dtype=float)

    def __call__(self, q, qd, qdd):
        """Joint torques for one sample.

        Parameters
        ----------
        q, qd, qdd : array-like of shape (n_joints,)
            Joint angles (radians), velocities and accelerations. Not
            validated.

        Returns
        -------
        tau : ndarray of shape (n_joints,)
        """
        n = self.n_joints
        cos, sin = math.cos, math.sin
        w0 = w1 = w2 = d0 = d1 = d2 = 0.0
        a0, a1, a2 = self._base
        rot, forces = [], []
        for k in range(n):
            F = self._F[k]
            if k:
                p0, p1, p2 = self._p[k]
                # acc + wd x p + w x (w x p), in the parent's frame
                x0, x1, x2 = w1 * p2 - w2 * p1, w2 * p0 - w0 * p2, w0 * p1 - w1 * p0
                a0 += d1 * p2 - d2 * p1 + w1 * x2 - w2 * x1
                a1 += d2 * p0 - d0 * p2 + w2 * x0 - w0 * x2
                a2 += d0 * p1 - d1 * p0 + w0 * x1 - w1 * x0
            c, s = cos(q[k]), sin(q[k])
            rot.append((c, s))
            # into frame k: Rz(q)^T F^T v
            u0 = F[0] * w0 + F[3] * w1 + F[6] * w2
            u1 = F[1] * w0 + F[4] * w1 + F[7] * w2
            w2 = F[2] * w0 + F[5] * w1 + F[8] * w2
            w0, w1 = c * u0 + s * u1, c * u1 - s * u0
            u0 = F[0] * d0 + F[3] * d1 + F[6] * d2
            u1 = F[1] * d0 + F[4] * d1 + F[7] * d2
            d2 = F[2] * d0 + F[5] * d1 + F[8] * d2
            d0, d1 = c * u0 + s * u1, c * u1 - s * u0
            u0 = F[0] * a0 + F[3] * a1 + F[6] * a2
            u1 = F[1] * a0 + F[4] * a1 + F[7] * a2
            a2 = F[2] * a0 + F[5] * a1 + F[8] * a2
            a0, a1 = c * u0 + s * u1, c * u1 - s * u0
            v = qd[k]
            d0 += w1 * v
            d1 -= w0 * v
            d2 += qdd[k]
            w2 += v
            m, c0, c1, c2, ixx, ixy, iyy, ixz, iyz, izz = self._links[k]
            # f = m a + wd x mc + w x (w x mc)
            x0, x1, x2 = w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0
            f0 = m * a0 + d1 * c2 - d2 * c1 + w1 * x2 - w2 * x1
            f1 = m * a1 + d2 * c0 - d0 * c2 + w2 * x0 - w0 * x2
            f2 = m * a2 + d0 * c1 - d1 * c0 + w0 * x1 - w1 * x0
            # n = I wd + w x (I w) + mc x a
            i0 = ixx * w0 + ixy * w1 + ixz * w2
            i1 = ixy * w0 + iyy * w1 + iyz * w2
            i2 = ixz * w0 + iyz * w1 + izz * w2
            n0 = ixx * d0 + ixy * d1 + ixz * d2 + w1 * i2 - w2 * i1 + c1 * a2 - c2 * a1
            n1 = ixy * d0 + iyy * d1 + iyz * d2 + w2 * i0 - w0 * i2 + c2 * a0 - c0 * a2
            n2 = ixz * d0 + iyz * d1 + izz * d2 + w0 * i1 - w1 * i0 + c0 * a1 - c1 * a0
            forces.append([f0, f1, f2, n0, n1, n2])
        tau = np.empty(n)
        f0 = f1 = f2 = n0 = n1 = n2 = 0.0
        for k in range(n - 1, -1, -1):
            own = forces[k]
            f0 += own[0]
            f1 += own[1]
            f2 += own[2]
            n0 += own[3]
            n1 += own[4]
            n2 += own[5]
            tau[k] = n2
            if k:
                c, s = rot[k]
                F = self._F[k]
                p0, p1, p2 = self._p[k]
                # into the parent's frame: F Rz(q) v
                u0, u1 = c * f0 - s * f1, s * f0 + c * f1
                f0, f1, f2 = (
                    F[0] * u0 + F[1] * u1 + F[2] * f2,
                    F[3] * u0 + F[4] * u1 + F[5] * f2,
                    F[6] * u0 + F[7] * u1 + F[8] * f2,
                )
                u0, u1 = c * n0 - s * n1, s * n0 + c * n1
                n0, n1, n2 = (
                    F[0] * u0 + F[1] * u1 + F[2] * n2 + p1 * f2 - p2 * f1,
                    F[3] * u0 + F[4] * u1 + F[5] * n2 + p2 * f0 - p0 * f2,
                    F[6] * u0 + F[7] * u1 + F[8] * n2 + p0 * f1 - p1 * f0,
                )
        return self._joint_terms(tau, qd, qdd)

    def _joint_terms(self, tau, qd, qdd):
        """``tau`` plus the armature and friction torques."""
        n = self.n_joints
        if self._R is not None:  # the joint terms act at the motors
            qd, qdd = self._R @ qd, self._R @ qdd
            motor = np.zeros(n)
        else:
            motor = tau
        if self._armature is not None:
            arm = self._armature
            for k in range(n):
                motor[k] += arm[k] * qdd[k]
        if self._viscous is not None:
            vc, visc, cp, cn = self._vc, self._viscous, self._cpos, self._cneg
            for k in range(n):
                v = qd[k]
                if vc > 0:
                    t = math.tanh(v / vc)
                    sp, sn = 0.5 * (1.0 + t), 0.5 * (1.0 - t)
                else:
                    sp, sn = float(v > 0), float(v < 0)
                motor[k] += visc[k] * v + cp[k] * sp + cn[k] * sn
                if self._vs is not None:
                    g = math.exp(-((v / self._vs) ** 2))
                    motor[k] += (self._spos[k] * sp + self._sneg[k] * sn) * g
        if self._R is not None:
            tau += self._R.T @ motor
        return tau


class ChainRNEAEvaluator(ChainTorqueEvaluator):
    """Pinocchio's RNEA on the exported model of a fitted
    :class:`~sklearn_kbm.KBMChainDynamics`, plus its friction terms.

    The model is a rigid-body chain: :meth:`KBMChainDynamics.to_pinocchio`
    writes it as one, and Pinocchio's compiled recursive Newton-Euler
    algorithm evaluates it (the armature in ``model.armature``, unless a
    transmission couples the motors: then it is added here, as the friction
    is). It is a snapshot of the model, does no input validation, and
    pickles (the Pinocchio data are rebuilt on loading).

    Parameters
    ----------
    model : KBMChainDynamics
        A fitted model.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm import KBMChainDynamics
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> robot = load_robot("puma560", n_joints=3)
    >>> X, y = make_inverse_dynamics(robot, 100, random_state=0)
    >>> model = KBMChainDynamics(random_state=0).fit(X, y)
    >>> tau = model.fast_predictor(backend="pinocchio")
    >>> q, qd, qdd = X[0, :3], X[0, 3:6], X[0, 6:]
    >>> bool(np.allclose(tau(q, qd, qdd), model.predict(X[:1])[0], atol=1e-10))
    True
    """

    def __init__(self, model):
        super().__init__(model)
        self._model = model.to_pinocchio()
        if self._R is None:  # Pinocchio adds it
            self._armature = None
        else:
            self._model.armature = np.zeros(self.n_joints)
        self._plain = self._armature is None and self._viscous is None
        self._data = self._model.createData()

    def __getstate__(self):
        state = self.__dict__.copy()
        del state["_data"]
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._data = self._model.createData()

    def __call__(self, q, qd, qdd):
        """Joint torques for one sample.

        Parameters
        ----------
        q, qd, qdd : ndarray of shape (n_joints,)
            Joint angles (radians), velocities and accelerations (float
            arrays). Not validated.

        Returns
        -------
        tau : ndarray of shape (n_joints,)
        """
        import pinocchio as pin

        tau = pin.rnea(self._model, self._data, q, qd, qdd)
        if self._plain:
            return tau
        return self._joint_terms(tau.copy(), qd, qdd)
