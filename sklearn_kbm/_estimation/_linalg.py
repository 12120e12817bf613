"""Dense linear algebra that cannot crash on wide matrices.

numpy's bundled OpenBLAS crashes on this machine in its symmetric rank-k
kernel (``dsyrk``: ``Y.T @ Y``, and inside ``potrf`` and the tridiagonal
reduction of ``eigh``) once a matrix has about 16,000 columns (user guide,
"Limits"). Everything here builds Gram matrices, Cholesky factors and
eigendecompositions from general products of column blocks, or on one thread,
so that no width reaches that kernel.
"""

from __future__ import annotations

import contextlib

import numpy as np
from scipy import linalg
from scipy.linalg import lapack

__all__ = [
    "EIGH_MAX",
    "GRAM_BLOCK",
    "NotPositiveDefinite",
    "blocked_cholesky",
    "gram",
    "single_threaded_blas",
    "symmetrize_upper",
    "upper_matmul",
]

#: Width of the column blocks in which Gram matrices are formed; far below the
#: width at which the symmetric rank-k kernel of OpenBLAS crashes.
GRAM_BLOCK = 2048


#: Widest normal equations that ``alpha="auto"`` diagonalises (``eigh``);
#: beyond, GCV runs on Cholesky factorisations (OpenBLAS's threaded symmetric
#: kernels inside ``eigh`` crash from about 16,000 columns).
EIGH_MAX = 12_000


