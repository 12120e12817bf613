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
"""

from __future__ import annotations

import numpy as np

__all__ = ["coulomb_columns", "coulomb_odd_even"]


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
