"""The arms :func:`load_robot` knows: the PUMA 560 from its Robotics Toolbox
parameters and the serial arms of example-robot-data's URDFs, checked to be
serial revolute chains."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ._robot import Robot

__all__ = ["example_robot_data_dir", "last_link_frame", "list_robots", "load_robot"]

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
