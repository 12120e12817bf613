"""Incremental estimation: normalised least mean squares and recursive least
squares (with exponential forgetting), one sample at a time, in place."""

from __future__ import annotations

import numpy as np
from scipy.linalg import blas

from . import _linalg
from ._linalg import single_threaded_blas

__all__ = ["RLS_MAX_PARAMS", "nlms_update", "rls_init_matrix", "rls_update"]

#: Most parameters RLS adapts (``incremental="auto"`` takes NLMS beyond, the
#: evaluators refuse RLS beyond): its dense ``P`` then takes at most 128 MiB,
#: and every step passes over it twice.
RLS_MAX_PARAMS = 4096


def nlms_update(W, Phi, Y, *, learning_rate: float, epsilon: float, rows_per_step=1):
    """Normalised least mean squares (the paper's delta rule), in place.

    For each step of ``rows_per_step`` rows ``phi`` (one sample):
    ``W += mu * phi^T e / (epsilon + |phi|^2)``, ``e = y - phi W``.

    Parameters
    ----------
    W : ndarray of shape (p, k)
        Coefficients, updated in place.
    Phi : ndarray of shape (n_rows, p)
        Design rows, in time order.
    Y : ndarray of shape (n_rows, k)
        Their targets.
    learning_rate : float
        The step ``mu`` in (0, 2).
    epsilon : float
        Regulariser of the normalisation (>= 0).
    rows_per_step : int, default=1
        Rows of one sample (one step).

    Returns
    -------
    W : ndarray of shape (p, k)
        The updated coefficients (the array passed in).
    """
    r = rows_per_step
    for start in range(0, Phi.shape[0], r):
        phi = Phi[start : start + r]
        e = Y[start : start + r] - phi @ W
        W += (learning_rate / (epsilon + np.sum(phi * phi))) * (phi.T @ e)
    return W


def rls_update(W, P, Phi, Y, *, forgetting_factor: float, rows_per_step=1):
    """Recursive least squares with exponential forgetting, in place.

    ``P`` is the (scaled) inverse information matrix, symmetric, of which only
    the upper triangle is read and written; it is updated in its own memory
    when Fortran-ordered (the order of :func:`rls_init_matrix`), so a step
    allocates nothing of size ``p x p``. For each sample ``phi``
    (``rows_per_step`` rows), with ``S = lambda I + phi P phi^T = R^T R``:
    ``K = P phi^T S^-1``, ``W += K (y - phi W)``,
    ``P = (P - (P phi^T R^-1)(P phi^T R^-1)^T) / lambda``.

    Parameters
    ----------
    W : ndarray of shape (p, k)
        Coefficients, updated in place.
    P : ndarray of shape (p, p)
        The inverse information matrix (upper triangle), updated in place
        where Fortran-ordered.
    Phi : ndarray of shape (n_rows, p)
        Design rows, in time order.
    Y : ndarray of shape (n_rows, k)
        Their targets.
    forgetting_factor : float
        ``lambda`` in (0, 1]: 1 weighs every sample alike.
    rows_per_step : int, default=1
        Rows of one sample (one step).

    Returns
    -------
    W : ndarray of shape (p, k)
        The updated coefficients.
    P : ndarray of shape (p, p)
        The updated inverse information matrix (upper triangle).
    """
    lam = float(forgetting_factor)
    r = rows_per_step
    if not P.flags.f_contiguous:
        P = np.asfortranarray(P)
    # each step is a few matrix-vector products: threads only add latency
    with single_threaded_blas():
        return _rls_steps(W, P, Phi, Y, lam, r)


def _rls_steps(W, P, Phi, Y, lam, r):
    # OpenBLAS's symmetric kernels are not called beyond EIGH_MAX columns (the
    # hazard of the module docstring): general products on both triangles then
    symmetric = P.shape[0] <= _linalg.EIGH_MAX
    p = P.shape[0]
    for start in range(0, Phi.shape[0], r):
        phi = Phi[start : start + r]
        k = phi.shape[0]
        if symmetric and k <= 8:
            # one symmetric matrix-vector product per row: OpenBLAS's dsymm
            # with a few columns ran 1.8x slower than these (p = 666, 4 rows)
            Pphi = np.empty((p, k), order="F")
            for i in range(k):
                Pphi[:, i] = blas.dsymv(1.0, P, phi[i], lower=0)
        elif symmetric:
            Pphi = blas.dsymm(1.0, P, np.asfortranarray(phi.T), side=0, lower=0)
        else:
            Pphi = blas.dgemm(1.0, P, np.asfortranarray(phi.T))
        S = phi @ Pphi
        S.flat[:: k + 1] += lam
        # S = L L^T (k x k): Lt = L^-1 Pphi^T, K = Pphi S^-1 = Lt^T L^-1
        Linv = np.linalg.inv(np.linalg.cholesky(S))
        Lt = Linv @ Pphi.T
        K = Lt.T @ Linv
        W += K @ (Y[start : start + r] - phi @ W)
        if not symmetric:
            Ltf = np.asfortranarray(Lt)
            P = blas.dgemm(
                -1.0 / lam, Ltf, Ltf, beta=1.0 / lam, c=P, trans_a=1, overwrite_c=1
            )
            continue
        P = blas.dsyrk(
            -1.0 / lam,
            np.asfortranarray(Lt),
            beta=1.0 / lam,
            c=P,
            trans=1,
            lower=0,
            overwrite_c=1,
        )
    return W, P


def rls_init_matrix(p: int, value: float) -> np.ndarray:
    """``value * I`` of size ``p``, Fortran-ordered for :func:`rls_update`.

    Parameters
    ----------
    p : int
        Parameters.
    value : float
        The prior's scale: RLS from ``P = value * I`` equals ridge with
        ``alpha = 1 / value``.

    Returns
    -------
    P : ndarray of shape (p, p)
        Fortran-ordered.
    """
    P = np.zeros((p, p), order="F")
    P.flat[:: p + 1] = value
    return P
