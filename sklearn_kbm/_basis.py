"""Per-joint rational Bézier and Fourier bases, tensor products and derivatives.

The symbols follow the user guide (section "What a Kinematic Bézier Map is"). For one joint angle ``theta`` (measured
from a centre ``c``) the degree-``d`` rational Bézier basis of the KBM is

    phi_i(theta) = w_i B_i^d(t) / sum_k w_k B_k^d(t),   t = tau_gamma(theta - c)

with ``tau_gamma(theta) = 1/2 + tan(theta/2) sqrt((1+gamma)/(1-gamma)) / 2`` and
weights ``w = (1, gamma, 1)`` (d = 2) or ``(1, gamma, (1+2 gamma^2)/3, gamma, 1)``
(d = 4).

Evaluation does not form ``tan``: with ``s = sqrt((1+gamma)/(1-gamma))``,
``C = cos(theta/2)`` and ``S = sin(theta/2)``, the homogeneous Bernstein
arguments ``T = C + s S`` (proportional to ``t``) and ``U = C - s S``
(proportional to ``1 - t``) give the same ratio, and the denominator is the
constant ``(2 (1 + gamma))^(d/2)``. Every basis function is therefore a
trigonometric polynomial evaluated without a singularity, also at
``theta = pi`` where ``t`` itself is infinite.
"""

from __future__ import annotations

from math import comb

import numpy as np

__all__ = [
    "MAX_FEATURES",
    "check_gamma",
    "check_center",
    "joint_factors",
    "univariate_basis",
    "tensor_basis",
    "tensor_from_factors",
    "n_basis_functions",
    "basis_function_names",
]

#: Largest number of basis columns any transformer of this package will build.
#: ``5**10`` (about 9.8 million columns) is far beyond what a least-squares fit
#: can use; a request above it fails before anything is allocated.
MAX_FEATURES = 5**10

#: Largest feature matrix, in bytes of float64, that a transform may allocate.
MAX_OUTPUT_BYTES = 16 * 2**30


def _per_joint(value, n_joints: int, name: str) -> np.ndarray:
    """A scalar or one value per joint, as an array of shape ``(n_joints,)``."""
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        return np.full(n_joints, float(v))
    if v.ndim != 1 or v.shape[0] != n_joints:
        raise ValueError(
            f"{name} must be a scalar or have one value per joint; got shape "
            f"{v.shape} for {n_joints} joints."
        )
    return v


def check_gamma(gamma, n_joints: int) -> np.ndarray:
    """Return ``gamma`` as an array of one value per joint, or raise ValueError."""
    g = _per_joint(gamma, n_joints, "gamma")
    if not np.all(np.isfinite(g)) or np.any(g == 0) or np.any(np.abs(g) >= 1):
        raise ValueError(
            f"gamma must satisfy 0 < |gamma| < 1 for every joint; got {g.tolist()}."
        )
    return g


def check_center(center, n_joints: int) -> np.ndarray:
    """Return the angular centre as an array of one value per joint."""
    c = _per_joint(center, n_joints, "center")
    if not np.all(np.isfinite(c)):
        raise ValueError(f"center must be finite; got {c.tolist()}.")
    return c


def bezier_weights(degree: int, gamma: float) -> np.ndarray:
    """KBM weights of one joint: ``(1, g, 1)`` or ``(1, g, (1+2g^2)/3, g, 1)``."""
    if degree == 2:
        return np.array([1.0, gamma, 1.0])
    if degree == 4:
        return np.array([1.0, gamma, (1.0 + 2.0 * gamma**2) / 3.0, gamma, 1.0])
    raise ValueError(f"degree must be 2 or 4; got {degree}.")


