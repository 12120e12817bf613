"""The factored model of a serial chain: per-joint rotations and rigid links.

A serial arm of ``n`` revolute joints is a product of per-joint factors: link
``k``'s frame is its parent's, moved by a constant transform onto joint
``k``'s axis and turned about that axis by ``q_k``. Each factor is a rotation
whose matrix is affine in ``(cos q_k, sin q_k)``: the degree-2 rational Bézier
map of one joint that the Kinematic Bézier Map is built from. Multiplied out,
the factors give the tensor-product bases of
:class:`~sklearn_kbm.KBMInverseDynamics`; kept as factors, the chain has
``4 (n - 1) + 2`` geometric parameters and ``10 n`` inertial ones, and the
torque is linear in the inertial ones (Newton-Euler's regressor).

The geometry ``theta`` is, in this order: the tilt ``beta`` and azimuth
``gamma`` of gravity in the frame of joint 0 (whose axis is ``z``), then for
each joint ``k = 1 .. n-1`` its modified Denavit-Hartenberg parameters
``(alpha_k, a_k, theta_k, d_k)``: the transform ``Rx(alpha) Tx(a) Rz(theta)
Tz(d)`` from link ``k-1``'s frame to joint ``k``'s, before ``Rz(q_k)``. Link
``k``'s inertial parameters are Pinocchio's ten, in its frame:
``m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz`` (inertia about
the frame's origin).

Everything is vectorised over samples and takes complex input, so that the
Jacobian in ``theta`` comes exact from the complex step.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "chain_frames",
    "chain_torques",
    "geometry_size",
    "gravity_vector",
    "joint_placements",
    "split_geometry",
]

#: The order of the inertia entries among the ten parameters of a link.
_INERTIA_ENTRIES = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))


def _cross(a, b, axis=-1):
    """``np.cross`` along ``axis`` (of length 3) without its axis moves
    (the one-sample calls of forward dynamics spend most time there)."""
    if axis != -1:
        a, b = np.moveaxis(a, axis, -1), np.moveaxis(b, axis, -1)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)
    return out if axis == -1 else np.moveaxis(out, -1, axis)


def geometry_size(n_joints: int) -> int:
    """Number of geometric parameters of an ``n_joints`` chain: ``4 (n-1) + 2``."""
    return 4 * (n_joints - 1) + 2


def split_geometry(theta, n_joints: int):
    """``(beta, gamma, dh)``: gravity's tilt and azimuth, and the
    ``(n_joints - 1, 4)`` table of ``(alpha, a, theta, d)`` (with leading
    axes of ``theta``, if any)."""
    theta = np.asarray(theta)
    dh = theta[..., 2:].reshape(theta.shape[:-1] + (n_joints - 1, 4))
    return theta[..., 0], theta[..., 1], dh


def gravity_vector(beta, gamma, g: float):
    """Gravity in the frame of joint 0: magnitude ``g``, tilted by ``beta``
    from ``-z`` towards azimuth ``gamma``."""
    sb = np.sin(beta)
    return g * np.stack([sb * np.cos(gamma), sb * np.sin(gamma), -np.cos(beta)], -1)


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack(
        [
            np.stack([one, zero, zero], -1),
            np.stack([zero, c, -s], -1),
            np.stack([zero, s, c], -1),
        ],
        -2,
    )


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack(
        [
            np.stack([c, -s, zero], -1),
            np.stack([s, c, zero], -1),
            np.stack([zero, zero, one], -1),
        ],
        -2,
    )


def _mv(R, v):
    """``R @ v`` row by row: ``(N, 3, 3)`` and ``(N, 3)`` or ``(N, 3, c)``."""
    if v.ndim == 2:
        return np.einsum("nij,nj->ni", R, v)
    return np.einsum("nij,njc->nic", R, v)


def _own_wrench_regressor(w, wd, acc):
    """``(N, 6, 10)``: the force and moment (about the origin) a link needs
    for angular velocity ``w``, angular acceleration ``wd`` and origin
    acceleration ``acc`` (gravity included), linear in its ten parameters."""
    N = w.shape[0]
    A = np.zeros((N, 6, 10), dtype=np.result_type(w, wd, acc))
    A[:, :3, 0] = acc
    eye = np.eye(3)
    for j in range(3):
        e = eye[j]
        # f = m acc + wd x mc + w x (w x mc);  n = mc x acc + ...
        A[:, :3, 1 + j] = _cross(wd, e) + _cross(w, _cross(w, e))
        A[:, 3:, 1 + j] = _cross(e, acc)
    for c, (i, j) in enumerate(_INERTIA_ENTRIES):
        # n = I wd + w x (I w) with the symmetric unit matrix of entry (i, j)
        Iw = np.zeros_like(w)
        Iwd = np.zeros_like(wd)
        Iw[:, i] += w[:, j]
        Iwd[:, i] += wd[:, j]
        if i != j:
            Iw[:, j] += w[:, i]
            Iwd[:, j] += wd[:, i]
        A[:, 3:, 4 + c] = Iwd + _cross(w, Iw)
    return A


def chain_torques(theta, q, qd, qdd, *, inertial=None, g: float = 9.81):
    """Joint torques of the chain, or their regressor on the inertial parameters.

    Parameters
    ----------
    theta : array-like of shape (n_geometry,) or (n_samples, n_geometry)
        The geometry (module docstring); one row per sample to evaluate
        several geometries at once. Real or complex.
    q, qd, qdd : ndarray of shape (n_samples, n_joints)
        Joint angles, velocities and accelerations.
    inertial : ndarray of shape (10 * n_joints,), optional
        The links' inertial parameters. Given: the torques. None: the
        regressor.
    g : float, default=9.81
        Gravity's magnitude.

    Returns
    -------
    out : ndarray of shape (n_samples, n_joints) or (n_samples, n_joints, 10 * n_joints)
        ``tau`` or ``Y`` with ``tau = Y @ inertial``.
    """
    N, n = q.shape
    beta, gamma, dh = split_geometry(theta, n)
    dtype = np.result_type(np.asarray(theta), q, qd, qdd)
    R, p = [_rot_z(q[:, 0])], [None]
    for k in range(1, n):
        alpha, a, th, d = (dh[..., k - 1, c] for c in range(4))
        R.append(np.broadcast_to(_rot_x(alpha), (N, 3, 3)) @ _rot_z(th + q[:, k]))
        p.append(
            np.broadcast_to(
                np.stack([a, -np.sin(alpha) * d, np.cos(alpha) * d], -1), (N, 3)
            )
        )
    w = np.zeros((N, 3), dtype)
    wd = np.zeros((N, 3), dtype)
    acc = np.broadcast_to(-gravity_vector(beta, gamma, g), (N, 3)).astype(dtype)
    own = []
    for k in range(n):
        Rt = np.swapaxes(R[k], 1, 2)
        if k:
            acc = acc + _cross(wd, p[k]) + _cross(w, _cross(w, p[k]))
        acc = _mv(Rt, acc)
        w_in, wd_in = _mv(Rt, w), _mv(Rt, wd)
        w = w_in.copy()
        w[:, 2] += qd[:, k]
        wd = wd_in.copy()  # + w_in x (qd_k z) + qdd_k z
        wd[:, 0] += w_in[:, 1] * qd[:, k]
        wd[:, 1] -= w_in[:, 0] * qd[:, k]
        wd[:, 2] += qdd[:, k]
        A = _own_wrench_regressor(w, wd, acc)
        own.append(A if inertial is None else A @ inertial[10 * k : 10 * k + 10])
    # back from the tip: a wrench of link k in frame k-1 is (R f, R n + p x R f)
    if inertial is not None:
        tau = np.empty((N, n), dtype)
        W = own[n - 1]
        tau[:, n - 1] = W[:, 5]
        for k in range(n - 1, 0, -1):
            f = _mv(R[k], W[:, :3])
            m = _mv(R[k], W[:, 3:]) + _cross(p[k], f)
            W = own[k - 1] + np.concatenate([f, m], 1)
            tau[:, k - 1] = W[:, 5]
        return tau
    Y = np.zeros((N, n, 10 * n), dtype)
    W = own[n - 1]
    Y[:, n - 1, 10 * (n - 1) :] = W[:, 5]
    for k in range(n - 1, 0, -1):
        f = _mv(R[k], W[:, :3])
        m = _mv(R[k], W[:, 3:]) + _cross(p[k][:, :, None], f, axis=1)
        W = np.concatenate([own[k - 1], np.concatenate([f, m], 1)], axis=2)
        Y[:, k - 1, 10 * (k - 1) :] = W[:, 5]
    return Y


def joint_placements(theta, n_joints: int):
    """``(R, p)``: each joint's fixed placement in its parent link's frame,
    ``(n_joints, 3, 3)`` and ``(n_joints, 3)`` (joint 0: the identity);
    link ``k``'s frame is then ``(R_k Rz(q_k), p_k)`` in its parent's."""
    _, _, dh = split_geometry(np.asarray(theta, dtype=float), n_joints)
    R = np.tile(np.eye(3), (n_joints, 1, 1))
    p = np.zeros((n_joints, 3))
    for k in range(1, n_joints):
        alpha, a, th, d = dh[k - 1]
        R[k] = _rot_x(np.array(alpha)) @ _rot_z(np.array(th))
        p[k] = [a, -np.sin(alpha) * d, np.cos(alpha) * d]
    return R, p


def chain_frames(theta, q):
    """Every link frame in the frame of joint 0 at angles ``q``
    ``(n_samples, n_joints)``: rotations ``(n_samples, n_joints, 3, 3)`` and
    origins ``(n_samples, n_joints, 3)``."""
    N, n = q.shape
    Rj, pj = joint_placements(theta, n)
    R = np.empty((N, n, 3, 3))
    p = np.empty((N, n, 3))
    Rk, pk = np.tile(np.eye(3), (N, 1, 1)), np.zeros((N, 3))
    for k in range(n):
        pk = pk + Rk @ pj[k]
        Rk = Rk @ Rj[k] @ _rot_z(q[:, k])
        R[:, k], p[:, k] = Rk, pk
    return R, p
