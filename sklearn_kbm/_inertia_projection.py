"""The nearest model whose inertia matrix is positive definite everywhere.

The constraint ``lambda_min(N(q)) >= eps`` for every ``q`` (``N`` the whitened
inertia matrix of :mod:`._inertia`) is convex in the parameters: it is the
intersection of the half-spaces ``u^T M(q) u >= eps`` (``u = T^T v``, ``v`` a
unit vector), each linear in the coefficients. A cutting-plane loop finds
the angles and directions that violate it (:func:`~._inertia.lowest_eigenvalues`),
adds their half-spaces, and solves

    min (w - w0)^T Sigma^-1 (w - w0)   subject to   G w >= eps

by its dual, a non-negative least-squares problem in one multiplier per cut:
``w = w0 + Sigma G^T mu``. ``Sigma`` is the posterior covariance of a
Bayesian fit (the result is the constrained maximum a posteriori of its
Gaussian posterior: the data decide which coefficients move), else the
metric of mean-square distance between inertia matrices over the torus.
"""

from __future__ import annotations

import copy

import numpy as np
from scipy import linalg, optimize, sparse, stats

from ._inertia import (
    CERTIFY_MAX_BOXES,
    VERDICT_SAMPLES,
    VERDICT_STARTS,
    InertiaCertificate,
    InertiaMap,
    _digits,
    certify,
    lowest_eigenvalues,
)

__all__ = ["InertiaParameters", "check", "project"]

#: The whitened smallest eigenvalue the projection asks for (the mean of the
#: whitened matrix over the torus is ``I``).
PD_MARGIN = 1e-3
#: Each cut asks for this multiple of the margin (fewer rounds than cuts at
#: the margin itself, which the next solution violates next to them).
CUT_DEPTH = 5.0
#: Directions whose eigenvalue is below this multiple of the margin get cuts.
BAND = 20.0
#: Cutting-plane rounds, and new cuts per round at most.
MAX_ROUNDS = 60
#: Rounds of the second stage, where only the constant part of ``M`` moves.
CONSTANT_ROUNDS = 30
CUTS_PER_ROUND = 256
MAX_CUTS = 1024
#: Above this many inertia coefficients (the 7-joint Lagrangian model has
#: 131,836), only the posterior's active ones and the constant term of every
#: ``M_ab`` move: each cut is then as wide as the posterior, not the model.
#: The constants alone can always make ``M`` positive definite.
FULL_WIDTH_MAX = 25_000


