"""The Lagrangian regressor: inverse dynamics linear in one shared parameter vector.

User guide, :ref:`lagrangian-structure`. With the inertia matrix ``M`` and the potential
``V`` written in KBM bases,

    M_ab(q) = Psi_a(q_{a+1..n-1}) theta_ab         (a <= b, degree 4)
    V(q)    = Phi(q) theta_V                        (degree 2, no constant)

the torques ``Q = M qdd + Mdot qd - 1/2 d/dq (qd^T M qd) + dV/dq`` are linear
in ``theta = (theta_ab ..., theta_V [, friction])``. For each sample the
regressor ``Y`` of shape ``(n, p)`` gives ``Q = Y theta``. ``M`` is symmetric
by construction (one block per pair ``a <= b``) and ``M_ab`` does not depend on
``q_0 .. q_a``.
"""

from __future__ import annotations

import numpy as np

from ._basis import joint_factors, n_basis_functions, tensor_from_factors
from ._columns import ColumnLayout, Segment
from ._friction import coulomb_columns, motor_velocities, stribeck_factor

__all__ = ["LagrangianLayout", "lagrangian_regressor", "serial_chain_support"]

TERMS = ("inertia", "coriolis", "gravity", "viscous", "coulomb", "stribeck")


class LagrangianLayout:
    """Column layout of the shared parameter vector.

    Attributes
    ----------
    pairs : list of (a, b, start, stop)
        Block of ``M_ab`` (basis over joints ``a+1 .. n-1``).
    gravity : (start, stop)
        Block of ``V`` (degree-2 basis over all joints, one column dropped:
        the constant in the Fourier basis, ``B2_0 ... B2_0`` in the Bézier
        basis, which with the other functions still spans every non-constant
        potential).
    viscous : (start, stop) or None
        ``n`` columns ``qd_i``; column ``i`` acts on torque ``i`` only.
    coulomb : (start, stop) or None
        ``2 n`` columns ``[qd_i > 0]`` then ``[qd_i < 0]``: Coulomb friction
        with a different level for each direction (as in the toolbox's PUMA).
    stribeck : (start, stop) or None
        ``2 n`` columns ``[qd_i > 0] g(qd_i)`` then ``[qd_i < 0] g(qd_i)``,
        ``g = exp(-(qd / v_s)^2)``: the Stribeck levels.
    stribeck_velocity : float or None
        Their ``v_s``.
    transmission : ndarray of shape (n, n) or None
        With ``R``, friction column ``k`` is motor ``k``'s: a function of
        ``u_k = (R qd)_k`` acting on torque ``i`` with ``R[k, i]``.
    n_params : int
        Columns of the full layout (``support`` included or not).
    serial_chain : bool
        Whether the model keeps only the columns of ``support``.
    support : ndarray of int or None
        With ``serial_chain``, the columns a serial chain of revolute joints
        can have (:func:`serial_chain_support`); the others are zero.
    columns : ColumnLayout
        Per-column description (blocks ``"M_ab"``, ``"V"``, ``"viscous"``,
        ``"coulomb"``; joints; orders) and the change of basis.
    """

    transmission = stribeck = stribeck_velocity = support = None  # older files
    serial_chain = False

    def __init__(
        self,
        n_joints: int,
        *,
        friction=(),
        transmission=None,
        stribeck_velocity=None,
        serial_chain=False,
    ):
        n = n_joints
        self.serial_chain = bool(serial_chain)
        self.transmission = transmission
        self.stribeck_velocity = stribeck_velocity
        self.n_joints = n
        self.pairs = []
        col = 0
        for a in range(n):
            K = n_basis_functions(4, n - 1 - a)
            for b in range(a, n):
                self.pairs.append((a, b, col, col + K))
                col += K
        self.inertia_params = col
        nv = n_basis_functions(2, n) - 1
        self.gravity = (col, col + nv)
        col += nv
        self.viscous = self.coulomb = None
        if "viscous" in friction:
            self.viscous = (col, col + n)
            col += n
        if "coulomb" in friction:
            self.coulomb = (col, col + 2 * n)
            col += 2 * n
        self.stribeck = None
        if "stribeck" in friction:
            self.stribeck = (col, col + 2 * n)
            col += 2 * n
        self.n_params = col
        segments = [
            Segment(f"M_{a}{b}", tuple(range(a + 1, n)), 4) for a, b, _, _ in self.pairs
        ]
        segments.append(Segment("V", tuple(range(n)), 2, drop_first=True))
        if self.viscous is not None:
            segments.append(Segment("viscous", (), n_mult=n))
        if self.coulomb is not None:
            segments.append(Segment("coulomb", (), n_mult=2 * n))
        if self.stribeck is not None:
            segments.append(Segment("stribeck", (), n_mult=2 * n))
        self.columns = ColumnLayout(segments, n)
        self.support = serial_chain_support(self) if serial_chain else None


