"""The geometry at the values arms are built with, where the data allow it.

Arms are built with their axes parallel or at right angles, joint offsets
at right angles and many link lengths zero. A geometry learned from noisy
torques comes out near those values, not on them (twists of ``pi/2 + 0.01``,
offsets of 0.7 mm), and the inertial parameters then absorb the small
errors. :func:`snap_geometry` puts each such parameter on the value and
keeps the change only where the data cannot tell it from the learned one: a
model selection by the Bayesian information criterion. Fixing ``k``
parameters is accepted when the weighted cost rises by at most
``k log N`` noise variances (``N`` the weighted residuals); a parameter is a
candidate when it lies within :data:`SNAP_ANGLE` (angles) or
:data:`SNAP_LENGTH` (lengths) of the value and its Wald statistic (its
distance over its Laplace standard deviation, squared) is below ``log N``.
When the joint change is rejected, the candidate farthest from its value
(in standard deviations) is dropped and the rest tried again.
"""

from __future__ import annotations

import numpy as np

from .fit import RIGHT_ANGLES, levenberg_marquardt

__all__ = ["SNAP_ANGLE", "SNAP_LENGTH", "snap_geometry"]

#: Angles (rad) this close to a right angle are candidates.
SNAP_ANGLE = 0.1
#: Lengths (m) this close to zero are candidates.
SNAP_LENGTH = 0.01
#: Joint trials at most (each a Levenberg-Marquardt run on all rows).
MAX_TRIALS = 4


def _targets(theta, free):
    """Each free parameter's nearest built-in value (NaN where none is
    within the window) and its signed distance from it: gravity's tilt and
    the joints' twists and offsets from the right angles, the short way
    round (pi and -pi are one twist), the lengths ``a`` and ``d`` from
    zero."""
    angles = np.zeros(theta.size, bool)
    angles[0] = True  # gravity's tilt
    angles[2::4] = True  # twists
    angles[4::4] = True  # offsets
    lengths = np.zeros(theta.size, bool)
    lengths[3::4] = True
    lengths[5::4] = True
    d = np.angle(np.exp(1j * (theta[:, None] - RIGHT_ANGLES[None])))
    k = np.argmin(np.abs(d), axis=1)
    turn = d[np.arange(theta.size), k]
    dist = np.where(angles, turn, theta)
    ok = free & (
        (angles & (np.abs(turn) < SNAP_ANGLE))
        | (lengths & (np.abs(theta) < SNAP_LENGTH))
    )
    value = np.where(ok, np.where(angles, RIGHT_ANGLES[k], 0.0), np.nan)
    return value, dist


def snap_geometry(problem, theta, coef, r, inner, *, max_iter=100):
    """Snap the geometry where the data allow it (module docstring).

    Parameters
    ----------
    problem : ChainProblem
        The weighted chain problem of all rows (its ``free`` mask is
        restored on return).
    theta, coef, r : ndarrays
        The fit: geometry, linear parameters, weighted residual.
    inner : callable
        ``inner(theta) -> (theta, coef, r)``: the fit the estimator returns
        from a geometry (with ``physical``, the consistent parameters and,
        where they compromise, the geometry's descent under them; it keeps
        to ``problem.free``).
    max_iter : int, default=100
        Levenberg-Marquardt iterations of each trial.

    Returns
    -------
    theta, coef, r : ndarrays
        The snapped fit, or the given one when no change is accepted.
    snapped : ndarray of bool, shape (n_geometry,)
        The parameters put on a built-in value.
    free : ndarray of bool, shape (n_geometry,)
        The parameters left free (the given ``problem.free`` less the
        snapped ones and, with gravity snapped along the base's axis, its
        azimuth).
    """
    N = r.size
    f0 = float(r @ r)
    none = np.zeros(theta.size, bool)
    if f0 <= 0 or N <= theta.size:
        return theta, coef, r, none, problem.free.copy()
    s2 = f0 / N
    penalty = np.log(N)
    free = problem.free.copy()
    value, dist = _targets(theta, free)
    # the geometry's Laplace standard deviations (0 where not free)
    root, _ = problem.laplace_root(theta, coef, r)
    sd = np.sqrt((root[: theta.size] ** 2).sum(axis=1))
    z2 = np.where(sd > 0, (dist / np.where(sd > 0, sd, 1.0)) ** 2, np.inf)
    cand = np.flatnonzero(np.isfinite(value) & (z2 < penalty))
    for _ in range(MAX_TRIALS):
        if cand.size == 0:
            break
        trial = theta.copy()
        trial[cand] = value[cand]
        fixed = free.copy()
        fixed[cand] = False
        if 0 in cand and trial[0] in (0.0, np.pi):
            fixed[1] = False  # the azimuth of a vertical gravity is moot
        problem.free = fixed
        try:
            trial, _, _, _ = levenberg_marquardt(problem, trial, max_iter=max_iter)
            trial, c, rr = inner(trial)
        finally:
            problem.free = free
        if float(rr @ rr) - f0 <= penalty * cand.size * s2:
            snapped = none.copy()
            snapped[cand] = True
            return trial, c, rr, snapped, fixed
        cand = np.delete(cand, np.argmax(z2[cand]))
    return theta, coef, r, none, free