class InertiaParameters:
    """The inertia coefficients of a fitted model as one flat vector.

    ``M``'s Fourier coefficients are ``C[i, j, l] = sum`` of the parameters
    ``w[param]`` of the entries ``(param, i, j, l)``; ``w`` is the model's
    Fourier solution ``W`` (``(p, k)``) flattened in C order.

    Parameters
    ----------
    structure : LagrangianStructure or PaperStructure
    coef : ndarray
        The model's ``coef_``.
    posterior : list or None, default=None
        The Bayesian posteriors (one per output column); above
        ``FULL_WIDTH_MAX`` inertia coefficients, only their active
        coefficients and the constant terms move (:attr:`movable`).

    Attributes
    ----------
    movable : ndarray of int
        The flat indices of ``w`` that the projection moves; cut rows and
        metrics are over these.
    """

    def __init__(self, structure, coef, posterior=None):
        self.structure = structure
        self.W = structure.to_fourier(structure.solution(coef))
        self.shape = self.W.shape
        n = structure.n_joints
        self.n = n
        K = 5 ** (n - 1)
        entries = []
        if hasattr(structure, "layout"):  # Lagrangian: M_ab over joints a+1..
            # (one output column: the flat index is the column)
            support = getattr(structure, "support", None)
            for a, b, start, stop in structure.layout.pairs:
                local = np.arange(stop - start)  # = the index over joints 1..n-1
                cols = start + local
                if support is not None:  # a serial chain's: the solve's columns
                    kept = np.isin(cols, support)
                    local, cols = local[kept], np.searchsorted(support, cols[kept])
                for i, j in {(a, b), (b, a)}:
                    entries.append(
                        (cols, np.full_like(cols, i), np.full_like(cols, j), local)
                    )
        else:  # the paper's: row i of coef, block j of the inertia slice
            s0 = structure.features.term_slices_["inertia"].start
            i, j, l_ = np.meshgrid(
                np.arange(n), np.arange(n), np.arange(K), indexing="ij"
            )
            cols = s0 + j * K + l_
            entries.append(
                (
                    cols.ravel() * self.shape[1] + i.ravel(),
                    i.ravel(),
                    j.ravel(),
                    l_.ravel(),
                )
            )
        self.param, self.i, self.j, self.l = (np.concatenate(e) for e in zip(*entries))
        self.K = K
        movable = np.unique(self.param)
        active = np.empty(0, dtype=int)
        if posterior:  # correlated with the inertia coefficients: they move too
            k_out = self.shape[1]
            active = np.concatenate(
                [post.active * k_out + o for o, post in enumerate(posterior)]
            )
        if movable.size > FULL_WIDTH_MAX:
            keep = self.W.ravel()[movable] != 0
            keep |= np.isin(movable, self.param[self.l == 0])  # the constants
            movable = movable[keep]
        self._set_movable(np.union1d(movable, active))

    def _set_movable(self, movable):
        self.movable = movable
        # (movable entries x movable parameters) incidence: cut rows are one
        # sparse product
        on = np.isin(self.param, movable)
        self._cut = self.i[on], self.j[on], self.l[on]
        self._incidence = sparse.csr_matrix(
            (
                np.ones(on.sum()),
                (np.arange(on.sum()), np.searchsorted(movable, self.param[on])),
            ),
            shape=(on.sum(), movable.size),
        )

    def constants(self) -> InertiaParameters:
        """The same parameters with only the constant terms of ``M`` movable:
        a constant ``M_ab`` has no derivative, so it changes ``M qdd`` only
        (an armature-like term), and raising it raises every eigenvalue."""
        out = copy.copy(self)
        out._set_movable(np.unique(self.param[self.l == 0]))
        return out

    def coefficients(self, w):
        """``C`` (``(n, n, K)``) of the flat parameters ``w``."""
        C = np.zeros((self.n, self.n, self.K))
        np.add.at(C, (self.i, self.j, self.l), w[self.param])
        return C

    def cut_rows(self, Psi, U):
        """``(k, len(movable))`` gradients of ``u_s^T M(q_s) u_s`` (``Psi``:
        the basis at ``q_s``, ``(k, K)``; ``U``: the directions, ``(k, n)``)."""
        i, j, l_ = self._cut
        vals = Psi[:, l_] * U[:, i] * U[:, j]
        return np.asarray((self._incidence.T @ vals.T).T)

    def torus_metric(self):
        """Diagonal of the mean-square metric of ``M`` over the torus per
        movable parameter: the mean of ``psi_l^2`` (1 for the constant, 1/2
        per non-constant factor), summed over the entries a parameter fills."""
        mean_sq = 0.5 ** np.count_nonzero(_digits(self.n - 1), axis=1)
        h = np.bincount(self.param, mean_sq[self.l], minlength=self.W.size)
        return h[self.movable]


def _torus_times(params, G):
    """``H^-1 G^T`` of the mean-square metric of ``M`` over the torus (zero
    on the parameters that are not in ``M``)."""
    h = params.torus_metric()
    out = np.zeros((h.size, G.shape[0]))
    on = h > 0
    out[on] = G[:, on].T / h[on, None]
    return out


def _sigma_times(params, posterior, G):
    """``Sigma G^T`` (``(len(w), k)``) of the fit's metric.

    With a posterior, its covariance plus ``tau`` times the torus metric's
    inverse: coefficients the posterior pruned (variance zero) can then move
    too, at a cost ``1e6`` times that of the others, so that every
    constraint can be met."""
    torus = _torus_times(params, G)
    if not posterior:
        return torus
    out = np.zeros_like(torus)
    k_out = params.shape[1]
    for o, post in enumerate(posterior):
        flat = np.searchsorted(params.movable, post.active * k_out + o)
        x = G[:, flat].T
        if hasattr(post, "U"):
            z = linalg.solve_triangular(post.U, post.scale[:, None] * x, trans="T")
            out[flat] = post.scale[:, None] * linalg.solve_triangular(post.U, z)
        else:  # the dual form: Sigma = L^-1 - L^-1 Phi^T C^-1 Phi L^-1
            y = x / post.lam[:, None]
            z = linalg.cho_solve((post.R, False), post.Phi @ y)
            out[flat] = y - (post.Phi.T @ z) / post.lam[:, None]
    a, b = np.einsum("kp,pk->", G, out), np.einsum("kp,pk->", G, torus)
    tau = 1e-6 * a / b if a > 0 and b > 0 else 1.0
    return out + tau * torus


