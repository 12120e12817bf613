"""Robot: a serial revolute arm on Pinocchio, with vectorised dynamics and kinematics.

(Over 500 lines: the Robot class and its two loaders, the PUMA 560 from its
Robotics Toolbox parameters and the URDF arms of example-robot-data, share the
checks of a serial revolute chain; splitting them would scatter those.)
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np

__all__ = ["Robot", "load_robot", "list_robots", "example_robot_data_dir"]

# name -> (URDF path under example-robot-data's robots/, joints that are not
# part of the arm (grippers), end frame)
_ERD_ARMS = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", (), "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", (), "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", (), "tool0"),
    "panda": (
        "panda_description/urdf/panda.urdf",
        ("panda_finger_joint1", "panda_finger_joint2"),
        "panda_hand_tcp",
    ),
    "z1": ("z1_description/urdf/z1.urdf", ("jointGripper",), "gripperStator"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", (), "link_eef"),
    "so101": ("so_arm_description/urdf/so101.urdf", ("gripper",), "gripper_frame_link"),
    "kinova": (
        "kinova_description/robots/kinova.urdf",
        (),
        "j2s6s200_end_effector",
    ),
    "talos_left_arm": (
        "talos_data/robots/talos_left_arm.urdf",
        ("gripper_left_joint",),
        "arm_left_7_link",
    ),
    # the left arm of the two-armed Baxter: head, grippers and right arm locked
    "baxter_left_arm": (
        "baxter_description/urdf/baxter.urdf",
        (
            "head_pan",
            "l_gripper_l_finger_joint",
            "l_gripper_r_finger_joint",
            *(f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")),
            "r_gripper_l_finger_joint",
            "r_gripper_r_finger_joint",
        ),
        "left_gripper",
    ),
    "double_pendulum": (
        "double_pendulum_description/urdf/double_pendulum.urdf",
        (),
        "link2",
    ),
}

_REVOLUTE = ("JointModelR", "JointModelRevoluteUnaligned")


def list_robots() -> list[str]:
    """Names accepted by :func:`load_robot`.

    Returns
    -------
    names : list of str
        ``"puma560"`` first, then the serial arms of example-robot-data in
        alphabetical order.
    """
    return ["puma560", *sorted(_ERD_ARMS)]


def example_robot_data_dir() -> Path:
    """Folder of the URDFs of the installed example-robot-data.

    The folder ``.../cmeel.prefix/share/example-robot-data/robots`` (or
    ``.../share/example-robot-data/robots``) next to the installed Pinocchio;
    the environment variable ``EXAMPLE_ROBOT_DATA_MODEL_DIR``, when set to an
    existing folder, takes precedence. Its 6.x releases ship URDFs only.

    Returns
    -------
    path : pathlib.Path
        The ``robots`` folder.

    Raises
    ------
    FileNotFoundError
        If no such folder exists.
    """
    import pinocchio

    candidates = []
    for base in {Path(pinocchio.__file__).resolve().parents[i] for i in (3, 4, 5)}:
        candidates.append(
            base / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        )
        candidates.append(base / "share" / "example-robot-data" / "robots")
    env = os.environ.get("EXAMPLE_ROBOT_DATA_MODEL_DIR")
    if env:
        candidates.insert(0, Path(env))
    for c in candidates:
        if c.is_dir():
            return c
    raise FileNotFoundError(
        "example-robot-data's robots/ folder was not found; install it with "
        "`pip install example-robot-data` or set EXAMPLE_ROBOT_DATA_MODEL_DIR."
    )


class Robot:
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

    def _check_Q(self, Q):
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if Q.shape[1] != self.n_joints:
            raise ValueError(
                f"Q has {Q.shape[1]} columns; {self.name} has {self.n_joints} joints."
            )
        return Q

    def friction_torque(self, Qd) -> np.ndarray:
        """Joint-side friction torques ``viscous * qd + coulomb(sign(qd))``.

        The same name as the learned models'
        :meth:`~sklearn_kbm.KBMInverseDynamics.friction_torque` (``friction``
        is their parameter).

        Parameters
        ----------
        Qd : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint velocities (radians per second), one row per sample.

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            Friction torques (N m): ``coulomb[:, 0]`` where ``qd > 0``,
            ``coulomb[:, 1]`` where ``qd < 0`` and none at rest, plus the
            viscous part.
        """
        Qd = self._check_Q(Qd)
        coul = np.where(
            Qd > 0, self.coulomb[:, 0], np.where(Qd < 0, self.coulomb[:, 1], 0.0)
        )
        return self.viscous * Qd + coul

    def friction(self, Qd) -> np.ndarray:
        """Deprecated name of :meth:`friction_torque` (removed in 0.3).

        Parameters
        ----------
        Qd : array-like of shape (n_samples, n_joints) or (n_joints,)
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
        return self.friction_torque(Qd)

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

    def inertia_matrix(self, Q) -> np.ndarray:
        """Joint-space inertia matrices ``M(q)`` (CRBA, armature included).

        Parameters
        ----------
        Q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians), one row per sample.

        Returns
        -------
        M : ndarray of shape (n_samples, n_joints, n_joints)
            The symmetric inertia matrix of each sample (kg m^2).
        """
        pin = self._pin
        Q = self._check_Q(Q)
        out = np.empty((Q.shape[0], self.n_joints, self.n_joints))
        for s in range(Q.shape[0]):
            M = pin.crba(self.model, self.data, self.config(Q[s]))
            out[s] = np.triu(M) + np.triu(M, 1).T
        return out

    def gravity(self, Q) -> np.ndarray:
        """Generalised gravity torques ``h(q)``.

        Parameters
        ----------
        Q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians), one row per sample.

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            Gravity torques (N m).
        """
        pin = self._pin
        Q = self._check_Q(Q)
        return np.array(
            [
                pin.computeGeneralizedGravity(self.model, self.data, self.config(q))
                for q in Q
            ]
        ).reshape(Q.shape)

    def coriolis(self, Q, Qd) -> np.ndarray:
        """Centripetal and Coriolis torques ``C(q, qd) qd``.

        Parameters
        ----------
        Q : array-like of shape (n_samples, n_joints) or (n_joints,)
            Joint angles (radians), one row per sample.
        Qd : array-like of the shape of ``Q``
            Joint velocities (radians per second).

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            Centripetal and Coriolis torques (N m).
        """
        pin = self._pin
        Q, Qd = self._check_Q(Q), self._check_Q(Qd)
        nle = np.array(
            [
                pin.nonLinearEffects(self.model, self.data, self.config(q), v)
                for q, v in zip(Q, Qd)
            ]
        ).reshape(Q.shape)
        return nle - self.gravity(Q)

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

    def forward_kinematics(self, Q, frame=None, *, rotation=False):
        """World position (and rotation) of ``frame`` (default the end frame).

        Parameters
        ----------
        Q : array-like of shape (n_samples, n_joints) or (n_joints,)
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
        Q = self._check_Q(Q)
        fid = self.frame_id(frame)
        P = np.empty((Q.shape[0], 3))
        R = np.empty((Q.shape[0], 3, 3))
        for s, q in enumerate(Q):
            pin.framesForwardKinematics(self.model, self.data, self.config(q))
            M = self.data.oMf[fid]
            P[s], R[s] = M.translation, M.rotation
        return (P, R) if rotation else P

    def frame_jacobian(self, Q, frame=None) -> np.ndarray:
        """Jacobian of ``frame`` in the world-aligned frame.

        Parameters
        ----------
        Q : array-like of shape (n_samples, n_joints) or (n_joints,)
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
        Q = self._check_Q(Q)
        fid = self.frame_id(frame)
        out = np.empty((Q.shape[0], 6, self.n_joints))
        for s, q in enumerate(Q):
            out[s] = pin.computeFrameJacobian(
                self.model, self.data, self.config(q), fid, pin.LOCAL_WORLD_ALIGNED
            )
        return out


