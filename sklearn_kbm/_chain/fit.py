"""Fitting the factored chain: variable projection and Levenberg-Marquardt.

For a fixed geometry ``theta`` the torques are linear in the links' inertial
parameters and the joint terms (armature, friction), so those come from a
least-squares solve and only ``theta`` (``4 (n-1) + 2`` numbers) is searched:
variable projection, with Kaufman's Jacobian ``-(I - P) dA/dtheta pi`` and
the directional derivatives by the complex step (exact to rounding). The
problem is not convex: :func:`multistart` runs Levenberg-Marquardt from
random geometries on a subset of the rows and keeps the best.
"""

from __future__ import annotations

import numpy as np

from .newton_euler import chain_torques, geometry_size

__all__ = [
    "ChainProblem",
    "canonical_geometry",
    "free_geometry",
    "levenberg_marquardt",
    "multistart",
    "random_geometry",
    "right_angle_descent",
    "wrap_angles",
]

#: Rows of the complex-step evaluation per chunk (samples x geometries).
_JACOBIAN_CHUNK = 40_000
_H = 1e-30


class ChainProblem:
    """The weighted least-squares problem of one data set.

    Parameters
    ----------
    q, qd, qdd : ndarray of shape (n_samples, n_joints)
    Y : ndarray of shape (n_samples, n_joints)
        Torques.
    weights : ndarray of shape (n_joints,)
        Row weight of each joint's torque.
    extra : ndarray of shape (n_samples, n_joints, n_extra)
        Columns that do not depend on the geometry (armature, friction).
    g : float
        Gravity's magnitude.
    rcond : float
        Relative singular-value cut of the linear solve (the unidentifiable
        inertial combinations of a serial arm).
    """

    def __init__(self, q, qd, qdd, Y, weights, extra, *, g, rcond):
        self.q, self.qd, self.qdd = q, qd, qdd
        self.n_samples, self.n_joints = q.shape
        self.weights = weights
        self.b = (Y * weights).reshape(-1)
        self.extra = extra
        self.g = g
        self.rcond = rcond
        self.norm2 = float(self.b @ self.b)
        self.free = free_geometry(self.n_joints)

    def design(self, theta):
        """Weighted design ``(n_samples * n_joints, 10 n + n_extra)``."""
        Y = chain_torques(theta, self.q, self.qd, self.qdd, g=self.g)
        A = np.concatenate([Y, self.extra], axis=2) * self.weights[None, :, None]
        return A.reshape(-1, A.shape[2])

    def solve(self, theta):
        """``(coef, residual, U, rank)``: minimum-norm linear parameters for
        ``theta``, the weighted residual and the orthonormal basis of the
        design's range (the projection of Kaufman's Jacobian)."""
        A = self.design(theta)
        U, s, Vt = np.linalg.svd(A, full_matrices=False)
        keep = s > self.rcond * s[0] if s[0] > 0 else np.zeros(len(s), bool)
        U, s, Vt = U[:, keep], s[keep], Vt[keep]
        coef = Vt.T @ ((U.T @ self.b) / s)
        return coef, self.b - A @ coef, U, int(keep.sum())

    def cost(self, theta):
        """The projected weighted residual sum of squares at ``theta``."""
        r = self.solve(theta)[1]
        return float(r @ r)

    def torque_jacobian(self, theta, inertial):
        """``d tau / d theta`` (weighted) at fixed inertial parameters:
        ``(n_samples * n_joints, n_geometry)``, by the complex step."""
        T, N = len(theta), self.n_samples
        cols = np.zeros((N * self.n_joints, T))
        per = max(1, _JACOBIAN_CHUNK // N)
        free = np.flatnonzero(self.free)
        for a in range(0, free.size, per):
            idx = free[a : a + per]
            t = np.repeat(theta.astype(complex)[None], len(idx), 0)
            t[np.arange(len(idx)), idx] += 1j * _H
            t = np.repeat(t, N, 0)
            tile = [np.tile(x, (len(idx), 1)) for x in (self.q, self.qd, self.qdd)]
            tau = chain_torques(t, *tile, inertial=inertial, g=self.g).imag / _H
            tau = (tau * self.weights).reshape(len(idx), -1)
            cols[:, idx] = tau.T
        return cols

    def laplace_root(self, theta, coef, r):
        """``(root, dof)``: the Laplace covariance of (geometry, linear
        parameters) at a fit as ``root @ root.T`` (the Gauss-Newton
        information's identifiable directions, scaled by the weighted
        residual variance), and their count."""
        G = np.concatenate(
            [
                self.torque_jacobian(theta, coef[: 10 * self.n_joints]),
                self.design(theta),
            ],
            axis=1,
        )
        _, s, Vt = np.linalg.svd(G, full_matrices=False)
        keep = s > 1e-8 * s[0] if s.size and s[0] > 0 else np.zeros(s.size, bool)
        dof = int(keep.sum())
        s2 = float(r @ r) / max(G.shape[0] - dof, 1)
        return Vt[keep].T / s[keep] * np.sqrt(s2), dof

    def jacobian(self, theta, coef, U):
        """Kaufman's Jacobian of the residual in ``theta``."""
        V = self.torque_jacobian(theta, coef[: 10 * self.n_joints])
        return -(V - U @ (U.T @ V))


def free_geometry(n_joints):
    """Which geometric parameters are searched: all but the last joint's
    offset ``theta`` and ``d``. They turn and shift the last link's frame
    about and along its own axis, which its ten inertial parameters absorb
    exactly; left free they drift (to 1e6 rad and 600 m, measured), and the
    inertial parameters with them."""
    free = np.ones(geometry_size(n_joints), bool)
    if n_joints > 1:
        free[-2:] = False
    return free


def wrap_angles(theta):
    """The geometry with its angles (gravity's two, each joint's twist and
    offset) in ``(-pi, pi]``: the same chain."""
    theta = np.array(theta, dtype=float)
    angles = np.zeros(theta.size, bool)
    angles[:2] = True
    angles[2::4] = True
    angles[4::4] = True
    theta[angles] = np.pi - np.mod(np.pi - theta[angles], 2 * np.pi)
    return theta


#: The twist and offset angles the coordinate search tries.
RIGHT_ANGLES = np.array([0.0, np.pi / 2, -np.pi / 2, np.pi])


def random_geometry(n_joints, rng, length=0.05):
    """A random start: twists and angle offsets at right angles (as most
    arms have them), lengths of the order ``length`` (m), gravity near the
    axis of joint 0."""
    theta = np.empty(geometry_size(n_joints))
    theta[0] = 0.05 * abs(rng.normal())
    theta[1] = rng.uniform(-np.pi, np.pi)
    dh = theta[2:].reshape(n_joints - 1, 4)
    dh[:, 0] = rng.choice(RIGHT_ANGLES, n_joints - 1)
    dh[:, 1] = length * rng.normal(size=n_joints - 1)
    dh[:, 2] = rng.choice(RIGHT_ANGLES, n_joints - 1)
    dh[:, 3] = length * rng.normal(size=n_joints - 1)
    return np.where(free_geometry(n_joints), theta, 0.0)


def right_angle_descent(problem, theta, rng, sweeps=2):
    """Coordinate search over the right-angle lattice: joint by joint (in a
    random order), the twist and offset pair of the 16 right-angle pairs
    with the lowest projected cost, the other parameters held."""
    theta = theta.copy()
    n = problem.n_joints
    cost = problem.cost(theta)
    for _ in range(sweeps):
        for k in rng.permutation(n - 1):
            i = 2 + 4 * k
            offsets = RIGHT_ANGLES if problem.free[i + 2] else (theta[i + 2],)
            for alpha in RIGHT_ANGLES:
                for offset in offsets:
                    cand = theta.copy()
                    cand[i], cand[i + 2] = alpha, offset
                    c = problem.cost(cand)
                    if c < cost:
                        theta, cost = cand, c
    return theta


def levenberg_marquardt(problem, theta, *, max_iter=100, tol=1e-10):
    """Minimise the projected residual from ``theta``.

    Stops when an iteration lowers the cost by less than ``tol`` of it, when
    the cost reaches rounding (``1e-28`` of the targets' energy), when no
    damping gives a descent step, or after ``max_iter`` iterations.

    Returns
    -------
    theta, coef, cost, n_iter
        Cost: the weighted residual sum of squares.
    """
    mu = 1e-3
    coef, r, U, _ = problem.solve(theta)
    cost = float(r @ r)
    floor = 1e-28 * problem.norm2
    n_iter = 0
    while n_iter < max_iter and cost > floor:
        n_iter += 1
        J = problem.jacobian(theta, coef, U)
        H, grad = J.T @ J, J.T @ r
        scale = np.diag(H) + 1e-12 * np.trace(H)
        while True:
            try:
                step = np.linalg.solve(H + mu * np.diag(scale), -grad)
            except np.linalg.LinAlgError:
                step = None
            if step is not None and np.all(np.isfinite(step)):
                c2, r2, U2, _ = problem.solve(theta + step)
                new = float(r2 @ r2)
                if new < cost:
                    gain = (cost - new) / cost
                    theta, coef, r, U, cost = theta + step, c2, r2, U2, new
                    mu = max(mu / 3, 1e-12)
                    break
            mu *= 4
            if mu > 1e10:
                return theta, coef, cost, n_iter
        if gain < tol:
            break
    return theta, coef, cost, n_iter


#: The weight of the links' squared lengths (per m^2) against the targets'
#: energy in :func:`canonical_geometry`'s second stage.
LENGTH_PRIOR = 1e-6


def canonical_geometry(problem, theta, *, max_iter=60, rtol=1e-7, exact=1e-20):
    """The geometry moved along the directions the torques do not determine,
    to the shortest links.

    Some geometric parameters trade against each other and the links'
    inertial parameters exactly: the offsets ``d`` along consecutive
    parallel axes, for one. Left where the search ends they can sit metres
    from the bodies (34 m, measured, on a 3-joint PUMA 560), which fits just
    as well but asks physically consistent inertial parameters to express
    every body in frames far from it. As the Denavit-Hartenberg convention
    does (``d = 0`` on parallel axes), this takes the member of that family
    with the least ``sum a_k^2 + d_k^2``: a step within the null space of the
    projected residual's Jacobian, then Levenberg-Marquardt to stay on the
    exact minimum. On noisy data the axes come out nearly, not exactly,
    parallel and the offset is weakly determined instead of free (51 m,
    measured, at 5 % noise); a second Levenberg-Marquardt run adds the
    lengths' squares with the weight :data:`LENGTH_PRIOR` to the cost (0.2 mm
    for that offset, the cost up by 5e-6 of itself). A result whose cost rose
    by more than a thousandth is discarded.
    """
    coef, r, U, _ = problem.solve(theta)
    before = float(r @ r)
    J = problem.jacobian(theta, coef, U)
    free = np.flatnonzero(problem.free)
    lengths = np.zeros(theta.size, bool)
    lengths[3::4] = True  # a_k
    lengths[5::4] = True  # d_k
    L = lengths[free].astype(float)
    # the whole right basis (free x free); never the left one, which is
    # (rows x rows) with full_matrices: 36 GiB at 10,000 samples of 7 joints
    _, s, Vt = np.linalg.svd(J[:, free], full_matrices=J.shape[0] < free.size)
    s = np.concatenate([s, np.zeros(free.size - s.size)])
    null = Vt[s <= rtol * s[0]].T if s.size and s[0] > 0 else np.zeros((free.size, 0))
    limit = before * (1 + 1e-3) + exact * problem.norm2
    best = theta
    if null.shape[1]:
        # min || L (t + N z) ||^2 over z
        z = -np.linalg.lstsq(null * L[:, None], L * theta[free], rcond=1e-10)[0]
        moved = theta.copy()
        moved[free] += null @ z
        moved, _, _, _ = levenberg_marquardt(problem, moved, max_iter=max_iter)
        if problem.cost(moved) <= limit:
            best = moved
    # the weakly determined directions (and a null step too long for its
    # linearisation): the lengths' prior, then the plain cost again
    moved = _shortest_links(problem, best, lengths, max_iter)
    if before <= exact * problem.norm2:
        moved, _, _, _ = levenberg_marquardt(problem, moved, max_iter=max_iter)
    return moved if problem.cost(moved) <= limit else best


def _shortest_links(problem, theta, lengths, max_iter):
    """Levenberg-Marquardt on the projected cost plus the links' squared
    lengths times ``LENGTH_PRIOR`` times the targets' energy."""
    free = np.flatnonzero(problem.free)
    w = np.sqrt(LENGTH_PRIOR * problem.norm2)
    P = w * np.eye(theta.size)[lengths & problem.free][:, free]
    sel = lengths & problem.free

    def total(theta):
        coef, r, U, _ = problem.solve(theta)
        rr = np.concatenate([r, w * theta[sel]])
        return coef, r, U, rr, float(rr @ rr)

    coef, r, U, rr, cost = total(theta)
    mu = 1e-3
    for _ in range(max_iter):
        J = np.vstack([problem.jacobian(theta, coef, U)[:, free], P])
        H, grad = J.T @ J, J.T @ rr
        scale = np.diag(H) + 1e-12 * np.trace(H)
        while True:
            step = np.linalg.solve(H + mu * np.diag(scale), -grad)
            cand = theta.copy()
            cand[free] += step
            c2, _, U2, rr2, new = total(cand)
            if new < cost:
                gain = (cost - new) / cost
                theta, coef, U, rr, cost = cand, c2, U2, rr2, new
                mu = max(mu / 3, 1e-12)
                break
            mu *= 4
            if mu > 1e10:
                return theta
        if gain < 1e-10:
            break
    return theta


def _start(problem, seed, max_iter, length, tol):
    rng = np.random.default_rng(seed)
    theta0 = random_geometry(problem.n_joints, rng, length)
    theta0 = right_angle_descent(problem, theta0, rng)
    return levenberg_marquardt(problem, theta0, max_iter=max_iter, tol=tol)


def multistart(
    problem,
    n_starts,
    rng,
    *,
    max_iter=100,
    length=0.05,
    tol=1e-3,
    exact=1e-20,
    agree=3,
    n_jobs=None,
):
    """Levenberg-Marquardt from ``n_starts`` random geometries.

    Each start draws twists and offsets on the right-angle lattice, improves
    them by :func:`right_angle_descent` and then runs Levenberg-Marquardt on
    every parameter. It stops on a plateau (an iteration that gains less than
    ``tol`` of the cost): a wrong basin flattens within a few iterations,
    the right one falls by orders of magnitude per iteration. The starts
    run in batches of ``n_jobs`` (joblib) and the search ends after the
    batch in which one reaches ``exact`` (rounding: noise-free data) or in
    which ``agree`` starts have reached the lowest cost (within 0.1 %):
    noisy data have no exact fit, but the starts that find the global
    minimum find the same one.

    Returns
    -------
    best : tuple
        ``(theta, coef, cost, n_iter)`` of the lowest cost.
    costs : ndarray of shape (n_starts_run,)
        Every start's final cost relative to the targets' energy.
    """
    from joblib import Parallel, delayed, effective_n_jobs

    batch = max(1, effective_n_jobs(n_jobs))
    seeds = rng.integers(2**63, size=n_starts)
    best, costs = None, []
    for a in range(0, n_starts, batch):
        chunk = seeds[a : a + batch]
        if batch == 1:
            results = [_start(problem, chunk[0], max_iter, length, tol)]
        else:
            results = Parallel(n_jobs=n_jobs)(
                delayed(_start)(problem, seed, max_iter, length, tol) for seed in chunk
            )
        for result in results:
            costs.append(result[2] / problem.norm2)
            if best is None or result[2] < best[2]:
                best = result
        low = min(costs)
        if low < exact or sum(c <= 1.001 * low for c in costs) >= agree:
            break
    return best, np.array(costs)