def _solve_cuts(G, r, w0, params, posterior):
    """``w = w0 + Sigma G^T mu`` with ``mu >= 0`` the dual solution of
    ``G (w - w0) >= r`` (``r``: the depth asked for minus each cut's value at
    ``w0``, the parameters that do not move included); returns ``w``, ``mu``
    and the squared distance ``(w - w0)^T Sigma^-1 (w - w0) = mu^T Q mu``."""
    scale = 1.0 / np.maximum(np.linalg.norm(G, axis=1), np.finfo(float).tiny)
    G, r = G * scale[:, None], r * scale  # the same half-spaces, unit normals
    SG = _sigma_times(params, posterior, G)
    Q = G @ SG
    Q = 0.5 * (Q + Q.T)
    Q[np.diag_indices_from(Q)] += 1e-12 * max(np.trace(Q) / len(Q), 1e-300)
    L = np.linalg.cholesky(Q)
    b = linalg.solve_triangular(L, r, lower=True)
    mu, _ = optimize.nnls(L.T, b, maxiter=50 * len(r))
    w = w0.copy()
    w[params.movable] += SG @ mu
    return w, mu, float(mu @ Q @ mu)


def search(imap, rng) -> InertiaCertificate:
    """What the search of :func:`~._inertia.lowest_eigenvalues` finds: a
    counterexample, or "sampled" (no proof)."""
    theta, lam, _ = lowest_eigenvalues(
        imap, rng, n_samples=VERDICT_SAMPLES, n_starts=VERDICT_STARTS
    )
    k = int(np.argmin(lam[:, 0]))
    status = "not positive definite" if lam[k, 0] <= 0 else "sampled"
    if status == "sampled" and imap.d == 0:
        status = "certified"
    return InertiaCertificate(
        status=status,
        min_eigenvalue=float(lam[k, 0]),
        angles=imap.angles(theta[k : k + 1])[0],
        lower_bound=float(lam[k, 0]) if status == "certified" else None,
        transform=imap.T,
    )


def check(structure, coef, *, prove=False, max_boxes=CERTIFY_MAX_BOXES, rng=None):
    """The certificate of ``coef``'s ``M``: the search, and with ``prove`` the
    branch and bound of :func:`~._inertia.certify`."""
    rng = np.random.default_rng(0) if rng is None else rng
    params = InertiaParameters(structure, coef)
    imap = InertiaMap(params.coefficients(params.W.ravel()), structure.center)
    return certify(imap, max_boxes=max_boxes, rng=rng) if prove else search(imap, rng)