def _check_serial_revolute(model, where):
    for i in range(1, model.njoints):
        short = model.joints[i].shortname()
        if not short.startswith(_REVOLUTE):
            raise ValueError(
                f"{where}: joint {model.names[i]!r} is {short}; only serial chains of "
                f"revolute joints are supported (drop or lock the others)."
            )
        if model.parents[i] != i - 1:
            raise ValueError(
                f"{where}: joint {model.names[i]!r} hangs from joint "
                f"{model.names[model.parents[i]]!r}, not from the previous one: "
                f"the model is not a serial chain."
            )


def load_robot(
    name_or_urdf: str,
    *,
    n_joints: int | None = None,
    payload: dict | None = None,
    armature: bool = False,
    friction: bool = False,
) -> Robot:
    """Load a serial revolute arm as a :class:`Robot`.

    Parameters
    ----------
    name_or_urdf : str
        ``"puma560"`` (the Robotics Toolbox model of the paper), a name from
        :func:`list_robots` (example-robot-data arms, gripper joints dropped),
        or the path of a URDF of a serial revolute chain.
    n_joints : int, optional
        Keep the first ``n_joints`` joints; the others are locked at zero and
        become a rigid part of the last kept link.
    payload : dict, optional
        ``dict(mass=..., com=[x, y, z], inertia=3x3 (optional, about the com))``
        rigidly attached to the last kept link, in that link's frame (for the
        PUMA its DH frame). The paper's tool: ``dict(mass=2.5, com=[0.2, 0, 0])``.
    armature : bool, default=False
        Add rotor inertia ``G^2 Jm`` (PUMA) or the URDF's armature.
    friction : bool, default=False
        Add joint-side viscous and Coulomb friction: the toolbox's
        ``G^2 B qd + |G| Tc`` for the PUMA, the URDF's damping and friction
        otherwise.

    Returns
    -------
    robot : Robot
        The arm on Pinocchio: inverse dynamics, inertia matrix, gravity,
        Coriolis, forward kinematics and Jacobians of its ``n_joints`` joints.

    Examples
    --------
    >>> from sklearn_kbm.datasets import load_robot
    >>> puma = load_robot("puma560", n_joints=4)
    >>> puma.n_joints, puma.joint_names
    (4, ['joint1', 'joint2', 'joint3', 'joint4'])
    """
    import pinocchio as pin

    locked_names = ()
    if name_or_urdf == "puma560":
        from ._puma import build_puma560_model

        full, (G, Jm, B, Tc) = build_puma560_model()
        name, end_frame = "puma560", "link6"
        arm = G**2 * Jm
        visc = G**2 * B
        coul = np.abs(G)[:, None] * Tc
    else:
        if name_or_urdf in _ERD_ARMS:
            rel, locked_names, end_frame = _ERD_ARMS[name_or_urdf]
            path = example_robot_data_dir() / rel
            name = name_or_urdf
        elif str(name_or_urdf).endswith(".urdf"):
            path, name, end_frame = Path(name_or_urdf), Path(name_or_urdf).stem, None
            if not path.is_file():
                raise FileNotFoundError(f"The URDF file {str(path)!r} does not exist.")
        else:
            raise ValueError(
                f"Unknown robot {name_or_urdf!r}: expected one of {list_robots()} "
                f"or the path of an existing .urdf file."
            )
        full = _build_from_urdf(pin, path)
        arm = np.array(full.armature, dtype=float)
        visc = np.array(full.damping, dtype=float)
        fr = np.array(full.friction, dtype=float)
        coul = np.c_[fr, -fr]
    # drop the named gripper joints (and any prismatic joint after the arm)
    lock = [full.getJointId(j) for j in locked_names if full.existJointName(j)]
    keep = [i for i in range(1, full.njoints) if i not in lock]
    # a non-revolute joint is allowed only at the end of the chain (a gripper)
    for pos, i in enumerate(keep):
        if not full.joints[i].shortname().startswith(_REVOLUTE):
            if any(
                full.joints[k].shortname().startswith(_REVOLUTE) for k in keep[pos:]
            ):
                raise ValueError(
                    f"{name}: joint {full.names[i]!r} ({full.joints[i].shortname()}) "
                    f"lies inside the chain; only revolute joints are supported."
                )
            lock.append(i)
    keep = [i for i in keep if i not in lock]
    n_avail = len(keep)
    if n_joints is not None:
        if not (1 <= int(n_joints) <= n_avail):
            raise ValueError(
                f"n_joints={n_joints} is out of range: {name} has {n_avail} "
                f"revolute joints (1 <= n_joints <= {n_avail})."
            )
        lock += keep[int(n_joints) :]
        keep = keep[: int(n_joints)]
    # velocity indices of the kept joints, for the drive parameters
    vidx = [full.joints[i].idx_v for i in keep]
    arm, visc, coul = arm[vidx], visc[vidx], coul[vidx]
    if lock:
        q_ref = pin.neutral(full)
        model = pin.buildReducedModel(full, sorted(set(lock)), q_ref)
    else:
        model = full
    _check_serial_revolute(model, name)
    if end_frame is None:
        end_frame = model.frames[len(model.frames) - 1].name
    model.armature[:] = arm if armature else 0.0
    if payload is not None:
        _attach_payload(pin, model, payload)
    return Robot(
        model,
        name=name,
        end_frame=end_frame,
        viscous=visc if friction else None,
        coulomb=coul if friction else None,
    )


