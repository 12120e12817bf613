"""Physically consistent linear parameters of a fitted chain.

A link's ten inertial parameters ``p = (m, h, I_o)`` (``h = m c``, ``I_o`` the
inertia about the link frame's origin) are those of a body of nonnegative
density exactly when its 4x4 pseudo-inertia

    J(p) = [[Sigma, h], [h^T, m]],   Sigma = tr(I_o) / 2 * 1 - I_o,

is positive semidefinite (``Sigma`` is the body's second moment of mass). It
is linear in ``p``. The solution keeps ``J - MARGIN J_ref`` positive definite:
no link degenerates to a point or a rod. With every link's ``J`` positive definite and the joint
terms' armature nonnegative, the chain's ``M(q)`` is positive definite at
every ``q``: a serial chain's joints move its links independently.

The data fix only the identifiable combinations of the parameters. Among the
parameters that fit best subject to the constraints, :func:`physical_solve`
returns the one closest to a reference body per link in the log-determinant
(Bregman) divergence

    D(J) = tr(J_ref^-1 J) - log det J,

which is finite only for positive definite ``J`` (it is its own barrier) and
smallest at ``J_ref``: a body of mass ``REFERENCE_MASS`` with radius of
gyration ``REFERENCE_RADIUS`` about the frame's origin. The constraints on the
joint terms (armature, viscous friction and the odd part of Coulomb friction
nonnegative) get the scalar version ``x / s - log x``. The problem

    min_x  ||A x - b||^2 / ||b||^2  +  lam * D_total(x)

is convex, and is solved for a decreasing sequence of ``lam`` (a barrier
method) by damped Newton steps, from ``lam = 1`` down to ``FINAL_WEIGHT``:
in the directions the data determine, the last solution is the constrained
least-squares one to about ``FINAL_WEIGHT``; in those they do not, the
reference decides. On noisy data the links' divergence stops at a weight of
the noise's size (``noise_prior``): a weak prior, so that directions the data
determine below the noise go to the reference rather than fit the noise.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

__all__ = [
    "ChainPhysicalMixin",
    "FINAL_WEIGHT",
    "PRIOR",
    "REFERENCE_MASS",
    "REFERENCE_RADIUS",
    "link_bodies",
    "physical_solve",
    "pseudo_inertia",
]

#: The reference body's mass (kg) and radius of gyration (m): they choose
#: among parameters that fit equally well, nothing else.
REFERENCE_MASS = 1.0
REFERENCE_RADIUS = 0.1
#: The reference value of each constrained joint term (kg m^2, N m s, N m).
REFERENCE_TERM = 0.1
#: The noise prior's weight in units of twice the residual variance: a
#: hundredth. Measured on 3- and 4-joint arms at 2-5 % noise: 1 biases a
#: heavy arm's links to the reference (test nMSE 2x on a PUMA 560), 0.1
#: still costs extrapolation (+-45 deg to +-90 deg: 1.4x the unconstrained
#: chain's nMSE on average), 0.01 is below it (0.89x) and below no prior
#: (0.97x), and leaves 19 kg instead of 135 kg on a link the data barely see.
PRIOR = 0.01
#: The last weight of the divergence against the normalised squared residual.
FINAL_WEIGHT = 1e-14
#: Each pseudo-inertia is kept above this multiple of the reference's: a
#: body of at least a millionth of the reference's mass and moments (a
#: simulator refuses a degenerate one).
MARGIN = 1e-6

_INERTIA_ENTRIES = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))


def _pseudo_basis() -> np.ndarray:
    """``E`` of shape ``(10, 4, 4)``: ``J(p) = sum_i p_i E_i``."""
    E = np.zeros((10, 4, 4))
    E[0, 3, 3] = 1.0
    for j in range(3):
        E[1 + j, j, 3] = E[1 + j, 3, j] = 1.0
    for c, (i, j) in enumerate(_INERTIA_ENTRIES):
        U = np.zeros((3, 3))
        U[i, j] = U[j, i] = 1.0
        E[4 + c, :3, :3] = 0.5 * np.trace(U) * np.eye(3) - U
    return E


_E = _pseudo_basis()


def pseudo_inertia(inertial) -> np.ndarray:
    """The pseudo-inertias ``(n_links, 4, 4)`` of ``10 * n_links`` parameters
    (Pinocchio's order: ``m, h_x, h_y, h_z, I_xx, I_xy, I_yy, I_xz, I_yz,
    I_zz``, the inertia about the frame's origin)."""
    p = np.asarray(inertial, dtype=float).reshape(-1, 10)
    return np.einsum("ki,iab->kab", p, _E)


def link_bodies(inertial):
    """``(mass, com, inertia)`` of each link: ``(n,)``, ``(n, 3)`` and the
    inertia about the centre of mass ``(n, 3, 3)``, in the link's frame. A
    link of zero mass gets its centre of mass at the origin."""
    p = np.asarray(inertial, dtype=float).reshape(-1, 10)
    m = p[:, 0]
    safe = np.where(m != 0, m, 1.0)
    com = np.where(m[:, None] != 0, p[:, 1:4] / safe[:, None], 0.0)
    Io = np.zeros((len(p), 3, 3))
    for c, (i, j) in enumerate(_INERTIA_ENTRIES):
        Io[:, i, j] = Io[:, j, i] = p[:, 4 + c]
    # parallel axis: I_o = I_c + m (|c|^2 1 - c c^T)
    cc = np.einsum("ki,kj->kij", com, com)
    shift = np.einsum("ki,ki->k", com, com)[:, None, None] * np.eye(3) - cc
    return m, com, Io - m[:, None, None] * shift


def body_parameters(mass, com, inertia):
    """The ten parameters ``(n, 10)`` of bodies (``mass`` (n,), ``com``
    (n, 3), ``inertia`` about the centre of mass (n, 3, 3), in the link's
    frame): the inverse of :func:`link_bodies`."""
    mass = np.atleast_1d(np.asarray(mass, dtype=float))
    com = np.asarray(com, dtype=float).reshape(-1, 3)
    Ic = np.asarray(inertia, dtype=float).reshape(-1, 3, 3)
    shift = np.einsum("ki,ki->k", com, com)[:, None, None] * np.eye(3)
    Io = Ic + mass[:, None, None] * (shift - np.einsum("ki,kj->kij", com, com))
    rows, cols = zip(*_INERTIA_ENTRIES)
    return np.concatenate(
        [mass[:, None], mass[:, None] * com, Io[:, list(rows), list(cols)]], axis=1
    )


class _Barrier:
    """The divergence ``D_total`` of the links and the constrained joint terms,
    its gradient and Hessian in ``x``."""

    def __init__(self, n_links, positive, free):
        self.n_links = n_links
        self.positive = positive  # (k, n_params): functionals kept > 0
        self.free = free  # (f, n_params): functionals with a small ridge
        r2 = REFERENCE_RADIUS**2
        J_ref = np.diag([r2, r2, r2, 1.0]) * REFERENCE_MASS
        self.floor = MARGIN * J_ref
        # the links' divergence's weight over the joint terms' (a prior on
        # the links only: see physical_solve's noise_prior)
        self.link_scale = 1.0
        self.ref_grad = np.einsum("ab,iba->i", np.linalg.inv(J_ref), _E)

    def start(self, n_params):
        """A strictly feasible point: the reference bodies and joint terms."""
        x = np.zeros(n_params)
        r2 = REFERENCE_RADIUS**2
        # Sigma = m r^2 1  <=>  I_o = 2 m r^2 1
        body = np.zeros(10)
        body[0] = REFERENCE_MASS
        body[[4, 6, 9]] = 2 * REFERENCE_MASS * r2
        x[: 10 * self.n_links] = np.tile(body, self.n_links)
        if len(self.positive):
            # a least-norm point with every positive functional at the reference
            extra = np.linalg.lstsq(
                self.positive[:, 10 * self.n_links :],
                np.full(len(self.positive), REFERENCE_TERM),
                rcond=None,
            )[0]
            x[10 * self.n_links :] = extra
        return x

    def value(self, x, positive=None):
        """``D_total(x)``, or ``inf`` outside the feasible set; ``positive``:
        other rows to keep positive than the barrier's own."""
        J = pseudo_inertia(x[: 10 * self.n_links]) - self.floor
        sign, logdet = np.linalg.slogdet(J)
        if np.any(sign <= 0):
            return np.inf
        try:  # slogdet's sign alone passes a pair of negative eigenvalues
            np.linalg.cholesky(J)
        except np.linalg.LinAlgError:
            return np.inf
        u = (self.positive if positive is None else positive) @ x
        if np.any(u <= 0):
            return np.inf
        v = self.free @ x / REFERENCE_TERM
        p = x[: 10 * self.n_links].reshape(-1, 10)
        return float(
            self.link_scale * ((p @ self.ref_grad).sum() - logdet.sum())
            + (u / REFERENCE_TERM - np.log(u)).sum()
            + (v @ v)
        )

    def derivatives(self, x):
        """Gradient and Hessian of :meth:`value` at a feasible ``x``."""
        n_params, nl = x.size, self.n_links
        grad = np.zeros(n_params)
        hess = np.zeros((n_params, n_params))
        Jinv = np.linalg.inv(pseudo_inertia(x[: 10 * nl]) - self.floor)
        B = np.einsum("kab,ibc->kiac", Jinv, _E)  # J^-1 E_i per link
        g_links = self.ref_grad[None] - np.einsum("kiaa->ki", B)
        H_links = np.einsum("kiab,kjba->kij", B, B)
        for k in range(nl):
            s = slice(10 * k, 10 * k + 10)
            grad[s] = self.link_scale * g_links[k]
            hess[s, s] = self.link_scale * H_links[k]
        u = self.positive @ x
        grad += self.positive.T @ (1 / REFERENCE_TERM - 1 / u)
        hess += (self.positive.T / u**2) @ self.positive
        v = self.free @ x / REFERENCE_TERM
        grad += 2 * self.free.T @ v / REFERENCE_TERM
        hess += 2 * self.free.T @ self.free / REFERENCE_TERM**2
        return grad, hess


def _newton_step(H, grad):
    """``-H^-1 grad`` with the symmetric Jacobi scaling (the Hessian's
    diagonal spans many orders of magnitude near the boundary)."""
    if not (np.all(np.isfinite(H)) and np.all(np.isfinite(grad))):
        return np.zeros_like(grad)
    diag = np.diag(H)
    d = np.sqrt(np.maximum(diag, 1e-30 * max(diag.max(), 1e-300)))
    Hs = H / d[:, None] / d[None, :]
    try:
        L = np.linalg.cholesky(Hs)
        z = np.linalg.solve(L.T, np.linalg.solve(L, grad / d))
    except np.linalg.LinAlgError:
        try:
            z = np.linalg.lstsq(Hs, grad / d, rcond=None)[0]
        except np.linalg.LinAlgError:
            return np.zeros_like(grad)
    return -z / d


def physical_solve(
    A,
    b,
    n_links,
    positive,
    free,
    *,
    rcond=1e-10,
    max_newton=60,
    final_weight=None,
    noise_prior=False,
):
    """Constrained least squares with the chain's physical constraints.

    Parameters
    ----------
    A : ndarray of shape (n_rows, n_params)
        The weighted design: ``10 * n_links`` inertial columns, then the
        joint terms.
    b : ndarray of shape (n_rows,)
        The weighted targets.
    n_links : int
    positive : ndarray of shape (n_positive, n_params)
        Linear functionals of the parameters that must be positive
        (armature, viscous friction, the odd part of Coulomb friction).
    free : ndarray of shape (n_free, n_params)
        Functionals of the joint terms that are not constrained (Coulomb
        offset, Stribeck levels): a ridge of the divergence's weight keeps
        them determined where the data are not.
    rcond : float, default=1e-10
        Singular values of ``A`` below ``rcond`` times the largest count as
        zero (as in the unconstrained solve).
    max_newton : int, default=60
        Newton steps per weight at most.
    final_weight : float, optional
        The last weight of the divergence (default :data:`FINAL_WEIGHT`); a
        larger one returns a point well inside the constraints, without the
        final polish.
    noise_prior : bool, default=False
        Keep the links' divergence at :data:`PRIOR` times twice the
        unconstrained fit's residual variance per row (relative to
        ``||b||^2``) while the joint terms' barrier goes on to
        ``FINAL_WEIGHT``, and skip the polish: the divergence is then a weak
        log-prior of a maximum a posteriori estimate, and the links'
        directions that the data determine more weakly than the noise go to
        the reference bodies instead of fitting the noise (on a 4-joint
        Panda at 2 % noise the barely seen first link's mass 135 kg
        without, 19 kg with it). Without noise (a variance below
        ``FINAL_WEIGHT``) the same as ``False``.

    Returns
    -------
    x : ndarray of shape (n_params,)
        Strictly feasible: every pseudo-inertia positive definite, every
        ``positive`` functional positive.
    info : dict
        ``"increase"``: the squared residual's increase over the
        unconstrained least squares, relative to ``||b||^2``;
        ``"n_newton"``: the Newton steps taken.
    """
    n_params = A.shape[1]
    norm2 = float(b @ b)
    scale = norm2 if norm2 > 0 else 1.0
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    Ub = U.T @ b
    if Vt.shape[0] < n_params:  # fewer rows than parameters: complete V
        Vt = np.vstack([Vt, linalg.null_space(Vt).T])
    sv = np.zeros(n_params)
    sv[: s.size] = s
    keep = sv > rcond * sv[0] if sv[0] > 0 else np.zeros(n_params, bool)
    sv = np.where(keep, sv, 0.0) / np.sqrt(scale)
    # the unconstrained solution's coordinates along V (zero where cut)
    c = np.zeros(n_params)
    c[keep] = Ub[keep[: Ub.size]] / (sv[keep] * np.sqrt(scale))
    barrier = _Barrier(n_links, positive, free)
    final = FINAL_WEIGHT if final_weight is None else final_weight
    prior = 0.0
    if noise_prior and final_weight is None:
        rank = int(keep.sum())
        explained = float(Ub[keep[: Ub.size]] @ Ub[keep[: Ub.size]])
        variance = max(norm2 - explained, 0.0) / max(A.shape[0] - rank, 1) / scale
        prior = PRIOR * 2 * variance
        prior = prior if prior > FINAL_WEIGHT else 0.0

    def data(x):
        d = sv * (Vt @ x - c)
        return float(d @ d)

    x = barrier.start(n_params)
    lam, n_newton = 1.0, 0
    while True:
        # Newton in the coordinates w of x = Vt^T diag(1 / s_hat) w
        barrier.link_scale = max(1.0, prior / lam)
        s_hat = np.maximum(sv, np.sqrt(lam * barrier.link_scale))
        P = Vt.T / s_hat
        f = data(x) + lam * barrier.value(x)
        for _ in range(max_newton):
            g_b, H_b = barrier.derivatives(x)
            y = Vt @ x - c
            grad = P.T @ (Vt.T @ (2 * sv**2 * y)) + lam * (P.T @ g_b)
            H = np.diag(2 * (sv / s_hat) ** 2) + lam * (P.T @ H_b @ P)
            step = _newton_step(H, grad)
            decrement = -float(grad @ step)
            if not decrement > 1e-13 * lam:
                break
            dx = P @ step
            t, moved = 1.0, False
            for _ in range(60):
                xn = x + t * dx
                fn = data(xn) + lam * barrier.value(xn)
                if fn <= f - 0.25 * t * decrement:
                    x, f, moved = xn, fn, True
                    break
                t *= 0.5
            n_newton += 1
            if not moved:
                break
        if lam <= final:
            break
        lam = max(lam * 0.1, final)
    if final_weight is not None or prior > 0:
        return x, {"increase": data(x), "n_newton": n_newton}
    strong = sv > POLISH_RCOND * sv[0] if sv[0] > 0 else keep
    x = _polish(x, sv[strong, None] * Vt[strong], sv[strong] * c[strong], barrier)
    return x, {"increase": data(x), "n_newton": n_newton}


#: The polish moves only along directions whose singular value is above this
#: share of the largest: weaker ones carry rounding errors amplified by their
#: inverse (to parameters on the boundary, measured on a 5-joint Panda).
POLISH_RCOND = 1e-7
#: A polished link keeps at least this share of its smallest pseudo-inertia
#: eigenvalue.
POLISH_KEEP = 0.1


def _polish(x, G, h, barrier, max_rounds=8):
    """The exact least-squares fit ``min ||G x - h||``, the positive
    functionals that it would make negative held at zero (a joint term that
    is zero in truth: the barrier leaves it at about its last weight), where
    that keeps every link strictly a body; else ``x``. The barrier's last
    weight would otherwise leave a bias of about its size."""
    P = barrier.positive
    active = np.zeros(len(P), bool)
    r = h - G @ x
    for _ in range(max_rounds):
        A = P[active]
        if active.any():
            # step = s0 + N w with A @ (x + step) = 0
            s0 = np.linalg.lstsq(A, -A @ x, rcond=None)[0]
            N = linalg.null_space(A)
            w = np.linalg.lstsq(G @ N, r - G @ s0, rcond=None)[0]
            step = s0 + N @ w
        else:
            step = np.linalg.lstsq(G, r, rcond=None)[0]
        xn = x + step
        u = P @ xn
        newly = ~active & (u <= 0)
        if not newly.any():
            break
        active |= newly
    else:
        return x
    scale = np.abs(P @ x).max(initial=REFERENCE_TERM)
    if np.any((P @ xn)[active] < -1e-10 * scale):
        return x
    if active.any():  # zero, not minus a rounding error
        A = P[active]
        xn = xn - np.linalg.lstsq(A, np.minimum(A @ xn, 0.0), rcond=None)[0]
    feasible = np.isfinite(barrier.value(xn, positive=P[~active]))
    nl = barrier.n_links
    before = np.linalg.eigvalsh(pseudo_inertia(x[: 10 * nl]) - barrier.floor)[:, 0]
    after = np.linalg.eigvalsh(pseudo_inertia(xn[: 10 * nl]) - barrier.floor)[:, 0]
    return xn if feasible and np.all(after >= POLISH_KEEP * before) else x


class ChainPhysicalMixin:
    """The physically consistent solve of a
    :class:`~sklearn_kbm.KBMChainDynamics`: which joint terms are kept
    positive, and the solve at a geometry."""

    def _physical(self, problem, theta):
        """Physically consistent linear parameters at ``theta``."""
        A = problem.design(theta)
        positive, free = self._term_functionals(A.shape[1])
        coef, _ = physical_solve(
            A,
            problem.b,
            self.n_joints_,
            positive,
            free,
            rcond=self.rcond,
            noise_prior=True,
        )
        return coef, problem.b - A @ coef

    def _term_blocks(self):
        """The joint terms' blocks of ``n_joints`` columns after the links'
        ``10 n``, in :meth:`_extra`'s order: name -> first column."""
        names = ["armature"] if self.armature else []
        if self.friction:
            names += ["viscous", "coulomb+", "coulomb-"]
            if self.stribeck_velocity is not None:
                names += ["stribeck+", "stribeck-"]
        n = self.n_joints_
        return {name: 10 * n + i * n for i, name in enumerate(names)}

    def _term_functionals(self, n_params):
        """Rows of the joint terms' functionals: those kept positive
        (armature, viscous, the odd part ``(c+ - c-) / 2`` of Coulomb) and
        the free ones (Coulomb's offset ``(c+ + c-) / 2``, Stribeck)."""
        start = self._term_blocks()
        eye = np.eye(n_params)
        positive, free = [], []
        for k in range(self.n_joints_):
            for name in ("armature", "viscous"):
                if name in start:
                    positive.append(eye[start[name] + k])
            if "coulomb+" in start:
                up, down = eye[start["coulomb+"] + k], eye[start["coulomb-"] + k]
                positive.append(0.5 * (up - down))
                free.append(0.5 * (up + down))
            for name in ("stribeck+", "stribeck-"):
                if name in start:
                    free.append(eye[start[name] + k])
        empty = np.zeros((0, n_params))
        return (
            np.array(positive) if positive else empty,
            np.array(free) if free else empty,
        )