def gram(
    Phi: np.ndarray,
    out: np.ndarray | None = None,
    *,
    block: int = GRAM_BLOCK,
    upper_only: bool = False,
):
    """``Phi.T @ Phi`` built from general products of column blocks.

    Never calls the symmetric rank-k BLAS kernel (``dsyrk``), whatever the
    width of ``Phi``. If ``out`` is given the product is added to it. With
    ``upper_only`` only the blocks on and above the diagonal are formed (half
    the work; the strict lower triangle of ``out`` is then not meaningful).
    """
    p = Phi.shape[1]
    if out is None:
        out = np.zeros((p, p))
    # tiles of block x block / 2: each product's temporary stays small enough
    # for the allocator to reuse (fresh pages are slow on some machines)
    tile = max(block // 2, 1)
    for a in range(0, p, block):
        b = min(a + block, p)
        for c in range(a if upper_only else 0, p, tile):
            d = min(c + tile, p)
            out[a:b, c:d] += Phi[:, a:b].T @ Phi[:, c:d]
    return out


def upper_matmul(A: np.ndarray, W: np.ndarray, *, block: int = GRAM_BLOCK):
    """``S @ W`` for the symmetric ``S`` whose upper triangle is stored in ``A``."""
    p = A.shape[0]
    out = np.zeros((p,) + W.shape[1:])
    for a in range(0, p, block):
        b = min(a + block, p)
        out[a:b] += np.triu(A[a:b, a:b]) @ W[a:b] + A[a:b, b:] @ W[b:]
        out[a:b] += np.triu(A[a:b, a:b], 1).T @ W[a:b]
        out[b:] += A[a:b, b:].T @ W[a:b]
    return out


#: Up to this width one in-place ``potrf`` call factors a matrix (OpenBLAS's
#: crash starts near 16,000 columns); wider ones go block by block.
POTRF_MAX = 8192


class NotPositiveDefinite(linalg.LinAlgError):
    """Cholesky factorisation failed at pivot ``index`` (0-based)."""

    def __init__(self, index: int):
        super().__init__(f"the matrix is not positive definite (pivot {index})")
        self.index = int(index)


def blocked_cholesky(
    A: np.ndarray, *, block: int = GRAM_BLOCK, zero_lower: bool = True
) -> np.ndarray:
    """Upper Cholesky factor ``U`` (``A = U^T U``) computed in place, from the
    upper triangle of ``A``, with small ``potrf`` calls on diagonal blocks and
    general matrix products for the trailing updates.

    LAPACK's ``potrf`` of OpenBLAS crashes on this machine from about 16,000
    columns (its trailing updates go through the symmetric rank-k kernel,
    user guide, "Limits"); blocks of ``GRAM_BLOCK`` never reach that width.
    The strict lower triangle of the result is zero (with ``zero_lower``),
    else untouched (it may hold a copy of ``A``). Raises
    :class:`NotPositiveDefinite` with the index of the first failing pivot.
    """
    p = A.shape[0]
    if p <= POTRF_MAX and A.flags.c_contiguous:
        # one LAPACK call, in place: the transpose is a Fortran-ordered view
        # whose lower triangle is A's upper one
        L, info = lapack.dpotrf(A.T, lower=1, clean=int(zero_lower), overwrite_a=1)
        if not np.shares_memory(L, A):
            # f2py copied (an array it cannot write in place, e.g. one that
            # arrived from another process): the factor is in the copy
            A.T[...] = L
        if info != 0:
            raise NotPositiveDefinite(info - 1)
        return A
    for k in range(0, p, block):
        e = min(k + block, p)
        D = A[k:e, k:e]
        U_kk, info = lapack.dpotrf(D, lower=0, clean=1, overwrite_a=0)
        if info != 0:
            raise NotPositiveDefinite(k + info - 1)
        # the upper triangle only: the strict lower one may hold a copy of A
        D[...] = U_kk + np.tril(D, -1)
        if e == p:
            break
        # panel: U_k,rest = U_kk^-T A_k,rest
        A[k:e, e:] = linalg.solve_triangular(
            U_kk, A[k:e, e:], trans="T", lower=False, check_finite=False
        )
        panel = np.array(A[k:e, e:], order="F")  # a distinct operand: dgemm, not dsyrk
        for j in range(e, p, block):
            f = min(j + block, p)
            # upper part of the trailing block column j:f
            if zero_lower:
                A[e:f, j:f] -= panel[:, : f - e].T @ panel[:, j - e : f - e]
                continue
            # the strict lower triangle is kept: the diagonal block apart
            if j > e:
                A[e:j, j:f] -= panel[:, : j - e].T @ panel[:, j - e : f - e]
            D, Pj = A[j:f, j:f], panel[:, j - e : f - e]
            keep = np.tril(D, -1)
            D -= Pj.T @ Pj
            D[...] = np.triu(D) + keep
    return _zero_lower(A) if zero_lower else A


def _zero_lower(A, block=GRAM_BLOCK):
    """Zero the strict lower triangle in place, block by block (no p x p index arrays)."""
    p = A.shape[0]
    for k in range(0, p, block):
        e = min(k + block, p)
        A[e:, k:e] = 0.0
        A[k:e, k:e] = np.triu(A[k:e, k:e])
    return A


def _single_thread_if_wide(p):
    """OpenBLAS's threaded symmetric kernels (``syrk``, inside ``potrf`` and the
    tridiagonal reduction of ``eigh``) crash here from about 16,000 columns
    (user guide, "Limits"); one thread does not."""
    if p < EIGH_MAX:
        return contextlib.nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def _solve_upper(U, B):
    """``(U^T U)^-1 B`` by two triangular solves."""
    return linalg.solve_triangular(
        U,
        linalg.solve_triangular(U, B, trans="T", check_finite=False),
        check_finite=False,
    )


def _scale_upper(A, s, block=GRAM_BLOCK):
    """``A <- diag(s) A diag(s)`` on the upper triangle, in place, by blocks."""
    p = A.shape[0]
    for k in range(0, p, block):
        e = min(k + block, p)
        A[k:e, k:] *= s[k:e, None]
        A[k:e, k:] *= s[None, k:]


def symmetrize_upper(A: np.ndarray, *, block: int = GRAM_BLOCK) -> np.ndarray:
    """Copy the upper triangle of ``A`` onto its lower one, in place, by blocks."""
    p = A.shape[0]
    for k in range(0, p, block):
        e = min(k + block, p)
        A[e:, k:e] = A[k:e, e:].T
        D = A[k:e, k:e]
        D[...] = np.triu(D) + np.triu(D, 1).T
    return A


def _copy_lower_to_upper(A, block=GRAM_BLOCK):
    p = A.shape[0]
    for k in range(0, p, block):
        e = min(k + block, p)
        A[k:e, e:] = A[e:, k:e].T
        D = A[k:e, k:e]
        D[...] = np.tril(D) + np.tril(D, -1).T


def _eigh(A):
    """Eigendecomposition of the symmetric ``A`` from its upper triangle."""
    with _single_thread_if_wide(A.shape[0]):
        return linalg.eigh(A, lower=False, check_finite=False)


_CONTROLLER = None


def single_threaded_blas():
    """A context with BLAS on one thread (for many small products in a row)."""
    global _CONTROLLER
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")
