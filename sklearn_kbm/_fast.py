"""Control-rate evaluators: a fitted model as explicit coefficient arrays.

``predict`` validates its input and builds the whole design; a controller
calls the model once per step with one sample, where that overhead is most of
the cost. These evaluators are built once from a fitted model and then do
only arithmetic, in the Fourier basis (any fitted basis is mapped to it
exactly): the torque of the paper's structure is

    tau = W [u (x) b4(q_2..q_n), b2(q), qd, [qd > 0], [qd < 0]]

with ``u = [qdd, qd_j qd_k (j <= k)]``, ``b4`` and ``b2`` the tensor-product
trigonometric bases of degree 4 and 2. The Lagrangian structure's torques lie
in the same span (its ``M``, ``C`` and ``g`` are trigonometric polynomials of
those degrees), so its evaluator is the paper's with coefficients mapped
exactly from the Lagrangian parameters (``_paper_map``); the structural zeros
of that map are skipped (``_prefix_groups``).
"""

from __future__ import annotations

from math import cos, sin

import numpy as np
from scipy.linalg import blas

__all__ = ["PositionEvaluator", "TorqueEvaluator"]


class _Tensor:
    """Tensor product of the rows of a ``(k, d)`` array (row 0 most
    significant) into preallocated buffers: one call per row, from the last
    row, so that every call has a long inner loop."""

    def __init__(self, k, d):
        self._stages = [np.empty((d, d ** (k - 1 - j))) for j in range(k - 2, -1, -1)]

    def __call__(self, V):
        t = V[-1]
        for j, buf in zip(range(V.shape[0] - 2, -1, -1), self._stages):
            np.multiply(V[j][:, None], t, out=buf)
            t = buf.reshape(-1)
        return t


#: Order of one joint's degree-4 factors inside the evaluators: cosines
#: first, so that ``cos([theta, 2 theta])`` and ``sin(...)`` fill them in two
#: calls; ``_PERM[e]`` is the standard index ``[1, c, s, c2, s2]`` of slot ``e``.
_PERM = np.array([0, 1, 3, 2, 4])


