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
from sklearn.utils.validation import check_is_fitted

from .._warnings import warn_user
from .evaluator import ChainRNEAEvaluator, ChainTorqueEvaluator
from .newton_euler import joint_placements
from .physical import body_parameters, link_bodies, pseudo_inertia

__all__ = [
    "ChainExportMixin",
    "base_rotation",
    "chain_pinocchio",
    "chain_urdf",
    "joint_terms",
]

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
    start = model._term_blocks()
    R = model.transmission_
    RR = np.eye(n) if R is None else R
    coupled = R is not None and np.any(np.abs(RR - np.diag(np.diag(RR))) > 0)

    def block(name):
        return model.coef_[start[name] : start[name] + n]

    def at_joints(v):
        return np.diag(RR.T @ np.diag(v) @ RR).copy()

    armature = at_joints(block("armature")) if "armature" in start else np.zeros(n)
    damping, friction = np.zeros(n), np.zeros(n)
    if "viscous" in start:
        damping = at_joints(block("viscous"))
        friction = np.abs(RR).T @ (0.5 * (block("coulomb+") - block("coulomb-")))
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
    check_rigid_form(model.coef_[: 10 * n])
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


def check_rigid_form(params):
    """Raise where a link's ten parameters have no form (mass, centre of
    mass, inertia about it) that Pinocchio or a URDF can hold: a link of
    (near) zero mass with a nonzero first moment, which only an
    unconstrained fit has."""
    p = np.asarray(params).reshape(-1, 10)
    back = body_parameters(*link_bodies(p.reshape(-1)))
    bad = ~np.all(np.isclose(back, p, rtol=1e-8, atol=1e-10 * np.abs(p).max()), axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"link {k}'s inertial parameters (mass {p[k, 0]:.3g} kg, first "
            f"moment {np.round(p[k, 1:4], 4).tolist()} kg m) have no rigid-body "
            "form that Pinocchio or a URDF can hold; fit with physical=True "
            "(the default) to export the model."
        )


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
    check_rigid_form(model.coef_[: 10 * n])
    params = model.coef_[: 10 * n].reshape(n, 10)
    parent = 0
    for k in range(n):
        joint = out.addJoint(
            parent, pin.JointModelRZ(), pin.SE3(Rj[k], pj[k]), f"joint_{k}"
        )
        inertia = pin.Inertia.FromDynamicParameters(params[k])
        out.appendBodyToJoint(joint, inertia, pin.SE3.Identity())
        parent = joint
    armature, damping, friction, _ = joint_terms(model)
    out.armature = armature
    out.damping = damping
    out.friction = friction
    return out


class ChainExportMixin:
    """``fast_predictor``, ``to_pinocchio`` and ``to_urdf`` of a fitted
    :class:`~sklearn_kbm.KBMChainDynamics`."""

    def fast_predictor(self, backend="auto"):
        """The control-rate evaluator of this model.

        Parameters
        ----------
        backend : {"auto", "pinocchio", "python"}, default="auto"
            ``"pinocchio"``: Pinocchio's RNEA on the exported model
            (:meth:`to_pinocchio`) plus the friction terms; ``"python"``:
            Newton-Euler on Python floats (no dependency); ``"auto"``:
            Pinocchio where it is installed and the model has a rigid-body
            form (always with ``physical=True``; an unconstrained fit's link
            of near-zero mass may not).

        Returns
        -------
        evaluator : ChainRNEAEvaluator or ChainTorqueEvaluator
            ``evaluator(q, qd, qdd)``: the torques of one sample, without
            validation (a snapshot of the fitted model).
        """
        if backend not in ("auto", "pinocchio", "python"):
            raise ValueError(
                f"backend must be 'auto', 'pinocchio' or 'python'; got {backend!r}."
            )
        if backend == "auto":
            try:
                import pinocchio  # noqa: F401
            except ImportError:  # pragma: no cover - pinocchio is a dependency
                backend = "python"
            else:
                try:
                    return ChainRNEAEvaluator(self)
                except ValueError:  # no rigid-body form: the float path
                    backend = "python"
        if backend == "pinocchio":
            return ChainRNEAEvaluator(self)
        return ChainTorqueEvaluator(self)

    def to_pinocchio(self):
        """The learned arm as a Pinocchio model.

        Joint 0 is placed so that the learned gravity points along the
        world's ``-z`` (``model.gravity``: ``gravity_magnitude``); the links
        carry the learned inertial parameters, ``model.armature`` the
        armature (the diagonal of ``R^T J R`` with a coupled transmission),
        ``model.damping`` and ``model.friction`` the viscous and Coulomb
        levels. With ``physical=True`` every link is a rigid body.

        Returns
        -------
        model : pinocchio.Model
            Its ``rnea``, ``aba`` and ``crba`` are the chain's rigid-body
            torques (armature included), forward dynamics and ``M(q)``.
        """
        check_is_fitted(self)
        return chain_pinocchio(self)

    def to_urdf(self, path=None, *, name="kbm_chain"):
        """The learned arm as a URDF.

        Links with the learned masses, centres of mass and inertias; revolute
        joints about each joint frame's ``z`` with the learned placements
        (the base turned so that gravity points along ``-z``); ``<dynamics
        damping friction>`` from the viscous and Coulomb levels. URDF has no
        rotor inertia: the armature is in a comment at the top (set it as
        MuJoCo's ``dof_armature`` or Pinocchio's ``model.armature``). The
        joint limits are wide placeholders (+-2 pi): the chain has none.

        Parameters
        ----------
        path : str or path-like, optional
            Where to write it; None only returns the text.
        name : str, default="kbm_chain"
            The robot's name.

        Returns
        -------
        urdf : str
            The URDF text.
        """
        check_is_fitted(self)
        if self.physical is False and not self._is_physical():
            warn_user(
                "the model was fitted with physical=False and some link is "
                "no rigid body (mass <= 0 or a pseudo-inertia not positive "
                "definite): simulators may refuse this URDF; fit with "
                "physical=True."
            )
        text = chain_urdf(self, name=name)
        if path is not None:
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
        return text

    def _is_physical(self):
        J = pseudo_inertia(self.coef_[: 10 * self.n_joints_])
        return bool(np.all(np.linalg.eigvalsh(J)[:, 0] > 0))