def project(
    structure,
    coef,
    posterior=None,
    *,
    eps=PD_MARGIN,
    prove=False,
    max_boxes=CERTIFY_MAX_BOXES,
    credible=None,
    rng=None,
):
    """The nearest coefficients whose ``M`` is positive definite everywhere.

    Cuts are added until the search finds no angle where the whitened
    smallest eigenvalue is below ``eps`` (and, with ``prove``, until the
    branch and bound proves ``M > 0`` or runs out of ``max_boxes``).

    First the posterior's metric moves every coefficient (cutting planes,
    ``MAX_ROUNDS``); where that does not end positive definite, the constant
    part of ``M`` lifts what is left (``CONSTANT_ROUNDS``).

    With ``credible`` (a probability) and a posterior, the projection stops
    as soon as its squared posterior distance exceeds the ``credible``
    quantile of the chi-square distribution over the posterior's
    coefficients (the distance only grows from round to round), and the
    input is returned with the certificate of the unconstrained model.

    Returns
    -------
    coef : ndarray
        The projected ``coef_`` (the input where no violation was found or
        the projection is not credible).
    certificate : InertiaCertificate
    """
    rng = np.random.default_rng(0) if rng is None else rng
    params = InertiaParameters(structure, coef, posterior)
    w0 = params.W.ravel().copy()
    center = structure.center
    imap = InertiaMap(params.coefficients(w0), center)

    def verdict(imap):
        if prove:
            return certify(imap, max_boxes=max_boxes, rng=rng)
        return search(imap, rng)

    cert = verdict(imap)
    if cert.status != "not positive definite":
        return coef, cert
    limit = None
    if credible is not None and posterior:
        k = sum(post.active.size for post in posterior)
        limit = float(stats.chi2.ppf(credible, max(k, 1)))
    w, found, n_cuts, d2 = _cutting_planes(
        params, posterior, w0, imap, center, verdict, eps, rng, MAX_ROUNDS, limit
    )
    if found is None:  # not credible: the unconstrained model stays
        cert.posterior_distance, cert.credible_limit = d2, limit
        cert.n_cuts = n_cuts
        return coef, cert
    cert = found
    if cert.status == "not positive definite":
        # the rounds ran out (6 joints: each cut moves the minimum elsewhere);
        # the nearest constant part of M lifts what is left
        params = params.constants()
        imap = InertiaMap(params.coefficients(w), center, transform=imap.T)
        w, cert, more, _ = _cutting_planes(
            params, None, w, imap, center, verdict, eps, rng, CONSTANT_ROUNDS
        )
        n_cuts += more
    W = w.reshape(params.shape)
    new = structure.coefficients(structure.from_fourier(W))
    cert.projected, cert.n_cuts = True, n_cuts
    cert.posterior_distance = d2 if posterior else None
    cert.credible_limit = limit
    return new, cert


def _cutting_planes(
    params, posterior, w0, imap, center, verdict, eps, rng, rounds, limit=None
):
    """Cuts at the lowest eigenvalues until ``verdict`` finds no violation or
    ``rounds`` run out; returns ``w``, the certificate (None where the
    squared distance from ``w0`` passed ``limit``), the number of cuts added
    and that squared distance."""
    T, C0 = imap.T, params.coefficients(w0)
    w, cuts_theta, cuts_u, n_cuts, d2 = w0, [], [], 0, 0.0
    for _ in range(rounds):
        extra = np.vstack(cuts_theta) if cuts_theta else None
        theta, lam, vec = lowest_eigenvalues(
            imap, rng, extra=extra, n_keep=CUTS_PER_ROUND
        )
        bad = lam[:, 0] < eps
        if not bad.any():
            cert = verdict(imap)
            if cert.status != "not positive definite":
                return w, cert, n_cuts, d2
            theta = imap.relative(cert.angles[None])
            (N,) = imap.whitened(theta)
            lam, vec = np.linalg.eigh(N)
            bad = np.ones(1, dtype=bool)
        # every direction below the band at every angle searched: cuts next
        # to the violations keep the next solution from violating there
        band = np.maximum(BAND * eps, lam[:, :1]) if bad.all() else BAND * eps
        point, which = np.nonzero(lam < band)
        order = np.argsort(lam[point, which])[:CUTS_PER_ROUND]
        point, which = point[order], which[order]
        th, vv = theta[point], vec[point, :, which]
        cuts_theta.append(th)
        cuts_u.append(vv @ T)  # u = T^T v
        n_cuts += len(th)
        Th, U = np.vstack(cuts_theta), np.vstack(cuts_u)
        Psi = imap.basis(Th)
        value = np.einsum("ka,kl,abl,kb->k", U, Psi, C0, U, optimize=True)
        G = params.cut_rows(Psi, U)
        w, mu, d2 = _solve_cuts(G, CUT_DEPTH * eps - value, w0, params, posterior)
        if limit is not None and d2 > limit:
            return w, None, n_cuts, d2
        imap = InertiaMap(params.coefficients(w), center, transform=T)
        # keep the active cuts (the largest multipliers, at most MAX_CUTS)
        # and the new ones: the dual problem stays small
        active = np.flatnonzero(mu > 1e-12 * max(mu.max(), 1e-300))
        active = active[np.argsort(-mu[active])][: MAX_CUTS - len(th)]
        keep = np.zeros(len(mu), dtype=bool)
        keep[active] = True
        keep[-len(th) :] = True
        cuts_theta, cuts_u = [Th[keep]], [U[keep]]
    return w, verdict(imap), n_cuts, d2