class TorqueEvaluator:
    """One-sample (and small-batch) inverse dynamics of a fitted model.

    Built by :meth:`KBMInverseDynamics.fast_predictor`. Every term (inertia,
    Coriolis, gravity, friction) is folded into one coefficient array ``G``
    so that a call is: the factors ``cos``/``sin`` of ``theta`` and
    ``2 theta``, their tensor product over joints 2..n, a vector ``u`` of
    ``[qdd, qd qd^T, 1, cos theta_1, sin theta_1, qd, [qd > 0], [qd < 0]]``,
    and ``tau = (G b4) u``.

    Calls do no input validation: ``q``, ``qd``, ``qdd`` must be float64
    arrays of ``n_joints`` values each (``predict_rows``: an array of shape
    ``(m, 3 n_joints)``), in the model's units and column order. The
    evaluator is a snapshot: later ``fit`` or ``partial_fit`` calls on the
    model do not change it.

    Parameters
    ----------
    coef : ndarray of shape (n_joints, p)
        Fourier coefficients of the paper's structure ``B_(M,C,h)`` with
        ``terms``.
    n_joints : int
        Number of joints.
    terms : tuple of str
        The fitted terms, a subset of ``("inertia", "coriolis", "gravity",
        "viscous", "coulomb")`` in the order of ``coef``'s column blocks.
    center : float or ndarray of shape (n_joints,)
        The angle (radians) that each joint's Fourier factors are centred on.

    Attributes
    ----------
    coef : ndarray of shape (n_joints, p)
        The coefficients it was built from (:meth:`nlms_step` adapts an
        internal copy).
    """

    def __init__(self, coef, *, n_joints, terms, center):
        n = int(n_joints)
        self.n_joints = n
        self.terms = tuple(terms)
        self.coef = np.ascontiguousarray(coef, dtype=float)
        self.center = np.broadcast_to(np.asarray(center, dtype=float), (n,)).copy()
        K4 = 5 ** (n - 1)
        sizes = {
            "inertia": n * K4,
            "coriolis": n * (n + 1) // 2 * K4,
            "gravity": 3**n,
            "viscous": n,
            "coulomb": 2 * n,
        }
        self._sizes = sizes
        col = sum(sizes[t] for t in self.terms)
        if col != self.coef.shape[1]:
            raise ValueError(
                f"coef has {self.coef.shape[1]} columns; terms {self.terms} of "
                f"{n} joints need {col}."
            )
        # slots of u: qdd (n), qd qd^T (n^2), joint 1's factors (3), qd (n),
        # [qd > 0] (n), [qd < 0] (n)
        sl = {}
        k = 0
        for name, size in (
            ("inertia", n),
            ("coriolis", n * n),
            ("gravity", 3),
            ("viscous", n),
            ("coulomb", 2 * n),
        ):
            if name in self.terms:
                sl[name] = slice(k, k + size)
                k += size
        self._slots, self._k, self._K4 = sl, k, K4
        # which entries of G are the model's functions (the others stay 0)
        self._mask = np.ascontiguousarray(
            self._fold(np.ones((1, col)), n_out=1).reshape(k, K4) != 0
        ).astype(float)
        self._H = self._fold(self.coef)
        self._groups = _prefix_groups(self._H, K4, k)
        self._A = np.empty((2, n))
        self._Ft = np.ones((n, 5))  # per joint: 1, cos, cos 2, sin, sin 2
        self._F = self._Ft.T  # the same memory, a row per function
        self._tensor = _Tensor(n - 1, 5)
        u = self._u = np.empty(k)
        self._phi = np.empty((k, K4))
        # views of u that each call fills (None: the term is not fitted)
        self._u_qdd = u[sl["inertia"]] if "inertia" in sl else None
        self._u_qq = u[sl["coriolis"]].reshape(n, n) if "coriolis" in sl else None
        self._u_grav = None
        if "gravity" in sl:  # u[g:g+3] = joint 1's [1, cos, sin]
            u[sl["gravity"].start] = 1.0
            self._u_grav = u[sl["gravity"].start + 1 : sl["gravity"].stop]
        self._u_qd = u[sl["viscous"]] if "viscous" in sl else None
        self._u_sign = u[sl["coulomb"]].reshape(2, n) if "coulomb" in sl else None

    def _fold(self, coef, n_out=None):
        """Coefficients of the paper's columns to ``H`` (``n_out * k``, ``K4``)."""
        n, k, K4, sl = self.n_joints, self._k, self._K4, self._slots
        n_out = n if n_out is None else n_out
        blocks, col = {}, 0
        for t in self.terms:
            blocks[t] = coef[:, col : col + self._sizes[t]]
            col += self._sizes[t]
        G = np.zeros((n_out, k, K4))
        if "inertia" in blocks:
            G[:, sl["inertia"]] = blocks["inertia"].reshape(n_out, n, K4)
        if "coriolis" in blocks:
            j, i2 = np.triu_indices(n)
            G[:, sl["coriolis"].start + j * n + i2] = blocks["coriolis"].reshape(
                n_out, -1, K4
            )
        if "gravity" in blocks:
            # b2 over joints 2..n is the part of b4 with every digit < 3
            g = blocks["gravity"].reshape(n_out, 3, *([3] * (n - 1)))
            Gg = np.zeros((n_out, 3, *([5] * (n - 1))))
            Gg[(slice(None), slice(None), *([slice(0, 3)] * (n - 1)))] = g
            G[:, sl["gravity"]] = Gg.reshape(n_out, 3, K4)
        for name in ("viscous", "coulomb"):
            if name in blocks:
                G[:, sl[name], 0] = blocks[name]  # times the constant b4[0] = 1
        # the factors of joints 2..n in the evaluator's slot order
        Gt = G.reshape(n_out, k, *([5] * (n - 1)))
        for axis in range(2, n + 1):
            Gt = np.take(Gt, _PERM, axis=axis)
        return np.ascontiguousarray(Gt.reshape(n_out * k, K4))

    def __call__(self, q, qd, qdd):
        """Joint torques for one sample.

        Parameters
        ----------
        q, qd, qdd : ndarray of shape (n_joints,)

        Returns
        -------
        tau : ndarray of shape (n_joints,)
        """
        b, u = self._factors(q, qd, qdd)
        groups = self._groups
        if groups is None:
            return (self._H @ b).reshape(self.n_joints, self._k) @ u
        blocks, selectors, out, slot = groups
        z = np.concatenate([H @ b[sel] for H, sel in zip(blocks, selectors)])
        return np.bincount(out, weights=z * u[slot], minlength=self.n_joints)

    def nlms_step(self, q, qd, qdd, tau, *, learning_rate=1.0, epsilon=1e-8):
        """One normalised LMS step towards the measured torques ``tau``.

        ``coef += mu e phi^T / (epsilon + |phi|^2)`` on the evaluator's own
        Fourier coefficients (``phi``: the model's features at this sample,
        ``e``: the prediction error), so that it adapts inside a control loop.
        In Fourier coordinates the step is better conditioned than in the
        Bezier ones (the features are orthogonal over the circle); it is not
        the model's ``partial_fit``, whose steps are in its own basis.

        Parameters
        ----------
        q, qd, qdd, tau : ndarray of shape (n_joints,)
        learning_rate : float, default=1.0
            ``mu`` in (0, 2); 1 fits this sample exactly.
        epsilon : float, default=1e-8

        Returns
        -------
        tau_pred : ndarray of shape (n_joints,)
            The prediction before the step.
        """
        b, u = self._factors(q, qd, qdd)
        n = self.n_joints
        phi = self._phi
        np.multiply(u[:, None], b, out=phi)
        phi *= self._mask
        phi = phi.reshape(-1)
        Hn = self._H.reshape(n, -1)  # a view: a row of coefficients per torque
        pred = Hn @ phi
        step = (learning_rate / (epsilon + np.dot(phi, phi))) * (tau - pred)
        # H += step phi^T in place: a rank-one BLAS update of its transpose
        blas.dger(1.0, phi, step, a=Hn.T, overwrite_a=1)
        self._groups = None  # the step fills every coefficient of the span
        return pred

    def _factors(self, q, qd, qdd):
        A, F, u = self._A, self._F, self._u
        np.subtract(q, self.center, out=A[0])
        np.multiply(A[0], 2.0, out=A[1])
        np.cos(A, out=F[1:3])
        np.sin(A, out=F[3:5])
        Ft = self._Ft
        b = Ft[0, :1] if self.n_joints == 1 else self._tensor(Ft[1:])
        if self._u_qdd is not None:
            self._u_qdd[...] = qdd
        if self._u_qq is not None:
            np.multiply(qd[:, None], qd, out=self._u_qq)
        if self._u_grav is not None:
            self._u_grav[...] = Ft[0, 1:4:2]  # cos, sin of joint 1
        if self._u_qd is not None:
            self._u_qd[...] = qd
        if self._u_sign is not None:
            np.greater(qd, 0.0, out=self._u_sign[0])
            np.less(qd, 0.0, out=self._u_sign[1])
        return b, u

    def predict_rows(self, X):
        """Joint torques of the rows ``[q, qd, qdd]`` of ``X`` (a small batch).

        Parameters
        ----------
        X : ndarray of shape (m, 3 * n_joints)
            Float64 rows ``[q, qd, qdd]``: joint angles (radians), velocities
            and accelerations, in the model's units and column order. Not
            validated.

        Returns
        -------
        tau : ndarray of shape (m, n_joints)
            The predicted joint torques of each row (the model's torque units,
            e.g. N m).
        """
        n, sl = self.n_joints, self._slots
        q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
        m = X.shape[0]
        th = q - self.center
        F = np.ones((m, 5, n))
        F[:, 1], F[:, 2] = np.cos(th), np.cos(2.0 * th)
        F[:, 3], F[:, 4] = np.sin(th), np.sin(2.0 * th)
        b = np.ones((m, 1))
        for j in range(1, n):
            b = (b[:, :, None] * F[:, None, :, j]).reshape(m, -1)
        U = np.empty((m, self._k))
        if "inertia" in sl:
            U[:, sl["inertia"]] = qdd
        if "coriolis" in sl:
            U[:, sl["coriolis"]] = (qd[:, :, None] * qd[:, None, :]).reshape(m, -1)
        if "gravity" in sl:
            g = sl["gravity"].start
            U[:, g], U[:, g + 1], U[:, g + 2] = 1.0, F[:, 1, 0], F[:, 3, 0]
        if "viscous" in sl:
            U[:, sl["viscous"]] = qd
        if "coulomb" in sl:
            c = sl["coulomb"].start
            U[:, c : c + n], U[:, c + n : c + 2 * n] = qd > 0, qd < 0
        Z = (b @ self._H.T).reshape(m, n, self._k)
        return np.einsum("mik,mk->mi", Z, U)