def serial_chain_support(layout) -> np.ndarray:
    """The columns a serial chain of revolute joints can use (sorted indices).

    ``M_ab`` (``a <= b``) of a serial chain has at most the first harmonic of
    each joint ``a+1 .. b`` (it enters through one rotation between the axes
    of joints ``a`` and ``b``) and the second of each joint ``b+1 .. n-1``
    (twice, through the inertia of the links beyond ``b``): of its degree-4
    Fourier columns, those whose digit of a joint ``a+1 .. b`` is a
    frequency above 1 are zero for every such arm. The potential and the
    friction keep every column.
    """
    keep = np.ones(layout.n_params, dtype=bool)
    n = layout.n_joints
    for a, b, start, stop in layout.pairs:
        k = n - 1 - a  # joints a+1 .. n-1, joint a+1 the most significant
        idx = np.arange(stop - start)[:, None]
        digits = (idx // 5 ** np.arange(k - 1, -1, -1)) % 5
        # Fourier digits: 0 -> 1, 1 -> cos, 2 -> sin, 3 -> cos 2q, 4 -> sin 2q
        keep[start:stop] = np.all(digits[:, : b - a] <= 2, axis=1)
    return np.flatnonzero(keep)


def _tensor_columns(V, dV, local):
    """Columns ``local`` of the tensor basis of factors ``V`` (m, k, d+1) and
    their derivatives: ``(m, s)`` and ``(m, s, k)`` (joint 0 the most
    significant digit, as in :func:`~._basis.tensor_from_factors`)."""
    m, k, d1 = V.shape
    digits = np.empty((local.size, k), dtype=int)
    rest = np.asarray(local, dtype=int).copy()
    for j in range(k - 1, -1, -1):
        digits[:, j] = rest % d1
        rest //= d1
    joint = np.arange(k)[None, :]
    F = V[:, joint, digits]  # (m, s, k): factor of joint j in column c
    dF = dV[:, joint, digits]
    Psi = np.prod(F, axis=2) if k else np.ones((m, local.size))
    dPsi = np.empty((m, local.size, k))
    for j in range(k):
        G = F.copy()
        G[:, :, j] = dF[:, :, j]
        dPsi[:, :, j] = np.prod(G, axis=2)
    return Psi, dPsi


def lagrangian_regressor(
    Q,
    Qd,
    Qdd,
    layout: LagrangianLayout,
    *,
    basis,
    gamma,
    center,
    terms=TERMS,
    columns=None,
    coulomb_velocity=0.0,
) -> np.ndarray:
    """Regressor ``Y`` of shape ``(m, n, p)`` with ``tau[s] = Y[s] @ theta``.

    ``terms`` selects the parts: ``"inertia"`` (``M qdd``), ``"coriolis"``
    (``Mdot qd - 1/2 d(qd^T M qd)/dq``), ``"gravity"`` (``dV/dq``),
    ``"viscous"`` and ``"coulomb"`` (if the layout has them; the Coulomb
    columns of :func:`~._friction.coulomb_columns` with ``coulomb_velocity``;
    of the motor velocities with the layout's transmission) and
    ``"stribeck"`` (those columns times ``exp(-(u / v_s)^2)``, the layout's
    ``stribeck_velocity``).
    ``columns``
    (sorted indices) computes only those columns: ``Y`` is then
    ``(m, n, columns.size)``, at a cost proportional to their number (the
    design of a sparse model).
    """
    m, n = Q.shape
    subset = columns is not None
    cols = np.asarray(columns, dtype=int) if subset else None
    Y = np.zeros((m, n, cols.size if subset else layout.n_params))

    def positions(start, stop):
        """Output positions of the layout's columns ``start:stop`` and their
        indices within it."""
        if not subset:
            return slice(start, stop), None
        a, b = np.searchsorted(cols, [start, stop])
        return slice(a, b), cols[a:b] - start

    gamma = np.broadcast_to(np.asarray(gamma, dtype=float), (n,))
    center = np.broadcast_to(np.asarray(center, dtype=float), (n,))
    want_M = "inertia" in terms
    want_C = "coriolis" in terms
    if want_M or want_C:
        # every joint's degree-4 factors once; M_ab uses joints a+1 .. n-1
        V4, dV4 = joint_factors(
            Q, degree=4, gamma=gamma, center=center, basis=basis, derivative=True
        )
        by_a = {}
        for a, b, start, stop in layout.pairs:
            blk, local = positions(start, stop)
            if blk.stop == blk.start:
                continue
            J = slice(a + 1, n)
            if subset:
                Psi, dPsi = _tensor_columns(V4[:, J], dV4[:, J], local)
                Psi_dot = np.einsum("mkl,ml->mk", dPsi, Qd[:, J])
            else:
                if a not in by_a:
                    Psi, dPsi = tensor_from_factors(V4[:, J], dV4[:, J])
                    # time derivative of every basis function: sum_l dPsi_l qd_l
                    Psi_dot = np.einsum("mkl,ml->mk", dPsi, Qd[:, J])
                    by_a[a] = (Psi, dPsi, Psi_dot)
                Psi, dPsi, Psi_dot = by_a[a]
            if want_M:
                Y[:, a, blk] += Psi * Qdd[:, b, None]
                if a != b:
                    Y[:, b, blk] += Psi * Qdd[:, a, None]
            if want_C:
                Y[:, a, blk] += Psi_dot * Qd[:, b, None]
                if a != b:
                    Y[:, b, blk] += Psi_dot * Qd[:, a, None]
                s = Qd[:, a] * Qd[:, b] if a != b else 0.5 * Qd[:, a] ** 2
                # - 1/2 d/dq_i (qd^T M qd): only joints i > a appear in M_ab
                Y[:, a + 1 :, blk] -= np.transpose(dPsi, (0, 2, 1)) * s[:, None, None]
    if "gravity" in terms:
        start, stop = layout.gravity
        blk, local = positions(start, stop)
        if blk.stop > blk.start:
            _, dPhi = tensor_from_factors(
                *joint_factors(
                    Q,
                    degree=2,
                    gamma=gamma,
                    center=center,
                    basis=basis,
                    derivative=True,
                )
            )
            dPhi = dPhi[:, 1:, :] if local is None else dPhi[:, local + 1, :]
            Y[:, :, blk] = np.transpose(dPhi, (0, 2, 1))
    R = layout.transmission
    U = motor_velocities(Qd, R)
    for name, width in (("viscous", n), ("coulomb", 2 * n), ("stribeck", 2 * n)):
        span = getattr(layout, name)
        if span is None or name not in terms:
            continue
        if name == "viscous":
            parts = (U,)
        else:
            parts = coulomb_columns(U, coulomb_velocity)
            if name == "stribeck":
                g = stribeck_factor(U, layout.stribeck_velocity)
                parts = tuple(p * g for p in parts)
        full = np.zeros((m, n, width))
        idx = np.arange(n)
        for c, u in enumerate(parts):
            if R is None:
                full[:, idx, c * n + idx] = u
            else:  # motor k's column acts on torque i with R[k, i]
                full[:, :, c * n : (c + 1) * n] = R.T[None] * u[:, None, :]
        blk, local = positions(*span)
        Y[:, :, blk] = full if local is None else full[:, :, local]
    return Y


def inertia_from_params(Q, theta, layout, *, basis, gamma, center) -> np.ndarray:
    """``M(q)`` of shape ``(m, n, n)``, symmetric by construction."""
    m, n = Q.shape
    gamma = np.broadcast_to(np.asarray(gamma, dtype=float), (n,))
    center = np.broadcast_to(np.asarray(center, dtype=float), (n,))
    M = np.empty((m, n, n))
    V4, _ = joint_factors(Q, degree=4, gamma=gamma, center=center, basis=basis)
    cache = {}
    for a, b, start, stop in layout.pairs:
        if a not in cache:
            cache[a] = tensor_from_factors(V4[:, a + 1 :])
        M[:, a, b] = M[:, b, a] = cache[a] @ theta[start:stop]
    return M
