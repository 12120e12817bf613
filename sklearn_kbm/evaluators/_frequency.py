"""The evaluators' basis: ``cos(k . theta)`` and ``sin(k . theta)``.

The models' Fourier basis is a tensor product of per-joint factors
``[1, cos, sin, cos 2, sin 2]``; its span is also spanned by the real
exponentials ``cos(k . theta)``, ``sin(k . theta)`` over the integer vectors
``k`` with ``|k_j| <= D`` (one of each pair ``k, -k``). This basis is cheaper
at one sample (one ``cos`` and one ``sin`` call on ``K theta``, no tensor
product), its derivatives are one swap of each pair (``d cos(k . theta) /
d theta_l = -k_l sin(k . theta)``), and the map from the tensor-product
coefficients is exact: every product of cosines and sines is a sum of
cosines and sines of sums with weights ``+-1/2**r``.

Layout (``size = (2D + 1)**m + 1`` entries for ``m`` joints): ``[1, 0]``
(the constant and a slot that is always 0), then ``(cos, sin)`` pairs. The
frequencies are ordered so that the functions of the last ``t`` joints come
first (a prefix of ``(2D + 1)**t + 1`` entries, for every ``t``): a model
whose term does not depend on the first joints reads only a prefix. The
same layout is the ``float`` view of the complex values ``exp(i k . theta)``
of the chosen ``k``, which is how it is computed when there are many.
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["FrequencyBasis"]

#: above this many pairs the complex tensor product is cheaper than cos/sin
#: (measured: 1,094 pairs 18 against 14 us, 1,563 pairs 14 against 19 us)
_COMPLEX_FROM = 1200


def _frequencies(m, D):
    """The chosen ``k`` (one per pair ``+-k``) in prefix order, ``(r, m)``."""
    digits = list(range(D + 1)) + list(range(-1, -D - 1, -1))
    if m == 0:
        return np.zeros((1, 0), dtype=int)
    reps = [[0] * (m - 1) + [k] for k in range(D + 1)]  # the last joint
    for j in range(m - 2, -1, -1):  # then joint j with k_j > 0, any rest
        rest = itertools.product(digits, repeat=m - 1 - j)
        reps += [
            [0] * j + [kj] + list(a)
            for kj, a in itertools.product(range(1, D + 1), list(rest))
        ]
    return np.array(reps, dtype=int)


class FrequencyBasis:
    """``cos(k . (q - center))``, ``sin(...)`` of joints ``first .. n-1``.

    Parameters
    ----------
    center : ndarray of shape (n_joints,)
        The angle each joint is centred on (its length sets ``n_joints``).
    max_freq : int
        ``D``: the largest ``|k_j|`` (1 for the degree-2 basis, 2 for
        degree 4).
    first : int, default=0
        The joints ``first .. n-1`` span the basis; when ``first`` is 1,
        calls also return ``[cos, sin]`` of joint 0 (the ``head``).
    """

    def __init__(self, center, *, max_freq, first=0):
        self.center = np.asarray(center, dtype=float).copy()
        n = self.center.shape[0]
        self.n_joints, self.first, self.max_freq = n, first, max_freq
        m = n - first
        self.reps = _frequencies(m, max_freq)
        r = self.reps.shape[0]
        self.size = 2 * r
        # frequency of every entry with respect to every joint (size, n)
        K = np.zeros((r, n))
        K[:, first:] = self.reps
        self.K = np.repeat(K, 2, axis=0)
        self.K[:2] = 0.0
        # the phases of the pairs (and of the head): K q - K center
        Kp = K[1:]
        if first == 1:
            Kp = np.vstack([Kp, np.eye(1, n)])
        self._Kp = np.ascontiguousarray(Kp)
        self._c0 = Kp @ self.center
        self._ph = np.empty(Kp.shape[0])
        self._buf = np.zeros(2 * (Kp.shape[0] + 1))
        self._buf[0] = 1.0
        self.values = self._buf[: self.size]
        self.head = self._buf[self.size :] if first == 1 else None
        self._complex = m >= 1 and r > _COMPLEX_FROM
        if self._complex:
            self._setup_complex(m, r)

    # ----------------------------------------------------------- evaluation
    def __call__(self, q):
        """The basis at ``q`` (an internal buffer: ``values``; ``head``)."""
        if self._complex:
            return self._complex_call(q)
        ph, buf = self._ph, self._buf
        np.dot(self._Kp, q, out=ph)
        ph -= self._c0
        np.cos(ph, out=buf[2::2])
        np.sin(ph, out=buf[3::2])
        return self.values

    def rows(self, Q):
        """The basis of every row of ``Q`` (m, n): ``(m, size)`` and head ``(m, 2)``."""
        ph = Q @ self._Kp.T - self._c0
        out = np.zeros((Q.shape[0], 2 * (ph.shape[1] + 1)))
        out[:, 0] = 1.0
        out[:, 2::2], out[:, 3::2] = np.cos(ph), np.sin(ph)
        return out[:, : self.size], (out[:, self.size :] if self.first else None)

    def _setup_complex(self, m, r):
        D, n = self.max_freq, self.n_joints
        w = 2 * D + 1
        self._kvec = np.array(list(range(D + 1)) + list(range(-1, -D - 1, -1)))
        self._E = np.empty((n, w), dtype=complex)
        self._theta = np.empty(n)
        # z: the chosen exp(i k theta) (and the head), whose float view is buf
        z = self._buf.view(complex)
        # All(j..): the full tensor of joints j..n-1 (joint j most significant)
        self._all = {n - 1: self._E[n - 1]}
        for j in range(n - 2, self.first, -1):
            self._all[j] = np.empty((w, w ** (n - 1 - j)), dtype=complex)
        # the blocks of z: joint j's k_j in 1..D times All(j+1..)
        self._blocks, start = [], D + 1
        for j in range(n - 2, self.first - 1, -1):
            size = D * w ** (n - 1 - j)
            self._blocks.append((j, z[start : start + size].reshape(D, -1)))
            start += size
        assert start == r
        self._z = z

    def _complex_call(self, q):
        D, n, E, th = self.max_freq, self.n_joints, self._E, self._theta
        np.subtract(q, self.center, out=th)
        np.exp(np.multiply.outer(th, 1j * self._kvec), out=E)
        z = self._z
        z[: D + 1] = E[n - 1, : D + 1]
        for j in range(n - 2, self.first, -1):
            np.multiply(E[j][:, None], self._all[j + 1].reshape(-1), out=self._all[j])
        for j, block in self._blocks:
            np.multiply(E[j, 1 : D + 1, None], self._all[j + 1].reshape(-1), out=block)
        if self.first == 1:
            z[-1] = E[0, 1]
        return self.values

    # ------------------------------------------------------------ structure
    def prefix(self, t):
        """Number of leading entries that hold the functions of the last ``t`` joints."""
        return (2 * self.max_freq + 1) ** t + 1

    def grid(self, max_freq):
        """Indices of the entries with every ``|k_j| <= max_freq`` (not the 0 slot)."""
        keep = np.all(np.abs(self.reps) <= max_freq, axis=1)
        idx = np.flatnonzero(np.repeat(keep, 2))
        return idx[idx != 1]

    def from_product(self, C):
        """Coefficients ``C`` (r, (2D+1)**m) of the tensor-product basis
        (per joint ``[1, cos, sin, cos 2, sin 2, ...]``, joint ``first`` most
        significant) in this basis: ``(r, size)``, exactly (weights
        ``+-1/2**j``; only the sums round)."""
        D, m = self.max_freq, self.n_joints - self.first
        w = 2 * D + 1
        # one joint: product function a in terms of exp(i k theta), k in kvec
        P = np.zeros((w, w), dtype=complex)
        P[0, 0] = 1.0
        for t in range(1, D + 1):
            pos, neg = t, D + t  # indices of k = t and k = -t
            P[2 * t - 1, pos] = P[2 * t - 1, neg] = 0.5
            P[2 * t, pos], P[2 * t, neg] = -0.5j, 0.5j
        C = np.asarray(C, dtype=float)
        Z = C.reshape(C.shape[0], *([w] * m)).astype(complex)
        for axis in range(1, m + 1):
            Z = np.moveaxis(np.tensordot(Z, P, axes=([axis], [0])), -1, axis)
        Z = Z.reshape(C.shape[0], -1)
        digit = np.where(self.reps >= 0, self.reps, D - self.reps)
        ndig = np.where(self.reps <= 0, -self.reps, D + self.reps)
        shape = (w,) * m
        pos = np.ravel_multi_index(digit.T, shape) if m else np.zeros(1, int)
        neg = np.ravel_multi_index(ndig.T, shape) if m else np.zeros(1, int)
        out = np.empty((C.shape[0], self.size))
        out[:, 0::2] = (Z[:, pos] + Z[:, neg]).real
        out[:, 1::2] = -(Z[:, pos] - Z[:, neg]).imag
        out[:, 0] = Z[:, pos[0]].real
        out[:, 1] = 0.0
        return out