#: Cost, in multiply-adds, counted for each extra matrix-vector call (a
#: numpy call costs 1-3 us, the time of ~10,000 multiply-adds).
_CALL_COST = 20_000


def _prefix_groups(H, K4, k):
    """Row blocks of ``H`` that need only part of the basis vector ``b4``.

    With joint 1 most significant and the constant first in every joint,
    the basis functions that are constant in joints ``1 .. t`` are the first
    ``K4 / 5**t`` entries of ``b4``; a Lagrangian model's ``M_ij`` is constant
    in joints ``1 .. min(i, j)`` (exact zeros in ``H``). The gravity rows
    need only the degree-2 functions (``3**(n-1)`` of ``b4``). Rows are
    grouped by the part they need (zero rows dropped; small prefix groups
    merged upwards while that is cheaper than a call). Returns
    ``(blocks, selectors, output, slot)`` (``b4[selector]`` for each block),
    or None when the dense product is as cheap.
    """
    n_rows = H.shape[0]
    rows = np.arange(n_rows)
    nz = H != 0
    last = np.where(nz.any(axis=1), K4 - 1 - np.argmax(nz[:, ::-1], axis=1), -1)
    sizes = [5**e for e in range(int(round(np.log(K4) / np.log(5))) + 1)]
    # the smallest prefix 5**e holding a row's last non-zero (0: a zero row)
    need = np.where(
        last >= 0, np.array(sizes)[np.searchsorted(sizes, last, "right")], 0
    )
    # the degree-2 sub-grid: every joint's slot in {1, cos, sin} (0, 1, 3)
    digits = np.arange(K4)[:, None] // 5 ** np.arange(len(sizes) - 2, -1, -1) % 5
    grid = np.flatnonzero(np.all(np.isin(digits, (0, 1, 3)), axis=1))
    on_grid = ~np.any(np.delete(nz, grid, axis=1), axis=1) & (need > grid.size)
    need[on_grid] = -1
    levels = [L for L in sizes if np.any(need == L)]
    members = {L: rows[need == L] for L in levels}
    merged = []
    for a, L in enumerate(levels):  # smallest first
        if a + 1 < len(levels):
            nxt = levels[a + 1]
            if members[L].size * (nxt - L) < _CALL_COST:
                members[nxt] = np.concatenate([members[L], members[nxt]])
                continue
        merged.append(L)
    parts = [(members[L], slice(0, L)) for L in merged]
    if on_grid.any():
        parts.append((rows[on_grid], grid))
    cost = sum(r.size * H[0, sel].size + _CALL_COST for r, sel in parts)
    if not parts or cost > 0.5 * H.size:
        return None
    order = np.concatenate([r for r, _ in parts])
    blocks = [np.ascontiguousarray(H[r][:, sel]) for r, sel in parts]
    return blocks, [sel for _, sel in parts], order // k, order % k


