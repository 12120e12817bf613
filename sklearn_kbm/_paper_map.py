"""The Lagrangian model written in the paper's structure, exactly.

The Lagrangian structure parametrises ``M_ab`` (degree-4 Fourier tensors over
joints ``a+1 .. n-1``) and the potential ``V`` (degree 2 over all joints);
its torques

    tau_i = sum_j M_ij qdd_j + sum_{j,k} Gamma_ijk qd_j qd_k + dV/dq_i,
    Gamma_ijk = dM_ij/dq_k - 1/2 dM_jk/dq_i,

are, term by term, trigonometric polynomials of the paper's structure
``B_(M,C,h)``. Derivatives of Fourier factors are exact linear maps of their
coefficients, so the paper-structure Fourier coefficients follow from the
Lagrangian ones by index arithmetic: no sampling, no projection, and the
structural zeros stay exact zeros (``M_ij`` does not depend on joints
``1 .. min(i, j)``), which the fast evaluator exploits.
"""

from __future__ import annotations

import numpy as np

__all__ = ["lagrangian_to_paper"]


def _derivative(X, axis, degree):
    """Coefficients of ``d/dtheta`` along ``axis`` of a Fourier tensor.

    One joint's factors are ``[1, cos, sin(, cos 2, sin 2)]``; the derivative
    of ``w1 cos + w2 sin + w3 cos 2 + w4 sin 2`` is
    ``w2 cos - w1 sin + 2 w4 cos 2 - 2 w3 sin 2``.
    """
    out = np.zeros_like(X)

    def at(i):
        return (slice(None),) * axis + (i,)

    out[at(1)], out[at(2)] = X[at(2)], -X[at(1)]
    if degree == 4:
        out[at(3)], out[at(4)] = 2.0 * X[at(4)], -2.0 * X[at(3)]
    return out


def lagrangian_to_paper(theta, layout, terms) -> np.ndarray:
    """Paper-structure Fourier coefficients of a Lagrangian model.

    Parameters
    ----------
    theta : ndarray of shape (p,) or (p, r)
        Fourier coefficients of the Lagrangian layout (``r`` models at once).
    layout : LagrangianLayout
        The columns of ``theta`` (``lagrangian_layout`` of the experiments).
    terms : tuple of str
        The terms of the paper's columns (canonical order), as fitted.

    Returns
    -------
    W : ndarray of shape (n_joints, p_paper) or (n_joints, p_paper, r)
        Row ``i``: the coefficients of torque ``i`` on the paper's columns
        ``B_(M,C,h)`` with ``terms`` (Fourier basis; friction columns of
        the motor velocities where the layout has a transmission, as
        ``InverseDynamicsFeatures(transmission=R)`` builds them).
    """
    n = layout.n_joints
    theta = np.asarray(theta, dtype=float)
    squeeze = theta.ndim == 1
    T = theta.reshape(layout.n_params, -1)
    r = T.shape[1]
    tail = (5,) * (n - 1)
    blocks = []
    if "inertia" in terms or "coriolis" in terms:
        M = np.zeros((n, n) + tail + (r,))
        for a, b, start, stop in layout.pairs:
            block = T[start:stop].reshape((5,) * (n - 1 - a) + (r,))
            M[(a, b) + (0,) * a] = block  # constant in joints 1 .. a
            M[(b, a) + (0,) * a] = block
        if "inertia" in terms:  # column block qdd_j: M_ij
            blocks.append(M.reshape(n, -1, r))
        if "coriolis" in terms:
            # dM[k] = dM/dq_k (M does not depend on q_0); axis of joint k: k + 1
            dM = [np.zeros_like(M)] + [_derivative(M, k + 1, 4) for k in range(1, n)]
            pairs = []
            for j, k in zip(*np.triu_indices(n)):
                if j == k:
                    G = dM[j][:, j] - 0.5 * np.stack([dM[i][j, j] for i in range(n)])
                else:
                    G = (
                        dM[k][:, j]
                        + dM[j][:, k]
                        - np.stack([dM[i][j, k] for i in range(n)])
                    )
                pairs.append(G.reshape(n, -1, r))
            blocks.append(np.concatenate(pairs, axis=1))
    if "gravity" in terms:
        g0, g1 = layout.gravity
        V = np.vstack([np.zeros((1, r)), T[g0:g1]]).reshape((3,) * n + (r,))
        blocks.append(np.stack([_derivative(V, i, 2).reshape(-1, r) for i in range(n)]))
    # friction column k acts on torque i with R[k, i] (the identity without
    # a transmission)
    R = getattr(layout, "transmission", None)
    eye = (np.eye(n) if R is None else R.T)[:, :, None]
    if "viscous" in terms:
        v0, v1 = layout.viscous
        blocks.append(eye * T[v0:v1][None])
    for name in ("coulomb", "stribeck"):
        if name in terms:
            c0, _ = getattr(layout, name)
            blocks.append(
                np.concatenate(
                    [eye * T[c0 : c0 + n][None], eye * T[c0 + n : c0 + 2 * n][None]],
                    axis=1,
                )
            )
    W = np.concatenate(blocks, axis=1)
    return W[:, :, 0] if squeeze else W