def _build_from_urdf(pin, path):
    """``pin.buildModelFromUrdf`` with urdfdom's C++ messages kept off stderr:
    on failure they become part of the Python error."""
    import os
    import sys
    import tempfile

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as err:
        os.dup2(err.fileno(), 2)
        try:
            return pin.buildModelFromUrdf(str(path))
        except Exception as exc:
            os.dup2(saved, 2)
            err.seek(0)
            detail = err.read().decode(errors="replace").strip()
            raise ValueError(
                f"Could not read the URDF file {str(path)!r}: {exc}"
                + (f" (parser: {detail})" if detail else "")
            ) from None
        finally:
            os.dup2(saved, 2)
            os.close(saved)


def last_link_frame(model) -> int:
    """Index of the BODY frame of the last joint's own link."""
    import pinocchio as pin

    last = model.njoints - 1
    for fid, f in enumerate(model.frames):
        if f.parentJoint == last and f.type == pin.FrameType.BODY:
            return fid
    raise ValueError("the model has no BODY frame on its last joint")


def _attach_payload(pin, model, payload):
    try:
        mass = float(payload["mass"])
        com = np.asarray(payload.get("com", np.zeros(3)), dtype=float).reshape(3)
        inertia = np.asarray(payload.get("inertia", np.zeros((3, 3))), dtype=float)
        inertia = inertia.reshape(3, 3)
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(
            f"payload must be dict(mass=float, com=[x, y, z], inertia=3x3 optional); "
            f"got {payload!r}."
        ) from exc
    if mass < 0 or not np.isfinite(mass):
        raise ValueError(f"payload mass must be finite and >= 0; got {mass}.")
    fid = last_link_frame(model)
    frame = model.frames[fid]
    body = pin.Inertia(mass, com, inertia)
    jid = frame.parentJoint
    model.inertias[jid] = model.inertias[jid] + frame.placement.act(body)
