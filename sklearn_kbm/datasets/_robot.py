"""Robot: a serial revolute arm on Pinocchio, with vectorised dynamics and
kinematics (its loaders, :func:`load_robot`, are in :mod:`._load_robot`)."""

from __future__ import annotations

import warnings

import numpy as np

from .._forward_dynamics import ForwardDynamicsMixin

__all__ = ["Robot"]


class Robot(ForwardDynamicsMixin):
    """A serial revolute arm: a ``pinocchio.Model`` plus drive friction.

    Use :func:`load_robot` to build one. All methods take many samples at once
    (rows) and return arrays with one row per sample.

    Parameters
    ----------
    model : pinocchio.Model
        A serial chain of revolute joints (payload and armature already
        included); its joint limits give ``lower`` and ``upper``.
    name : str
        Name of the robot (used in messages and ``repr``).
    end_frame : str
        Name of the frame that :meth:`forward_kinematics` and
        :meth:`frame_jacobian` use by default.
    viscous : array-like of shape (n_joints,), optional
        Joint-side viscous friction coefficients (N m s / rad); ``None``
        means zero.
    coulomb : array-like of shape (n_joints, 2), optional
        Joint-side Coulomb friction torques (N m) for positive and negative
        velocity, as signed values (typically ``[c, -c]``); ``None`` means
        zero.

    Attributes
    ----------
    name : str
    model : pinocchio.Model
        The (reduced) model, with payload and armature included.
    n_joints : int
    joint_names : list of str
    lower, upper : ndarray of shape (n_joints,)
        Joint limits in radians (``-inf``/``inf`` for continuous joints).
    end_frame : str
        Frame used by :meth:`forward_kinematics` by default.
    viscous : ndarray of shape (n_joints,)
        Viscous friction at the joint side (zero without friction).
    coulomb : ndarray of shape (n_joints, 2)
        Coulomb friction for positive and negative velocity (signed values).
    """

    def __init__(self, model, *, name, end_frame, viscous=None, coulomb=None):
        self.model = model
        self.data = model.createData()
        self.name = name
        self.end_frame = end_frame
        n = model.nv
        self.n_joints = n
        self.joint_names = [model.names[i] for i in range(1, model.njoints)]
        self._idx_q = [model.joints[i].idx_q for i in range(1, model.njoints)]
        self._nq = [model.joints[i].nq for i in range(1, model.njoints)]
        lower = np.full(n, -np.inf)
        upper = np.full(n, np.inf)
        for j, (iq, nq) in enumerate(zip(self._idx_q, self._nq)):
            if nq == 1:
                lower[j] = model.lowerPositionLimit[iq]
                upper[j] = model.upperPositionLimit[iq]
        self.lower, self.upper = lower, upper
        self.viscous = np.zeros(n) if viscous is None else np.asarray(viscous, float)
        self.coulomb = (
            np.zeros((n, 2)) if coulomb is None else np.asarray(coulomb, float)
        )

    def __repr__(self):
        return f"Robot({self.name!r}, n_joints={self.n_joints})"

    @property
    def _pin(self):
        import pinocchio

        return pinocchio

    def __getstate__(self):
        # the model as Pinocchio's own text serialisation (a plain string:
        # skops, which cannot rebuild a Boost.Python object, stores it too);
        # the data is rebuilt from the model
        state = self.__dict__.copy()
        state.pop("data", None)
        state["model"] = self.model.saveToString()
        return state

    def __setstate__(self, state):
        state = dict(state)
        model = state["model"]
        if isinstance(model, str):
            state["model"] = self._pin.Model()
            state["model"].loadFromString(model)
        self.__dict__.update(state)
        self.data = self.model.createData()

    # ------------------------------------------------------------ helpers
    def config(self, q) -> np.ndarray:
        """Pinocchio configuration vector of the joint angles ``q``.

        Parameters
        ----------
        q : array-like of shape (n_joints,)
            Joint angles (radians) of one sample.

        Returns
        -------
        config : ndarray of shape (model.nq,)
            The configuration: a joint with limits stores its angle, a
            continuous joint ``(cos, sin)`` of it.
        """
        q = np.asarray(q, dtype=float)
        out = np.empty(self.model.nq)
        for j, (iq, nq) in enumerate(zip(self._idx_q, self._nq)):
            if nq == 1:
                out[iq] = q[j]
            else:
                out[iq] = np.cos(q[j])
                out[iq + 1] = np.sin(q[j])
        return out

    def _split(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        n = self.n_joints
        if X.shape[1] != 3 * n:
            raise ValueError(
                f"X has {X.shape[1]} columns; inverse dynamics of {self.name} needs "
                f"3*n_joints = {3 * n} columns [q, qd, qdd]."
            )
        return X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]

    def _check_Q(self, Q, what="q"):
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.ndim != 2 or Q.shape[1] != self.n_joints:
            raise ValueError(
                f"{what} has shape {np.shape(Q)}; {self.name} has {self.n_joints} "
                f"joints: give ({self.n_joints},) or (n_samples, {self.n_joints})."
            )
        return Q

    def _check_q(self, q, what="q"):  # the name the rollout reads
        return self._check_Q(q, what)

    def friction_torque(self, qd, return_std=False) -> np.ndarray:
        """Joint-side friction torques ``viscous * qd + coulomb(sign(qd))``.

        The same name as the learned models'
        :meth:`~sklearn_kbm.KBMInverseDynamics.friction_torque` (``friction``
        is their parameter).

        Parameters
        ----------
        qd : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint velocities (radians per second), one row per sample.
        return_std : bool, default=False
            Also return zeros as their standard deviations (as
            :meth:`gravity`).

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            Friction torques (N m): ``coulomb[:, 0]`` where ``qd > 0``,
            ``coulomb[:, 1]`` where ``qd < 0`` and none at rest, plus the
            viscous part.
        tau_std : ndarray of the same shape
            Zeros; only if ``return_std``.
        """
        Qd = self._check_Q(qd, "qd")
        coul = np.where(
            Qd > 0, self.coulomb[:, 0], np.where(Qd < 0, self.coulomb[:, 1], 0.0)
        )
        f = self.viscous * Qd + coul
        return (f, np.zeros_like(f)) if return_std else f

    def friction(self, qd) -> np.ndarray:
        """Deprecated name of :meth:`friction_torque` (removed in 0.3).

        Parameters
        ----------
        qd : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint velocities (radians per second), one row per sample.

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            Friction torques (N m), as :meth:`friction_torque`.
        """
        warnings.warn(
            "Robot.friction is renamed Robot.friction_torque (the name of the "
            "learned models' method); friction will be removed in 0.3.",
            FutureWarning,
            stacklevel=2,
        )
        return self.friction_torque(qd)

    # ------------------------------------------------------------ dynamics
    def inverse_dynamics(self, X) -> np.ndarray:
        """Joint torques for rows ``[q, qd, qdd]`` (RNEA, plus friction).

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``: joint angles (radians), velocities
            (radians per second) and accelerations (radians per second
            squared).

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            Joint torques (N m).
        """
        pin = self._pin
        Q, Qd, Qdd = self._split(X)
        tau = np.empty_like(Q)
        for s in range(Q.shape[0]):
            tau[s] = pin.rnea(self.model, self.data, self.config(Q[s]), Qd[s], Qdd[s])
        return tau + self.friction_torque(Qd)

    def inertia_matrix(self, q) -> np.ndarray:
        """Joint-space inertia matrices ``M(q)`` (CRBA, armature included).

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians), one row per sample.

        Returns
        -------
        M : ndarray of shape (n_samples, n_joints, n_joints)
            The symmetric inertia matrix of each sample (kg m^2).
        """
        pin = self._pin
        Q = self._check_Q(q)
        out = np.empty((Q.shape[0], self.n_joints, self.n_joints))
        for s in range(Q.shape[0]):
            M = pin.crba(self.model, self.data, self.config(Q[s]))
            out[s] = np.triu(M) + np.triu(M, 1).T
        return out

    def gravity(self, q, return_std=False) -> np.ndarray:
        """Generalised gravity torques ``h(q)``.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians), one row per sample.
        return_std : bool, default=False
            Also return their standard deviations: zeros (the robot is the
            truth; the argument is there so that code written for the learned
            models' components runs on it).

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            Gravity torques (N m).
        tau_std : ndarray of the same shape
            Zeros; only if ``return_std``.
        """
        pin = self._pin
        Q = self._check_Q(q)
        h = np.array(
            [
                pin.computeGeneralizedGravity(self.model, self.data, self.config(q))
                for q in Q
            ]
        ).reshape(Q.shape)
        return (h, np.zeros_like(h)) if return_std else h

    def coriolis(self, q, qd, return_std=False) -> np.ndarray:
        """Centripetal and Coriolis torques ``C(q, qd) qd``.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians), one row per sample.
        qd : array-like of the shape of ``q``
            Joint velocities (radians per second).
        return_std : bool, default=False
            Also return zeros as their standard deviations (as
            :meth:`gravity`).

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            Centripetal and Coriolis torques (N m).
        tau_std : ndarray of the same shape
            Zeros; only if ``return_std``.
        """
        pin = self._pin
        Q, Qd = self._check_Q(q), self._check_Q(qd, "qd")
        nle = np.array(
            [
                pin.nonLinearEffects(self.model, self.data, self.config(q), v)
                for q, v in zip(Q, Qd)
            ]
        ).reshape(Q.shape)
        c = nle - self.gravity(Q)
        return (c, np.zeros_like(c)) if return_std else c

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """Joint accelerations under applied torques (Pinocchio's ABA, the
        armature and the friction torques included).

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
            Joint accelerations (radians per second squared): the ``qdd`` for
            which :meth:`inverse_dynamics` gives ``tau``.
        """
        pin = self._pin
        (Q, Qd, T), single = self._states(q, qd, tau, names=("q", "qd", "tau"))
        T = T - self.friction_torque(Qd)
        qdd = np.array(
            [
                pin.aba(self.model, self.data, self.config(a), v, t)
                for a, v, t in zip(Q, Qd, T)
            ]
        ).reshape(Q.shape)
        return qdd[0] if single else qdd

    def _require(self, term):  # the robot has every term
        """Every term is there (the shared energies ask)."""

    def _potential(self, q):
        """Pinocchio's potential energy of the links at validated angles."""
        pin = self._pin
        return np.array(
            [
                pin.computePotentialEnergy(self.model, self.data, self.config(a))
                for a in q
            ]
        )

    # ------------------------------------------------------------ kinematics
    def frame_id(self, frame=None) -> int:
        """Index in ``model.frames`` of the frame named ``frame``.

        Parameters
        ----------
        frame : str, optional
            Frame name; default ``end_frame``.

        Returns
        -------
        frame_id : int
            The index of the frame of that name (its BODY frame when there
            are several).

        Raises
        ------
        ValueError
            If the model has no frame of that name.
        """
        frame = self.end_frame if frame is None else frame
        ids = [i for i, f in enumerate(self.model.frames) if f.name == frame]
        if not ids:
            names = sorted({f.name for f in self.model.frames})
            raise ValueError(f"{self.name} has no frame {frame!r}; frames: {names}.")
        body = [i for i in ids if self.model.frames[i].type == self._pin.FrameType.BODY]
        return (body or ids)[0]

    def forward_kinematics(self, q, frame=None, *, rotation=False):
        """World position (and rotation) of ``frame`` (default the end frame).

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians), one row per sample.
        frame : str, optional
            Frame name; default ``end_frame``.
        rotation : bool, default=False
            Also return the frame's rotation matrices.

        Returns
        -------
        P : ndarray of shape (n_samples, 3)
            Position of the frame's origin in the world frame (metres).
        R : ndarray of shape (n_samples, 3, 3)
            Rotation of the frame in the world frame. Only with
            ``rotation=True``.
        """
        pin = self._pin
        Q = self._check_Q(q)
        fid = self.frame_id(frame)
        P = np.empty((Q.shape[0], 3))
        R = np.empty((Q.shape[0], 3, 3))
        for s, q in enumerate(Q):
            pin.framesForwardKinematics(self.model, self.data, self.config(q))
            M = self.data.oMf[fid]
            P[s], R[s] = M.translation, M.rotation
        return (P, R) if rotation else P

    def frame_jacobian(self, q, frame=None) -> np.ndarray:
        """Jacobian of ``frame`` in the world-aligned frame.

        Parameters
        ----------
        q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians), one row per sample.
        frame : str, optional
            Frame name; default ``end_frame``.

        Returns
        -------
        J : ndarray of shape (n_samples, 6, n_joints)
            The frame's Jacobian at its origin, in axes aligned with the world
            frame: the three linear-velocity rows first (metres per radian),
            then the three angular-velocity rows.
        """
        pin = self._pin
        Q = self._check_Q(q)
        fid = self.frame_id(frame)
        out = np.empty((Q.shape[0], 6, self.n_joints))
        for s, q in enumerate(Q):
            out[s] = pin.computeFrameJacobian(
                self.model, self.data, self.config(q), fid, pin.LOCAL_WORLD_ALIGNED
            )
        return out
