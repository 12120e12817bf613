"""The geometry refined under the physically consistent cost.

The geometry search minimises the unconstrained cost ``min_x ||A(theta) x -
b||^2``. On noisy data from a narrow range of angles the geometry is weakly
determined, and the search can end where only parameters that no body has
fit well (a twist of 0.17 rad, true 0, on two parallel axes of a 3-joint
PUMA 560 at 5 % noise on +-45 degrees: the consistent cost there is 3.8x
the unconstrained one). :func:`consistent_geometry` then descends the
consistent cost

.. math:: F(\\theta) = \\min_{x \\in C} \\lVert A(\\theta) x - b \\rVert^2

itself, ``C`` the physically consistent parameters. Its gradient is exact by
Danskin's theorem (the constraints do not depend on ``theta``): ``-2 V^T r``
with ``V = d(A x*)/d theta`` at the consistent ``x*`` and ``r`` its
residual. The Gauss-Newton matrix of the unconstrained variable projection
(``V`` projected off the design's range) stands in for the Hessian, with
Levenberg-Marquardt damping; every trial step is judged by ``F`` itself.
"""

from __future__ import annotations

import numpy as np

__all__ = ["consistent_geometry"]

#: Rejected trial steps (each a consistent solve) before the descent stops.
MAX_TRIALS = 8


def consistent_geometry(problem, theta, inner, *, max_iter=30, tol=1e-4, floor=0.0):
    """Levenberg-Marquardt on the consistent cost ``F(theta)``.

    Parameters
    ----------
    problem : ChainProblem
        The weighted chain problem.
    theta : ndarray of shape (n_geometry,)
        The start (the search's geometry).
    inner : callable
        ``inner(theta) -> (x, r)``: the consistent parameters at ``theta``
        and their weighted residual.
    max_iter : int, default=30
        Accepted steps at most.
    tol : float, default=1e-4
        Stop when an accepted step gains less than this share of ``F``.
    floor : float, default=0.0
        Stop once ``F`` is within ``tol`` of this (the unconstrained cost:
        no consistent fit does better at the search's geometry).

    Returns
    -------
    theta, x, r : ndarrays
        The refined geometry, its consistent parameters and residual.
    n_iter : int
        Accepted steps.
    """
    n = problem.n_joints
    free = np.flatnonzero(problem.free)
    x, r = inner(theta)
    f = float(r @ r)
    mu, n_iter = None, 0
    for _ in range(max_iter):
        if f <= (1 + tol) * floor:
            break
        _, _, U, _ = problem.solve(theta)
        V = problem.torque_jacobian(theta, x[: 10 * n])[:, free]
        grad = -2.0 * V.T @ r
        Vp = V - U @ (U.T @ V)
        H = 2.0 * Vp.T @ Vp
        diag = np.diag(H)
        D = np.maximum(diag, 1e-12 * diag.max(initial=0.0) + 1e-300)
        if mu is None:
            mu = 1e-3 * D.max()
        accepted = False
        for _ in range(MAX_TRIALS):
            try:
                step = np.linalg.solve(H + mu * np.diag(D), -grad)
            except np.linalg.LinAlgError:
                mu *= 4
                continue
            trial = theta.copy()
            trial[free] += step
            xt, rt = inner(trial)
            ft = float(rt @ rt)
            if ft < f:
                accepted = True
                break
            mu *= 4
        if not accepted:
            break
        gain = (f - ft) / f
        theta, x, r, f = trial, xt, rt, ft
        mu /= 3
        n_iter += 1
        if gain < tol:
            break
    return theta, x, r, n_iter
