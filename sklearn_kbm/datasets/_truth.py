"""The exact Lagrangian parameters of a rigid-body arm in the Fourier basis.

A serial chain of revolute joints has an inertia matrix whose entry
``M_ab(q)`` is a trigonometric polynomial of order at most 2 in each of the
joints ``a+1 .. n-1`` and a potential of order at most 1 in each joint: both
lie in the span of the Lagrangian structure's Fourier basis (user guide,
"The Lagrangian structure"). Sampled on the grid of 5 (``M``) or 3 (``V``)
equally spaced angles per joint, the basis is square and invertible per
joint, so the coefficients come exactly (to rounding) from the samples: a
truth to test fits against and to count how many coefficients an arm needs.
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["lagrangian_parameters"]


def _per_joint_inverse(order: int) -> np.ndarray:
    """Inverse of the per-joint Fourier basis ``1, cos, sin[, cos 2, sin 2]``
    evaluated at ``2 order + 1`` equally spaced angles."""
    k = 2 * order + 1
    grid = 2 * np.pi * np.arange(k) / k
    cols = [np.ones(k)]
    for o in range(1, order + 1):
        cols += [np.cos(o * grid), np.sin(o * grid)]
    return np.linalg.inv(np.stack(cols, axis=1)), grid


def _coefficients(values: np.ndarray, inv: np.ndarray, n_axes: int) -> np.ndarray:
    """Tensor coefficients of samples on the grid (joint 0 the slowest axis)."""
    c = values.reshape((inv.shape[0],) * n_axes)
    for ax in range(n_axes):
        c = np.moveaxis(np.tensordot(inv, c, axes=([1], [ax])), 0, ax)
    return c.ravel()


def lagrangian_parameters(robot) -> np.ndarray:
    """The exact parameters ``theta`` of a robot's Lagrangian model.

    For ``KBMInverseDynamics(structure="lagrangian", basis="fourier")`` with
    ``center=0`` and no friction terms: the blocks ``M_ab`` then the potential,
    in the layout of the fitted model's ``layout_`` (``coef_`` of an exact fit
    equals it).

    Parameters
    ----------
    robot : Robot
        A serial revolute arm (:func:`load_robot`); its friction is not part
        of ``theta``.

    Returns
    -------
    theta : ndarray of shape (n_params,)
        ``M_ab`` from the inertia matrix on a grid of ``5^(n-1-a)`` angles,
        the potential from the generalised gravity's potential energy on
        ``3^n`` angles (its constant dropped).

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm.datasets import lagrangian_parameters, load_robot
    >>> theta = lagrangian_parameters(load_robot("puma560", n_joints=3))
    >>> theta.shape, int(np.sum(np.abs(theta) > 1e-10))
    ((112,), 36)
    """
    from .._lagrangian import LagrangianLayout

    pin = robot._pin
    n = robot.n_joints
    layout = LagrangianLayout(n)
    theta = np.zeros(layout.n_params)
    inv4, grid4 = _per_joint_inverse(2)
    for a in range(n):
        k = n - 1 - a
        Q = np.zeros((5**k, n))
        if k:
            Q[:, a + 1 :] = np.array(list(itertools.product(grid4, repeat=k)))
        M = robot.inertia_matrix(Q)
        for a2, b, start, stop in layout.pairs:
            if a2 == a:
                theta[start:stop] = _coefficients(M[:, a, b], inv4, k)
    inv2, grid2 = _per_joint_inverse(1)
    Q = np.array(list(itertools.product(grid2, repeat=n)))
    V = np.array(
        [
            pin.computePotentialEnergy(robot.model, robot.data, robot.config(q))
            for q in Q
        ]
    )
    start, stop = layout.gravity
    theta[start:stop] = _coefficients(V, inv2, n)[1:]
    return theta