def _half1(t0):
    return [1.0, cos(t0), sin(t0)]


def _half2(t0, t1):
    x0, y0, x1, y1 = cos(t0), sin(t0), cos(t1), sin(t1)
    return [1.0, x1, y1, x0, x0 * x1, x0 * y1, y0, y0 * x1, y0 * y1]


def _half3(t0, t1, t2):
    x2, y2 = cos(t2), sin(t2)
    return [w for u in _half2(t0, t1) for w in (u, u * x2, u * y2)]


#: Tensor products of ``[1, cos, sin]`` of 1, 2 or 3 joints (the first most
#: significant) at the angles given, as lists of Python floats.
_HALVES = (_half1, _half2, _half3)
_array = np.array


class PositionEvaluator:
    """One-sample forward kinematics (and its Jacobian) of a fitted model.

    Built by :meth:`KBMForwardKinematics.fast_predictor`; no input validation
    (``q``: a float64 array of ``n_joints`` angles). A snapshot of the model.

    Parameters
    ----------
    coef : array-like of shape (n_outputs, 3 ** n_joints)
        Fourier coefficients of the map: output ``i`` is ``coef[i]`` times
        the tensor product over the joints of ``[1, cos, sin](q_j - center_j)``
        (joint 0 most significant). Copied.
    center : array-like of shape (n_joints,)
        The angle (radians) that each joint's factors are centred on; its
        length sets ``n_joints``. Copied.

    Attributes
    ----------
    coef : ndarray of shape (n_outputs, 3 ** n_joints)
        Fourier coefficients.
    """

    def __init__(self, coef, *, center):
        self.coef = np.ascontiguousarray(coef, dtype=float)
        self.center = np.asarray(center, dtype=float).copy()
        n = self.center.shape[0]
        self.n_joints = n
        self._V = np.ones((n, 3))
        self._dV = np.zeros((n, 3))
        self._tensor = _Tensor(n, 3)
        self._rows = np.empty((n, 3))
        self._theta = np.empty(n)
        # __call__ for up to 6 joints: the factors as Python floats (numpy
        # calls on arrays of a few values cost ~0.5 us each), the tensor
        # product of each half of the joints as a list, and two matrix
        # products: coef (out, a, b) contracted with both halves
        self._half = n // 2
        self._cen = self.center.tolist()
        o = self.coef.shape[0]
        self._W2 = self.coef.reshape(o * 3**self._half, 3 ** (n - self._half))
        self._scalar = 2 <= n <= 2 * len(_HALVES)

    def __call__(self, q):
        """Predicted outputs (e.g. the position) at ``q``.

        Parameters
        ----------
        q : ndarray of shape (n_joints,)
            Float64 joint angles (radians). Not validated.

        Returns
        -------
        y : ndarray of shape (n_outputs,)
            The predicted outputs (e.g. the position, in metres).
        """
        if not self._scalar:
            V, th = self._V, self._theta
            np.subtract(q, self.center, out=th)
            np.cos(th, out=V[:, 1])
            np.sin(th, out=V[:, 2])
            return self.coef @ self._tensor(V)
        h = self._half
        d = [t - c for t, c in zip(q.tolist(), self._cen)]
        a = _array(_HALVES[h - 1](*d[:h]))
        b = _array(_HALVES[len(d) - h - 1](*d[h:]))
        return (self._W2 @ b).reshape(-1, a.shape[0]) @ a

    def jacobian(self, q):
        """Jacobian ``d outputs / d q`` of the fitted map at ``q``.

        Parameters
        ----------
        q : ndarray of shape (n_joints,)
            Float64 joint angles (radians). Not validated.

        Returns
        -------
        J : ndarray of shape (n_outputs, n_joints)
            ``J[i, j]`` is the derivative of output ``i`` with respect to
            ``q_j`` (output units per radian, e.g. metres per radian).
        """
        th = q - self.center
        c, s = np.cos(th), np.sin(th)
        V = self._V
        V[:, 1], V[:, 2] = c, s
        dV = self._dV
        dV[:, 1], dV[:, 2] = -s, c
        n = self.n_joints
        J = np.empty((self.coef.shape[0], n))
        rows = self._rows
        for j in range(n):
            rows[...] = V
            rows[j] = dV[j]
            J[:, j] = self.coef @ self._tensor(rows)
        return J
