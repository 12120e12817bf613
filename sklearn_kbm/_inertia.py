"""Positive definiteness of a learned inertia matrix on the whole torus.

Every KBM inertia matrix is a trigonometric polynomial of degree two in each
of the joints ``1 .. n-1`` (it does not depend on joint 0):

    M(q) = sum_l C_l psi_l(q_1 - c_1, ..., q_{n-1} - c_{n-1})

with ``psi_l`` the ``5**(n-1)`` products of ``1, cos, sin, cos 2, sin 2`` (the
Fourier basis of the package, joint 1 the most significant digit) and ``C_l``
symmetric ``n x n`` matrices (the symmetric part, for the paper's structure).
:class:`InertiaMap` evaluates it, its derivatives and bounds on them;
:func:`lowest_eigenvalues` searches for the angles where the smallest
eigenvalue is lowest; :func:`certify` proves ``M(q) > 0`` for *every* ``q``
by branch and bound (a second-order Taylor bound on boxes of the torus), or
finds an angle where it fails.

Everything runs on the whitened matrix ``N(q) = T M(q) T^T``, with ``T`` the
inverse square root of the mean ``C_0`` of ``M`` over the torus (its
eigenvalues kept away from zero): ``N`` has mean ``I`` where ``C_0`` is
positive definite, and ``N > 0`` exactly where ``M > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["InertiaCertificate", "InertiaMap", "certify", "lowest_eigenvalues"]

#: Box evaluations the branch and bound may spend before it gives up proving
#: (the model is then "sampled": positive definite where it was searched).
CERTIFY_MAX_BOXES = 200_000
#: Random angles of the search for the lowest eigenvalue, and local minimiser
#: starts from the lowest of them.
SEARCH_SAMPLES = 4096
SEARCH_STARTS = 32
SEARCH_KEEP = 64
#: Gradient steps of each local minimiser.
DESCENT_STEPS = 40
#: The search that decides (the fit's verdict, and before a proof): more
#: angles and starts than each round of the projection's.
VERDICT_SAMPLES = 65536
VERDICT_STARTS = 128
#: Smallest eigenvalue of the whitening, relative to the largest.
WHITEN_FLOOR = 1e-6
#: The mean of ``M`` whitens unless its size (absolute eigenvalues) is below
#: this fraction of the RMS of ``M`` over the torus in some direction (a mean
#: that is singular there); then the RMS whitens.
WHITEN_MEAN_MIN = 1e-3
#: Basis-times-derivative values evaluated at once (bounded memory).
EVAL_CHUNK = 2_000_000

#: Widest tensor basis (``5**d`` functions) whose values are formed whole by
#: ``InertiaMap.whitened`` (order 0); wider ones are contracted a joint at a
#: time.
OUTER_MAX = 3125
#: Values and gradients are summed over the nonzero tensor functions alone
#: where at most this fraction of them carries a coefficient (a sparse
#: Bayesian fit of 7 joints: 2,905 of 15,625).
SPARSE_MAP_FRACTION = 0.25


@dataclass
class InertiaCertificate:
    """What is known about the positive definiteness of a learned ``M(q)``.

    The ``inertia_certificate_`` of a fitted
    :class:`~sklearn_kbm.KBMInverseDynamics`, and the result of its
    ``certify_inertia``.

    Parameters
    ----------
    status : {"certified", "sampled", "not positive definite", "none"}
        ``"certified"``: ``M(q)`` is positive definite for every ``q`` (proved
        by branch and bound; ``lower_bound`` holds on the whole torus).
        ``"sampled"``: positive definite at every angle searched (random
        angles and local minimisers of the smallest eigenvalue) but the proof
        ran out of its budget. ``"not positive definite"``: ``angles`` is a
        counterexample. ``"none"``: the model has no inertia term.
    min_eigenvalue : float
        Smallest eigenvalue of the whitened ``N(q) = T M(q) T^T`` found (mean
        ``I`` over the torus: 1 for a constant ``M``, <= 0 where not PD).
    angles : ndarray of shape (n_joints,)
        Joint angles of ``min_eigenvalue``.
    lower_bound : float or None
        Proved lower bound of the smallest eigenvalue of ``N`` on the whole
        torus (``"certified"`` only).
    n_boxes : int
        Boxes of the torus the branch and bound evaluated.
    projected : bool
        Whether the fit moved the model to make it positive definite.
    n_cuts : int
        Linear constraints ``u^T M(q) u >= eps`` the projection needed.
    transform : ndarray of shape (n_joints, n_joints) or None
        The whitening ``T`` (``N = T M T^T``) the eigenvalues refer to.
    posterior_distance : float or None
        Squared Mahalanobis distance, in the Bayesian posterior's metric,
        from the fitted coefficients to the positive-definite ones the
        projection found (a lower bound where it stopped early); None
        without a posterior.
    credible_limit : float or None
        The bound ``positive_inertia="auto"`` puts on ``posterior_distance``:
        the 99 % quantile of the chi-square distribution with as many degrees
        of freedom as the posterior has coefficients. Beyond it the
        positive-definite model is not credible under the posterior (the data
        contradict it where they are), and ``"auto"`` keeps the unconstrained
        model.
    """

    status: str
    min_eigenvalue: float
    angles: np.ndarray
    lower_bound: float | None = None
    n_boxes: int = 0
    projected: bool = False
    n_cuts: int = 0
    transform: np.ndarray | None = field(default=None, repr=False)
    posterior_distance: float | None = None
    credible_limit: float | None = None

    @property
    def positive_definite(self) -> bool:
        """True where no angle with a non-positive eigenvalue is known."""
        return self.status in ("certified", "sampled")


def _digits(d: int) -> np.ndarray:
    """``(5**d, d)``: the per-joint function of each tensor function."""
    K = 5**d
    out = np.empty((K, d), dtype=int)
    rest = np.arange(K)
    for j in range(d - 1, -1, -1):
        out[:, j] = rest % 5
        rest //= 5
    return out


class InertiaMap:
    """``M(q)`` from its Fourier coefficients ``C`` (``(n, n, 5**(n-1))``).

    Parameters
    ----------
    C : ndarray of shape (n, n, 5**(n-1))
        Coefficients; symmetrised here (the paper's structure gives the
        inertia rows separately: only the symmetric part enters ``u^T M u``).
    center : ndarray of shape (n,)
        Centre of each joint's Fourier basis.
    transform : ndarray of shape (n, n) or None
        ``T`` of the whitening ``N = T M T^T``; None: computed from ``C_0``.
    """

    def __init__(self, C, center, transform=None):
        C = 0.5 * (C + C.transpose(1, 0, 2))
        self.n = C.shape[0]
        self.d = self.n - 1
        self.center = np.asarray(center, dtype=float)[1:]
        self.C = C
        self.T = self._whitening(C) if transform is None else transform
        Cn = np.einsum("ai,ijl,bj->abl", self.T, C, self.T)
        self.Cn = Cn
        self.flat = Cn.reshape(self.n * self.n, -1).T  # (K, n n)
        freq = (_digits(self.d) + 1) // 2  # (K, d): harmonic of each joint
        self.digits = _digits(self.d)
        # entrywise bounds of third derivatives over the torus:
        # sum_l |C_l| f_k f_m f_o (Frobenius norms, (d, d, d))
        T3 = np.einsum("abl,lk,lm,lo->kmoab", np.abs(Cn), freq, freq, freq)
        self.third_bound = np.linalg.norm(T3, axis=(-2, -1))
        support = np.flatnonzero(np.abs(self.flat).max(axis=1) > 0)
        self._sparse = None
        if self.d and support.size <= SPARSE_MAP_FRACTION * self.flat.shape[0]:
            self._sparse = (self.digits[support], self.flat[support])

    @staticmethod
    def _whitening(C):
        """``T = L^-1/2 V^T`` of a reference ``R = V L V^T``, its eigenvalues
        clipped to at least ``WHITEN_FLOOR`` times the largest.

        ``R`` is the mean ``C_0`` of ``M`` over the torus (its eigenvalues
        taken in absolute value: the mean of a learned ``M`` may be
        indefinite), unless that mean is below ``WHITEN_MEAN_MIN`` of the RMS
        of ``M`` in some direction (singular there, e.g. after a sparse fit
        that pruned a diagonal constant): then the RMS itself,
        ``(sum_l w_l C_l^2)^(1/2)`` with ``w_l`` the mean of ``psi_l^2``, which
        is positive semi-definite for every model and equals ``C_0`` for a
        constant one.
        """
        n = C.shape[0]
        w = 0.5 ** np.count_nonzero(_digits(n - 1), axis=1)
        S = np.einsum("ijl,jkl,l->ik", C, C, w)
        mu, U = np.linalg.eigh(0.5 * (S + S.T))
        if not np.isfinite(mu).all() or mu.max() < 1e-300:  # M is zero
            return np.eye(n)
        rms = (U * np.sqrt(np.maximum(mu, 0.0))) @ U.T
        C0 = 0.5 * (C[:, :, 0] + C[:, :, 0].T)

        def transform(R):
            lam, V = np.linalg.eigh(0.5 * (R + R.T))
            top = np.abs(lam).max()
            lam = np.maximum(np.abs(lam), WHITEN_FLOOR * top)
            return V.T / np.sqrt(lam)[:, None]

        Tr = transform(rms)
        lam, V = np.linalg.eigh(C0)
        size = (V * np.abs(lam)) @ V.T  # |C_0|
        if np.linalg.eigvalsh(Tr @ size @ Tr.T)[0] >= WHITEN_MEAN_MIN:
            return transform(C0)
        return Tr

    @staticmethod
    def _factors(theta, order):
        """``(m, d, order + 1, 5)``: each joint's functions and derivatives."""
        c1, s1 = np.cos(theta), np.sin(theta)
        c2, s2 = c1 * c1 - s1 * s1, 2.0 * s1 * c1
        one, zero = np.ones_like(theta), np.zeros_like(theta)
        F = [
            [one, c1, s1, c2, s2],
            [zero, -s1, c1, -2 * s2, 2 * c2],
            [zero, -c1, -s1, -4 * c2, -4 * s2],
        ]
        return np.stack([np.stack(f, -1) for f in F[: order + 1]], -2)

    def basis(self, theta):
        """``psi(theta)`` (``(m, K)``), ``theta`` relative to the centres."""
        m, d = theta.shape[0], self.d
        if d == 0:
            return np.ones((m, 1))
        F = self._factors(theta, 0)[:, :, 0, :]  # (m, d, 5)
        # outer products, the last joint fastest (the order of ``digits``)
        B = F[:, 0]
        for j in range(1, d):
            B = (B[:, :, None] * F[:, j, None, :]).reshape(m, -1)
        return B

    def whitened(self, theta, order=0):
        """``N(theta)`` (``(m, n, n)``) and its derivatives up to ``order``
        (``(m, d, n, n)``, ``(m, d, d, n, n)``).

        The tensor basis is contracted one joint at a time (a joint's
        functions, or their first or second derivatives), never formed."""
        if self._sparse is not None and order <= 1:
            return self._whitened_sparse(theta, order)
        n, d, m = self.n, self.d, theta.shape[0]
        if order == 0 and 1 <= d and 5**d <= OUTER_MAX:
            # values only: the tensor basis and one product with the
            # coefficients (3-4x the contraction's speed at d = 3)
            out = np.empty((m, n * n))
            step = max(1, EVAL_CHUNK // 5**d)
            for a in range(0, m, step):
                out[a : a + step] = self.basis(theta[a : a + step]) @ self.flat
            return [out.reshape(m, n, n)]
        nn, o = n * n, order + 1
        per = sum(5 ** (d - j) * o ** (j + 1) for j in range(d)) * nn if d else nn
        step = max(1, EVAL_CHUNK // per)
        shapes = [(m, n, n), (m, d, n, n), (m, d, d, n, n)][:o]
        out = [np.empty(shape) for shape in shapes]
        for a in range(0, m, step):
            th = theta[a : a + step]
            k = th.shape[0]
            if d == 0:
                out[0][a : a + k] = self.flat.reshape(n, n)
                for extra in out[1:]:
                    extra[a : a + k] = 0.0
                continue
            F = self._factors(th, order)  # (k, d, o, 5)
            # Y[m, (orders of the joints done), nn, (joints left)]
            C = self.flat.T.reshape(nn, 5, -1)
            Y = np.tensordot(F[:, 0], C, axes=([2], [1]))  # (k, o, nn, rest)
            for j in range(1, d):
                rest = 5 ** (d - j - 1)
                Y = Y.reshape(k, -1, 5, rest)
                A = Y.shape[1]
                Z = Y.transpose(0, 1, 3, 2).reshape(k, A * rest, 5)
                Y = (Z @ F[:, j].transpose(0, 2, 1)).reshape(k, A, rest, o)
                Y = Y.transpose(0, 3, 1, 2)  # (k, o, A, rest)
            Y = Y.reshape((k,) + (o,) * d + (n, n))  # joint d-1's order first
            out[0][a : a + k] = _pick(Y, d, ())
            if order >= 1:
                for j in range(d):
                    out[1][a : a + k, j] = _pick(Y, d, (j,))
            if order >= 2:
                for j in range(d):
                    for i in range(j, d):
                        value = _pick(Y, d, (j, i))
                        out[2][a : a + k, j, i] = out[2][a : a + k, i, j] = value
        return out

    def _whitened_sparse(self, theta, order):
        """:meth:`whitened` (``order <= 1``) summed over the nonzero tensor
        functions: ``psi_l = prod_j f_j[digit]``, its derivative along joint
        ``j`` from the products of the factors before and after ``j``."""
        D, Cs = self._sparse  # (L, d) digits, (L, n n) coefficients
        n, d, m = self.n, self.d, theta.shape[0]
        L = D.shape[0]
        step = max(1, EVAL_CHUNK // max(1, L * (3 * d + 2)))  # L = 0: M = 0
        out = [np.empty((m, n, n))] + ([np.empty((m, d, n, n))] if order else [])
        joint = np.arange(d)[None, :]
        for a in range(0, m, step):
            th = theta[a : a + step]
            k = th.shape[0]
            F = self._factors(th, order)  # (k, d, o, 5)
            G = F[:, :, 0, :][:, joint, D]  # (k, L, d): each factor's value
            out[0][a : a + k] = (G.prod(axis=2) @ Cs).reshape(k, n, n)
            if order:
                before = np.ones_like(G)
                np.cumprod(G[:, :, :-1], axis=2, out=before[:, :, 1:])
                after = np.ones_like(G)
                after[:, :, :-1] = np.cumprod(G[:, :, :0:-1], axis=2)[:, :, ::-1]
                dpsi = before * after * F[:, :, 1, :][:, joint, D]
                dN = dpsi.transpose(0, 2, 1) @ Cs  # (k, d, n n)
                out[1][a : a + k] = dN.reshape(k, d, n, n)
        return out

    def angles(self, theta):
        """Joint angles ``q`` (``(m, n)``; joint 0 at 0) of relative ``theta``."""
        return np.column_stack([np.zeros(len(theta)), theta + self.center])

    def relative(self, q):
        """``theta`` of joint angles ``q`` (``(m, n)``)."""
        return np.asarray(q, dtype=float)[:, 1:] - self.center


def _pick(Y, d, joints):
    """The derivative along ``joints`` from the contraction ``Y`` of
    :meth:`InertiaMap.whitened` (per-joint orders, joint ``d - 1`` first)."""
    idx = [0] * d
    for j in joints:
        idx[d - 1 - j] += 1
    return Y[(slice(None), *idx)]


def _descend(imap, x, iterations=DESCENT_STEPS):
    """Local minimisers of the smallest eigenvalue of ``N`` from the rows of
    ``x``, all at once: normalised gradient steps (``v^T dN v``, ``v`` its
    eigenvector) whose lengths grow by half where they lower it and halve
    where they do not."""

    def value(x):
        N, dN = imap.whitened(x, order=1)
        lam, vec = np.linalg.eigh(N)
        v = vec[:, :, 0]
        return lam[:, 0], np.einsum("mi,mkij,mj->mk", v, dN, v)

    f, g = value(x)
    step = np.full(len(x), 0.2)
    for _ in range(iterations):
        size = np.maximum(np.linalg.norm(g, axis=1), np.finfo(float).tiny)
        trial = x - (step / size)[:, None] * g
        ft, gt = value(trial)
        better = ft < f
        x[better], f[better], g[better] = trial[better], ft[better], gt[better]
        step = np.where(better, 1.5 * step, 0.5 * step)
    return x


def lowest_eigenvalues(
    imap,
    rng,
    *,
    extra=None,
    n_samples=SEARCH_SAMPLES,
    n_keep=SEARCH_KEEP,
    n_starts=SEARCH_STARTS,
):
    """Angles where the smallest eigenvalue of ``N`` is lowest.

    Random angles (and ``extra``), then local minimisers of the smallest
    eigenvalue (:func:`_descend`) from the lowest ``n_starts``; the
    ``n_keep`` lowest angles searched and the minimisers are returned.

    Returns
    -------
    theta : ndarray of shape (k, d)
    lam : ndarray of shape (k, n)
        All eigenvalues at those angles (ascending).
    vec : ndarray of shape (k, n, n)
        Eigenvectors (columns).
    """
    d = imap.d
    if d == 0:
        lam, vec = np.linalg.eigh(imap.Cn[:, :, 0])
        return np.zeros((1, 0)), lam[None], vec[None]
    theta = rng.uniform(-np.pi, np.pi, (n_samples, d))
    if extra is not None and len(extra):
        theta = np.vstack([theta, extra])
    (N,) = imap.whitened(theta)
    lam = np.linalg.eigvalsh(N)[:, 0]
    low = theta[np.argsort(lam)[:n_keep]]
    found = _descend(imap, low[:n_starts].copy())
    theta = np.vstack([low, found])
    theta = (theta + np.pi) % (2 * np.pi) - np.pi
    (N,) = imap.whitened(theta)
    lam, vec = np.linalg.eigh(N)
    return theta, lam, vec


def _norms(A):
    """Spectral norms of the symmetric matrices in the last two axes."""
    return np.abs(np.linalg.eigvalsh(A)).max(-1)


def certify(imap, *, max_boxes=CERTIFY_MAX_BOXES, rng=None) -> InertiaCertificate:
    """Prove ``N(q) > 0`` on the whole torus, or find where it is not.

    Branch and bound on boxes of ``[-pi, pi)^d``. On a box of centre ``c``
    and half-widths ``r``, Taylor's theorem gives ``N(c + x) - N(c) = sum_k
    x_k N_k + 1/2 sum_kl x_k x_l N_kl + R`` (derivatives at ``c``) with
    ``||R||_2 <= 1/6 sum_kmo r_k r_m r_o T_kmo``, ``T`` a bound of the third
    derivatives over the torus from the absolute Fourier coefficients. With
    ``S = N(c)^-1/2``,

        rho = sum_k r_k ||S N_k S|| + 1/2 sum_kl r_k r_l ||S N_kl S||
              + (1/6) sum_kmo r_k r_m r_o T_kmo / lambda_min(N(c))

    bounds ``||S (N(c + x) - N(c)) S||_2``: where ``rho < 1``, ``N(c + x) >=
    (1 - rho) N(c) > 0`` on the whole box (the bound is relative to ``N(c)``,
    so it stays sharp where ``N`` is nearly singular). The other boxes are
    halved along the joint that dominates their ``rho``, until every box is
    proved or a centre has ``lambda_min <= 0``.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    theta, lam, _ = lowest_eigenvalues(
        imap, rng, n_samples=VERDICT_SAMPLES, n_starts=VERDICT_STARTS
    )
    k = int(np.argmin(lam[:, 0]))
    worst, at = float(lam[k, 0]), theta[k]

    def result(status, lower=None, boxes=0):
        return InertiaCertificate(
            status=status,
            min_eigenvalue=worst,
            angles=imap.angles(at[None])[0],
            lower_bound=lower,
            n_boxes=boxes,
            transform=imap.T,
        )

    if worst <= 0:
        return result("not positive definite")
    if imap.d == 0:
        return result("certified", worst, 1)
    d, g = imap.d, 4
    axes = (np.arange(g) + 0.5) * (2 * np.pi / g) - np.pi
    centres = np.stack(np.meshgrid(*[axes] * d, indexing="ij"), -1).reshape(-1, d)
    half = np.full_like(centres, np.pi / g)
    T3 = imap.third_bound
    lower, boxes = np.inf, 0
    while len(centres):
        if boxes + len(centres) > max_boxes:
            return result("sampled", boxes=boxes)
        boxes += len(centres)
        N, dN, d2N = imap.whitened(centres, order=2)
        lam_all, V = np.linalg.eigh(N)
        lam = lam_all[:, 0]
        k = int(np.argmin(lam))
        if lam[k] < worst:
            worst, at = float(lam[k]), centres[k]
        if worst <= 0:
            return result("not positive definite", boxes=boxes)
        # N(c + d) > 0 where rho = || N(c)^-1/2 (N(c + d) - N(c)) N(c)^-1/2 ||
        # < 1, and then N(c + d) >= (1 - rho) N(c)
        S = V / np.sqrt(lam_all)[:, None, :]  # N(c)^-1/2, up to a rotation V
        St = S.transpose(0, 2, 1)
        g1 = _norms(St[:, None] @ dN @ S[:, None])  # (B, d)
        # (Frobenius norms bound the second-order spectral ones)
        g2 = np.linalg.norm(St[:, None, None] @ d2N @ S[:, None, None], axis=(-2, -1))
        first = half * g1
        second = 0.5 * half * np.einsum("bkl,bl->bk", g2, half)
        third = np.einsum("kmo,bm,bo->bk", T3, half, half) * half / (6 * lam[:, None])
        rho = np.sum(first + second + third, 1)
        ok = rho < 1
        if ok.any():
            lower = min(lower, float(((1 - rho) * lam)[ok].min()))
        rest = (first + second + third)[~ok]
        keep = ~ok
        centres, half = centres[keep], half[keep]
        split = np.argmax(rest, axis=1)
        rows = np.arange(len(centres))
        half[rows, split] *= 0.5
        left, right = centres.copy(), centres.copy()
        left[rows, split] -= half[rows, split]
        right[rows, split] += half[rows, split]
        centres, half = np.vstack([left, right]), np.vstack([half, half])
    return result("certified", lower, boxes)
