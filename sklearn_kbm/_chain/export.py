"""A fitted chain as a robot model: URDF text and a Pinocchio model.

The chain's frame of joint 0 has gravity learned as a direction; the exported
base turns it onto ``-z`` (a rotation about gravity, the base's yaw, is not
observable from torques: the one chosen here is the shortest turn). Each
joint's fixed placement is its modified Denavit-Hartenberg transform, each
link carries its learned mass, centre of mass and inertia about it. URDF has
no rotor inertia: the armature is Pinocchio's ``model.armature`` and MuJoCo's
``dof_armature``; :func:`chain_urdf` records it in a comment. Pinocchio is
imported by :func:`chain_pinocchio` only.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from .newton_euler import joint_placements
from .physical import link_bodies

__all__ = ["base_rotation", "chain_pinocchio", "chain_urdf", "joint_terms"]

#: The joint limits written into a URDF (the chain has none): wide enough
#: that no simulator clamps a trajectory.
URDF_ANGLE_LIMIT = 2 * np.pi
URDF_EFFORT_LIMIT = 1e4
URDF_VELOCITY_LIMIT = 1e3


def base_rotation(gravity) -> np.ndarray:
    """The rotation that takes ``gravity`` (in the frame of joint 0) onto
    ``-z``: the placement of joint 0 in the exported world frame."""
    g = np.asarray(gravity, dtype=float)
    norm = np.linalg.norm(g)
    if norm == 0:
        return np.eye(3)
    u, t = g / norm, np.array([0.0, 0.0, -1.0])
    v, c = np.cross(u, t), float(u @ t)
    if c < -1 + 1e-12:  # gravity along +z: half a turn about x
        return np.diag([1.0, -1.0, -1.0])
    V = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + V + V @ V / (1 + c)


def joint_terms(model):
    """``(armature, damping, friction, coupled)``: the armature and viscous
    friction at the joints, ``(n_joints,)`` each (the diagonal of ``R^T J R``
    and ``R^T V R`` with a transmission ``R``), the Coulomb level ``(c+ -
    c-) / 2`` (through ``|R|^T``), zeros where the model has none; and
    whether a coupled transmission left off-diagonal terms out."""
    n = model.n_joints_
    rest = model.coef_[10 * n :].reshape(-1, n) if model.coef_.size > 10 * n else []
    rest = list(rest)
    R = model.transmission_
    RR = np.eye(n) if R is None else R
    coupled = R is not None and np.any(np.abs(RR - np.diag(np.diag(RR))) > 0)

    def at_joints(v):
        return np.diag(RR.T @ np.diag(v) @ RR).copy()

    armature = at_joints(rest.pop(0)) if model.armature else np.zeros(n)
    damping, friction = np.zeros(n), np.zeros(n)
    if model.friction:
        viscous, up, down = rest[:3]
        damping = at_joints(viscous)
        friction = np.abs(RR).T @ (0.5 * (up - down))
    return armature, damping, friction, coupled


def _rpy(R) -> np.ndarray:
    """URDF's roll, pitch, yaw of a rotation ``R = Rz(y) Ry(p) Rx(r)``."""
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if abs(np.cos(pitch)) < 1e-12:  # gimbal lock: put the turn in roll
        return np.array([np.arctan2(-R[1, 2], R[1, 1]), pitch, 0.0])
    return np.array([np.arctan2(R[2, 1], R[2, 2]), pitch, np.arctan2(R[1, 0], R[0, 0])])


def _num(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def chain_urdf(model, *, name="kbm_chain") -> str:
    """The URDF text of a fitted chain (see the module docstring)."""
    n = model.n_joints_
    Rj, pj = joint_placements(model.geometry_, n)
    Rj[0] = base_rotation(model.gravity_vector_)
    mass, com, inertia = link_bodies(model.coef_[: 10 * n])
    armature, damping, friction, _ = joint_terms(model)
    robot = ET.Element("robot", name=name)
    robot.append(
        ET.Comment(
            f" learned by sklearn_kbm.KBMChainDynamics; gravity "
            f"{model.gravity_magnitude!r} m/s^2 along -z; armature (rotor "
            f"inertia at the joints, kg m^2; URDF has no field for it): "
            f"{_num(armature)} "
        )
    )
    ET.SubElement(robot, "link", name="base_link")
    parent = "base_link"
    for k in range(n):
        link = ET.SubElement(robot, "link", name=f"link_{k}")
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_num(com[k]), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(float(mass[k])))
        I = inertia[k]
        ET.SubElement(
            inertial,
            "inertia",
            ixx=repr(float(I[0, 0])),
            ixy=repr(float(I[0, 1])),
            ixz=repr(float(I[0, 2])),
            iyy=repr(float(I[1, 1])),
            iyz=repr(float(I[1, 2])),
            izz=repr(float(I[2, 2])),
        )
        joint = ET.SubElement(robot, "joint", name=f"joint_{k}", type="revolute")
        ET.SubElement(joint, "origin", xyz=_num(pj[k]), rpy=_num(_rpy(Rj[k])))
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=f"link_{k}")
        ET.SubElement(joint, "axis", xyz="0 0 1")
        ET.SubElement(
            joint,
            "limit",
            lower=repr(-URDF_ANGLE_LIMIT),
            upper=repr(URDF_ANGLE_LIMIT),
            effort=repr(URDF_EFFORT_LIMIT),
            velocity=repr(URDF_VELOCITY_LIMIT),
        )
        ET.SubElement(
            joint,
            "dynamics",
            damping=repr(float(damping[k])),
            friction=repr(float(friction[k])),
        )
        parent = f"link_{k}"
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def chain_pinocchio(model):
    """A ``pinocchio.Model`` of a fitted chain, armature in ``model.armature``
    (the diagonal of ``R^T J R`` with a coupled transmission)."""
    import pinocchio as pin

    n = model.n_joints_
    Rj, pj = joint_placements(model.geometry_, n)
    Rj[0] = base_rotation(model.gravity_vector_)
    out = pin.Model()
    out.name = "kbm_chain"
    out.gravity = pin.Motion(
        np.array([0.0, 0.0, -model.gravity_magnitude]), np.zeros(3)
    )
    params = model.coef_[: 10 * n].reshape(n, 10)
    parent = 0
    for k in range(n):
        joint = out.addJoint(
            parent, pin.JointModelRZ(), pin.SE3(Rj[k], pj[k]), f"joint_{k}"
        )
        out.appendBodyToJoint(
            joint, pin.Inertia.FromDynamicParameters(params[k]), pin.SE3.Identity()
        )
        parent = joint
    armature, damping, friction, _ = joint_terms(model)
    out.armature = armature
    out.damping = damping
    out.friction = friction
    return out
