"""What the physically consistent chain's benchmarks check on a fitted
model: links that are no rigid body, and the smallest eigenvalue of M on the
torus (public API only)."""

from __future__ import annotations

import numpy as np
from scipy import optimize


def lam_min(model, Q):
    M = model.inertia_matrix(np.atleast_2d(Q))
    return np.linalg.eigvalsh(0.5 * (M + M.transpose(0, 2, 1)))[:, 0]


def torus(model, n=100_000, seed=0):
    """Smallest eigenvalue of M on ``n`` random angles and at Nelder-Mead
    minimisers from the lowest ten."""
    Q = np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, model.n_joints_))
    lam = np.concatenate(
        [lam_min(model, Q[a : a + 10_000]) for a in range(0, n, 10_000)]
    )
    found = [
        optimize.minimize(
            lambda q: lam_min(model, q)[0], Q[i], method="Nelder-Mead"
        ).fun
        for i in np.argsort(lam)[:10]
    ]
    return float(lam.min()), float(min(found)), float(np.mean(lam <= 0))


def not_bodies(model):
    """Links whose pseudo-inertia (Pinocchio's, of the exported model) is
    not positive definite; a model that has no export (an unconstrained
    link of near-zero mass with a first moment) is judged by its public
    link attributes: mass > 0 and principal moments about the centre of
    mass positive and satisfying the triangle inequalities."""
    try:
        arm = model.to_pinocchio()
    except ValueError:
        ev = np.linalg.eigvalsh(model.link_inertia_)
        ok = (model.link_mass_ > 0) & (ev[:, 0] > 0) & (ev[:, 0] + ev[:, 1] > ev[:, 2])
        return int((~ok).sum())
    return sum(
        int(np.linalg.eigvalsh(inertia.toPseudoInertia().toMatrix())[0] <= 0)
        for inertia in arm.inertias[1:]
    )