def joint_factors(
    Q: np.ndarray,
    *,
    degree: int,
    gamma,
    center=0.0,
    basis: str = "bezier",
    derivative: bool = False,
):
    """Per-joint bases of all joints at once (vectorised over samples and joints).

    Parameters
    ----------
    Q : ndarray of shape (m, k)
    degree : {2, 4}
    gamma, center : float or array of shape (k,)
    basis : {"bezier", "fourier"}
    derivative : bool

    Returns
    -------
    V : ndarray of shape (m, k, degree + 1)
        ``V[:, j, i]`` is function ``i`` of joint ``j``.
    dV : ndarray of shape (m, k, degree + 1) or None
        Derivatives with respect to each joint's own angle (if ``derivative``).
    """
    Q = np.asarray(Q, dtype=float)
    if degree not in (2, 4):
        raise ValueError(f"degree must be 2 or 4; got {degree}.")
    m, k = Q.shape
    gamma = check_gamma(gamma, k) if k else np.zeros(0)
    theta = Q - (check_center(center, k) if k else np.zeros(0))
    i = np.arange(degree + 1)
    if basis == "fourier":
        c1, s1 = np.cos(theta), np.sin(theta)
        cols = [np.ones_like(theta), c1, s1]
        dcols = [np.zeros_like(theta), -s1, c1]
        if degree == 4:
            c2, s2 = c1 * c1 - s1 * s1, 2.0 * s1 * c1
            cols += [c2, s2]
            dcols += [-2.0 * s2, 2.0 * c2]
        V = np.stack(cols, axis=-1)
        return (V, np.stack(dcols, axis=-1)) if derivative else (V, None)
    if basis != "bezier":
        raise ValueError(f"basis must be 'bezier' or 'fourier'; got {basis!r}.")
    sc = np.sqrt((1.0 + gamma) / (1.0 - gamma))  # (k,)
    half_c, half_s = np.cos(theta / 2), np.sin(theta / 2)
    T = half_c + sc * half_s  # proportional to t
    U = half_c - sc * half_s  # proportional to 1 - t
    w = (
        np.stack([bezier_weights(degree, g) for g in gamma])
        if k
        else np.ones((0, degree + 1))
    )
    binom = np.array([comb(degree, j) for j in i], dtype=float)
    coef = w * binom / ((2.0 * (1.0 + gamma)) ** (degree // 2))[:, None]  # (k, d+1)
    Tpow, Upow = _powers(T, degree), _powers(U, degree)  # [..., j] = T^j, U^j
    Tp, Up = Tpow, Upow[..., ::-1]  # T^i and U^(d-i)
    V = coef * Tp * Up
    if not derivative:
        return V, None
    dT = (0.5 * (-half_s + sc * half_c))[..., None]
    dU = (0.5 * (-half_s - sc * half_c))[..., None]
    Tm = Tpow[..., np.maximum(i - 1, 0)]  # T^(i-1)
    Um = Upow[..., np.maximum(degree - i - 1, 0)]  # U^(d-i-1)
    dV = coef * (i * Tm * Up * dT + (degree - i) * Tp * Um * dU)
    return V, dV


def _powers(T, degree):
    """``out[..., j] = T ** j`` for ``j = 0..degree`` by repeated products."""
    out = np.empty(T.shape + (degree + 1,))
    out[..., 0] = 1.0
    for j in range(1, degree + 1):
        out[..., j] = out[..., j - 1] * T
    return out


def univariate_basis(
    theta: np.ndarray,
    *,
    degree: int,
    gamma: float = 0.5,
    basis: str = "bezier",
    derivative: bool = False,
):
    """Basis of one joint at angles ``theta`` (already centred).

    Returns ``values`` of shape ``(m, degree + 1)`` and, if ``derivative``,
    also their derivatives with respect to ``theta`` (same shape).
    """
    theta = np.asarray(theta, dtype=float).reshape(-1, 1)
    V, dV = joint_factors(
        theta, degree=degree, gamma=gamma, basis=basis, derivative=derivative
    )
    return (V[:, 0], dV[:, 0]) if derivative else V[:, 0]


def n_basis_functions(degree: int, n_joints: int) -> int:
    """Number of tensor-product functions, ``(degree + 1) ** n_joints``."""
    return (degree + 1) ** n_joints


def tensor_from_factors(V: np.ndarray, dV: np.ndarray | None = None):
    """Tensor product of per-joint factors ``V`` (m, k, d+1) from :func:`joint_factors`.

    Returns ``Phi`` of shape ``(m, (d+1)**k)`` and, if ``dV`` is given, ``dPhi``
    of shape ``(m, (d+1)**k, k)``.
    """
    m, k, _ = V.shape
    factors = [V[:, j] for j in range(k)]
    Phi = _kron_rows(factors, m)
    if dV is None:
        return Phi
    dPhi = np.empty(Phi.shape + (k,))
    for j in range(k):
        dPhi[:, :, j] = _kron_rows(factors[:j] + [dV[:, j]] + factors[j + 1 :], m)
    return Phi, dPhi


def tensor_basis(
    Q: np.ndarray,
    *,
    degree: int,
    gamma,
    center=0.0,
    basis: str = "bezier",
    derivative: bool = False,
):
    """Tensor-product basis over the columns (joints) of ``Q``.

    Parameters
    ----------
    Q : ndarray of shape (m, k)
        Joint angles; ``k`` may be 0 (the basis is then the constant 1).
    degree : {2, 4}
    gamma, center : float or array of shape (k,)
    basis : {"bezier", "fourier"}
    derivative : bool
        Also return the derivatives with respect to each joint angle.

    Returns
    -------
    Phi : ndarray of shape (m, (degree + 1) ** k)
        Joint 0 is the most significant digit of the column index.
    dPhi : ndarray of shape (m, (degree + 1) ** k, k)
        Only if ``derivative``; ``dPhi[:, :, j] = dPhi / dQ[:, j]``.
    """
    V, dV = joint_factors(
        Q, degree=degree, gamma=gamma, center=center, basis=basis, derivative=derivative
    )
    return tensor_from_factors(V, dV) if derivative else tensor_from_factors(V)


def _kron_rows(factors, m: int) -> np.ndarray:
    """Row-wise Kronecker product of a list of ``(m, d_j)`` matrices."""
    out = np.ones((m, 1))
    for f in factors:
        out = (out[:, :, None] * f[:, None, :]).reshape(m, -1)
    return out


def basis_function_names(
    joint_names, *, degree: int, basis: str = "bezier"
) -> list[str]:
    """Readable names of the tensor-product functions, in column order.

    Bézier: ``"B4_2(q1) B4_0(q2)"``, the Bernstein index of each joint.
    Fourier: the product of the non-constant factors, e.g. ``"cos(q0) sin2(q1)"``;
    the all-constant function is ``"1"``.
    """
    if basis == "bezier":
        per = [
            [f"B{degree}_{i}({name})" for i in range(degree + 1)]
            for name in joint_names
        ]
    else:
        per = [
            ["", f"cos({name})", f"sin({name})", f"cos2({name})", f"sin2({name})"][
                : degree + 1
            ]
            for name in joint_names
        ]
    names = [""]
    for opts in per:
        names = [f"{a} {b}".strip() for a in names for b in opts]
    return [nm if nm else "1" for nm in names]


def check_n_columns(n_columns: int, n_samples: int, what: str) -> None:
    """Raise ValueError before allocating an oversized feature matrix."""
    if n_columns > MAX_FEATURES:
        raise ValueError(
            f"{what} would have {n_columns} columns, more than the limit "
            f"MAX_FEATURES = {MAX_FEATURES}; use fewer joints."
        )
    nbytes = n_columns * max(n_samples, 1) * 8
    if nbytes > MAX_OUTPUT_BYTES:
        raise ValueError(
            f"{what} of {n_samples} samples x {n_columns} columns would need "
            f"{nbytes / 2**30:.1f} GiB, more than the limit of "
            f"{MAX_OUTPUT_BYTES / 2**30:.0f} GiB; transform in smaller batches."
        )
