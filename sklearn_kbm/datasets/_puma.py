"""The PUMA 560 of the Robotics Toolbox as a Pinocchio model (standard DH)."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np

__all__ = ["load_puma560_data", "build_puma560_model"]


def load_puma560_data() -> dict:
    """The package's copy of ``puma560.json`` (DH, masses, inertias, drive data)."""
    text = (
        resources.files("sklearn_kbm.datasets")
        .joinpath("data/puma560.json")
        .read_text()
    )
    return json.loads(text)


def _dh_placement(pin, d, a, alpha):
    """``Tz(d) Tx(a) Rx(alpha)`` as an SE3."""
    R = np.array(
        [
            [1.0, 0.0, 0.0],
            [0.0, np.cos(alpha), -np.sin(alpha)],
            [0.0, np.sin(alpha), np.cos(alpha)],
        ]
    )
    return pin.SE3(R, np.array([a, 0.0, d]))


def _rz(pin, angle):
    c, s = np.cos(angle), np.sin(angle)
    return pin.SE3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.zeros(3))


def build_puma560_model(data: dict | None = None):
    """Pinocchio model of the 6-joint PUMA 560 from its standard DH table.

    Joint ``i`` turns about the z axis of DH frame ``i-1``; the body of link
    ``i`` (mass, centre of mass and inertia about it, all given in DH frame
    ``i``) is attached to joint ``i`` through ``Tz(d_i) Tx(a_i) Rx(alpha_i)``.
    BODY frames ``link1`` ... ``link6`` are the DH frames. Returns the model
    and the drive parameters ``(G, Jm, B, Tc)`` as arrays.
    """
    import pinocchio as pin

    data = load_puma560_data() if data is None else data
    links = data["links"]
    model = pin.Model()
    model.name = "puma560"
    model.gravity.linear = np.asarray(data["conventions"]["gravity"], dtype=float)
    parent = 0
    placement = pin.SE3.Identity()
    for i, link in enumerate(links, start=1):
        joint_placement = placement * _rz(pin, link["offset"])
        jid = model.addJoint(parent, pin.JointModelRZ(), joint_placement, f"joint{i}")
        lo, hi = link["qlim"]
        model.lowerPositionLimit[jid - 1] = lo - link["offset"]
        model.upperPositionLimit[jid - 1] = hi - link["offset"]
        X = _dh_placement(pin, link["d"], link["a"], link["alpha"])
        inertia = pin.Inertia(
            float(link["mass"]),
            np.asarray(link["com"], dtype=float),
            np.asarray(link["inertia_about_com"], dtype=float),
        )
        model.appendBodyToJoint(jid, X.act(inertia), pin.SE3.Identity())
        fid = model.addJointFrame(jid, -1)
        model.addFrame(pin.Frame(f"link{i}", jid, fid, X, pin.FrameType.BODY))
        parent, placement = jid, X
    G = np.array([lk["gear_ratio_G"] for lk in links])
    Jm = np.array([lk["motor_inertia_Jm"] for lk in links])
    B = np.array([lk["viscous_friction_B"] for lk in links])
    Tc = np.array([lk["coulomb_friction_Tc"] for lk in links])
    return model, (G, Jm, B, Tc)
