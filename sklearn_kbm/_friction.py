"""Coulomb friction columns: the sign of the velocity, or a smooth version.

A model with Coulomb friction has two levels per joint, ``c+`` while the
joint turns forwards and ``c-`` backwards: ``c+ s+(qd) + c- s-(qd)``. With
``coulomb_velocity = 0`` the switches are the indicators ``s+ = [qd > 0]``,
``s- = [qd < 0]``; with a velocity scale ``v > 0`` they are smooth,
``s+- = (1 +- tanh(qd / v)) / 2``: measured velocities are noisy, and near
zero their sign flips at random while the friction of a real joint changes
smoothly. The smooth switches always add up to 1, so ``(c+ + c-) / 2`` is a
constant torque offset per joint. Every design and evaluator takes its
columns from here.

With a transmission ``R`` (``q_motor = R q``) friction acts at the motors:
the columns are functions of the motor velocities ``u = R qd``, and motor
``k``'s friction torque ``f_k(u_k)`` reaches joint ``i`` as ``R[k, i]
f_k(u_k)`` (the torque ``R^T f``). A motor that turns with two joints (a
coupled wrist) then brakes both with the sign of its own velocity.

A Stribeck term (``stribeck_velocity = v_s``) adds two more levels per joint
or motor, ``d+ s+(u) g(u) + d- s-(u) g(u)`` with ``g(u) = exp(-(u / v_s)^2)``:
the friction's excess near standstill over its Coulomb level (break-away
friction), which fades with speed.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "FRICTION_TERMS",
    "check_transmission",
    "friction_terms",
    "coulomb_columns",
    "coulomb_odd_even",
    "motor_velocities",
    "stribeck_factor",
]


#: ``friction=`` of the torque models -> its friction terms
FRICTION_TERMS = {
    False: (),
    True: ("viscous", "coulomb"),
    "viscous": ("viscous",),
    "coulomb": ("coulomb",),
}


def friction_terms(
    friction, *, stribeck_velocity=None, transmission=None, allowed="friction=True"
) -> tuple:
    """The friction terms of ``friction=`` (with ``"stribeck"`` where
    ``stribeck_velocity`` is set), or the error every torque model gives for
    options that need friction.

    Parameters
    ----------
    friction : bool or {"viscous", "coulomb"}
        The model's ``friction``.
    stribeck_velocity : float or None, default=None
        The Stribeck levels' velocity scale; they need the Coulomb term.
    transmission : array-like or None, default=None
        A transmission moves the friction to the motors; it needs a term.
    allowed : str, default="friction=True"
        The values that would do, as the error names them.

    Returns
    -------
    terms : tuple of str
        In the canonical order.
    """
    terms = FRICTION_TERMS[friction]
    if stribeck_velocity is not None:
        if "coulomb" not in terms:
            raise ValueError(
                "stribeck_velocity adds Stribeck levels to the Coulomb friction "
                f"and needs {allowed}; got friction={friction!r}."
            )
        terms += ("stribeck",)
    if transmission is not None and not terms:
        raise ValueError(
            "transmission moves the friction terms to the motors and needs "
            f"friction=True or another friction term; got friction={friction!r}."
        )
    return terms


def stribeck_factor(u: np.ndarray, velocity: float) -> np.ndarray:
    """``g(u) = exp(-(u / v_s)^2)``: the Stribeck columns are ``s+- g``."""
    return np.exp(-np.square(np.asarray(u, dtype=float) / velocity))


def check_transmission(transmission, n: int, *, what: str = "the model"):
    """``R`` of shape ``(n, n)`` (float; a 1-D ``transmission`` is its
    diagonal), or None."""
    if transmission is None:
        return None
    R = np.asarray(transmission, dtype=float)
    R = np.diag(R) if R.ndim == 1 else R
    if R.shape != (n, n) or not np.all(np.isfinite(R)):
        raise ValueError(
            f"transmission has shape {np.shape(transmission)}; {what} has {n} "
            f"joints: give {n} finite reduction ratios or the ({n}, {n}) matrix "
            "R with q_motor = R q."
        )
    return R


def motor_velocities(qd: np.ndarray, transmission=None) -> np.ndarray:
    """``u = R qd`` for rows (or one vector) of joint velocities ``qd``;
    ``qd`` itself without a transmission."""
    return qd if transmission is None else qd @ transmission.T


def coulomb_columns(qd: np.ndarray, velocity: float = 0.0):
    """``(s+, s-)``: the two Coulomb columns of velocities ``qd`` (float arrays)."""
    if velocity > 0:
        t = np.tanh(np.asarray(qd, dtype=float) / velocity)
        return 0.5 * (1.0 + t), 0.5 * (1.0 - t)
    return (qd > 0).astype(float), (qd < 0).astype(float)


def coulomb_odd_even(qd: np.ndarray, velocity: float = 0.0, out=None):
    """``(s+ - s-, s+ + s-)``: the odd and even parts of the two columns
    (``sign(qd)`` and ``sign(qd)^2``, or ``tanh(qd / v)`` and 1), which the
    evaluators weight by ``(c+ - c-) / 2`` and ``(c+ + c-) / 2``. ``out``:
    an array of shape ``(2,) + qd.shape`` to fill."""
    if out is None:
        out = np.empty((2,) + np.shape(qd))
    if velocity > 0:
        np.divide(qd, velocity, out=out[0])
        np.tanh(out[0], out=out[0])
        out[1] = 1.0
    else:
        np.sign(qd, out=out[0])
        np.multiply(out[0], out[0], out=out[1])
    return out
