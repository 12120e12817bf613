"""Regenerate ``puma560_rtb_reference.npz`` with the Robotics Toolbox for Python.

Not run by the tests: the tests read the committed file. Run it in an
environment with ``pip install roboticstoolbox-python`` (version used: see the
file's ``rtb_version`` entry). The toolbox's PUMA 560 is the model the paper
used (through the MATLAB toolbox); its torques are the independent truth that
``load_robot("puma560")`` is checked against.
"""

import copy

import numpy as np
import roboticstoolbox as rtb


def variant(robot, *, armature, friction):
    r = copy.deepcopy(robot)
    if not friction:
        r = r.nofriction(coulomb=True, viscous=True)
    if not armature:
        for link in r.links:
            link.Jm = 0.0
    return r


def main():
    puma = rtb.models.DH.Puma560()
    rng = np.random.default_rng(0)
    m = 50
    q = rng.uniform(-np.pi, np.pi, (m, 6))
    qd = rng.uniform(-2, 2, (m, 6))
    qdd = rng.uniform(-3, 3, (m, 6))
    out = {"q": q, "qd": qd, "qdd": qdd, "rtb_version": rtb.__version__}
    for arm in (False, True):
        for fr in (False, True):
            r = variant(puma, armature=arm, friction=fr)
            tau = np.array([r.rne(q[i], qd[i], qdd[i]) for i in range(m)])
            out[f"tau_armature{int(arm)}_friction{int(fr)}"] = tau
    r = variant(puma, armature=False, friction=False)
    out["M"] = np.array([r.inertia(q[i]) for i in range(m)])
    out["g"] = np.array([r.gravload(q[i]) for i in range(m)])
    for name in ("qz", "qr", "qn"):
        out[f"g_{name}"] = r.gravload(getattr(puma, name))
    np.savez_compressed("puma560_rtb_reference.npz", **out)


if __name__ == "__main__":
    main()
