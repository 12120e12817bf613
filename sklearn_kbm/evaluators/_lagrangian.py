"""A control-rate evaluator that works on the Lagrangian parameters directly.

Folded into the paper's structure (:class:`TorqueEvaluator`), a Lagrangian
model of 6 joints costs one coefficient per Christoffel combination and basis
function: 190,000 multiply-adds. Its own parameters (the ``M_ab`` and ``V``)
are ten times fewer, and the torques follow from ``M``, its gradient and the
gradient of ``V``:

    tau_i = sum_j M_ij qdd_j + sum_jl dM_ij/dq_l qd_j qd_l
            - 1/2 sum_jk dM_jk/dq_i qd_j qd_k + dV/dq_i (+ friction)

Every ``M_ab`` (and ``V``, as three functions times joint 0's ``[1, cos,
sin]``) is a tensor-product Fourier series of joints 1..n-1. The joints are
split in two halves, ``H1`` (1..h1) and ``H2`` (the rest); the basis of each
half and its derivatives along each of its joints are small arrays
``B1`` of shape ``(1 + h1, 5**h1)`` and ``B2`` (``(1 + h2, 5**h2)``). With the
coefficients of every function as a ``5**h1 x 5**h2`` matrix ``C``, all the
values and first derivatives are ``B2 C^T`` followed by ``B1^T``: two matrix
products for all the functions at once, no tensor product of ``5**(n-1)``
values. ``M_ab`` does not depend on joints ``0 .. a``: it needs only a prefix
of ``B1``, and the functions are grouped by that prefix.
"""

from __future__ import annotations

import numpy as np

from .._friction import coulomb_odd_even, motor_velocities, stribeck_factor
from .._paper_map import lagrangian_to_paper
from ._snapshot import Snapshot, fitted_structure
from ._sparse import (
    SPARSE_FRACTION,
    SparseFunctions,
    fourier_parameters,
    function_terms,
)

__all__ = ["LagrangianTorqueEvaluator"]

#: multiply-adds worth one extra numpy call
_CALL_COST = 15_000


def _split(m):
    """``h2`` (joints in the second half) with the fewest multiply-adds."""
    best = None
    for h2 in range(1, m):
        h1 = m - h2
        cost = (1 + h2) * 5**m + (1 + h2) * 5**h1 * (1 + h1)
        if best is None or cost < best[0]:
            best = (cost, h2)
    return best[1]


class LagrangianTorqueEvaluator(Snapshot):
    """One-sample inverse dynamics from the Lagrangian parameters.

    Built from a fitted Lagrangian :class:`~sklearn_kbm.KBMInverseDynamics`
    of 3 or more joints (also by its
    :meth:`~sklearn_kbm.KBMInverseDynamics.fast_predictor`, which chooses it
    from 5 joints, where it is cheaper than the folded
    :class:`TorqueEvaluator`). The same contract: no input validation, and a
    snapshot of the model.

    Parameters
    ----------
    model : KBMInverseDynamics
        A fitted model with ``structure="lagrangian"`` and 3 or more joints.

    Attributes
    ----------
    theta : ndarray of shape (p,)
        The Lagrangian parameters in Fourier coordinates.
    layout : LagrangianLayout
        Their layout.
    terms : tuple of str
        The fitted terms, a subset of ``("inertia", "coriolis", "gravity",
        "viscous", "coulomb")``.
    center : ndarray of shape (n_joints,)
        The angle (radians) that each joint's Fourier factors are centred on.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm import KBMInverseDynamics
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> from sklearn_kbm.evaluators import LagrangianTorqueEvaluator
    >>> robot = load_robot("puma560", n_joints=3)
    >>> X, y = make_inverse_dynamics(robot, 200, random_state=0)
    >>> model = KBMInverseDynamics(structure="lagrangian").fit(X, y)
    >>> ev = LagrangianTorqueEvaluator(model)
    >>> tau = ev(X[0, :3], X[0, 3:6], X[0, 6:])
    >>> bool(np.allclose(tau, model.predict(X[:1])[0], rtol=1e-10, atol=1e-10))
    True
    """

    def __init__(self, model):
        structure = fitted_structure(model, type(self).__name__)
        if not structure.shared_parameters or structure.n_joints < 3:
            raise ValueError(
                "form='lagrangian' needs a model with structure='lagrangian' and "
                f"3 or more joints; this one has structure={model.structure!r} and "
                f"{structure.n_joints} joints."
            )
        self._build(
            fourier_parameters(structure, model.coef_),
            layout=structure.layout,
            terms=structure.terms,
            center=structure.center,
            coulomb_velocity=structure.coulomb_velocity,
        )

    def _build(self, theta, *, layout, terms, center, coulomb_velocity=0.0):
        n = layout.n_joints
        self.coulomb_velocity = float(coulomb_velocity)
        if n < 3:
            raise ValueError(f"needs 3 or more joints; got {n}.")
        self.n_joints, self.layout, self.terms = n, layout, tuple(terms)
        self.theta = np.array(theta, dtype=float)
        self.center = np.broadcast_to(np.asarray(center, dtype=float), (n,)).copy()
        m = n - 1
        self._inertia = "inertia" in self.terms
        self._coriolis = "coriolis" in self.terms
        self._gravity = "gravity" in self.terms
        uses_m = self._inertia or self._coriolis
        f, g, c, n_funcs = function_terms(
            self.theta, layout, inertia=uses_m, gravity=self._gravity
        )
        size = layout.inertia_params * uses_m + 5 ** (n - 1) * 3 * self._gravity
        self._sparse = None
        if c.size <= SPARSE_FRACTION * size:
            # the sparse product contracts the second half: split evenly
            self._h1 = h1 = (m + 1) // 2
            self._h2 = h2 = m - h1
            self._sparse = SparseFunctions(f, g, c, n_funcs, h1, h2)
        else:
            self._h2 = h2 = _split(m)
            self._h1 = h1 = m - h2
        self._setup_factors(n, h1, h2)
        if self._sparse is None:
            self._setup_functions(n, h1, h2)
        self._setup_assembly(n, n_funcs)
        self._setup_friction(n)

    def _init_args(self):
        return dict(
            theta=self.theta,
            layout=self.layout,
            terms=self.terms,
            center=self.center,
            coulomb_velocity=self.coulomb_velocity,
        )

    # ---------------------------------------------------------------- setup
    def _setup_factors(self, n, h1, h2):
        # per joint f = [1, cos, sin, cos 2, sin 2] (cos, sin filled by 2 calls)
        self._F0 = np.ones((n, 5))
        self._A2 = np.empty((2, n))
        self._cos_out = self._F0[:, 1::2].T
        self._sin_out = self._F0[:, 2::2].T
        # one take gathers the factor rows of both halves: in half J, row r
        # is the values (r = 0) or the derivative along joint J[r - 1], and
        # f' = [0, -sin, cos, -2 sin 2, 2 cos 2] is f permuted and scaled;
        # grouped by stage k (joint J[h - 1 - k]), the first half first
        perm, scale = np.array([0, 2, 1, 4, 3]), np.array([0.0, -1, 1, -2, 2])
        halves = [list(range(1, 1 + h1)), list(range(1 + h1, n))]
        idx, sc, blocks = [], [], []  # blocks[k]: (half, start row) in G rows
        row = 0
        for k in range(h1):
            blocks.append([])
            for H, J in enumerate(halves):
                h = len(J)
                if k >= h:
                    continue
                t = h - 1 - k
                for r in range(h + 1):
                    d = r == t + 1
                    idx.append(5 * J[t] + (perm if d else np.arange(5)))
                    sc.append(scale if d else np.ones(5))
                blocks[k].append((H, row))
                row += h + 1
        # gravity needs f' of joint 0 too: [0, -sin, cos] of q_0
        idx.append(perm)
        sc.append(scale)
        self._gidx = np.concatenate(idx)
        self._gscale = np.concatenate(sc)
        self._G = np.empty(self._gidx.size)
        Grows = self._G[: 5 * row].reshape(row, 5)
        self._df0 = self._G[5 * row : 5 * row + 3]

        # stage k multiplies the factor rows of group k into the running
        # tensors (rows of both halves at once): (rows, 5) x (rows, 5**k)
        def n_rows(k):  # rows of stage group k (both halves)
            return sum(len(halves[H]) + 1 for H, _ in blocks[k])

        cur = Grows[: n_rows(0)]
        tens = {H: cur[r0 : r0 + len(halves[H]) + 1] for H, r0 in blocks[0]}
        self._stages = []
        for k in range(1, h1):
            r0, nrows = blocks[k][0][1], n_rows(k)
            F = Grows[r0 : r0 + nrows]
            out = np.empty((nrows, 5 ** (k + 1)))
            self._stages.append(
                (F[:, :, None], cur[:nrows, None, :], out.reshape(nrows, 5, -1))
            )
            cur = out
            r = 0
            for H, _ in blocks[k]:
                tens[H] = out[r : r + len(halves[H]) + 1]
                r += len(halves[H]) + 1
        self._B1, self._B2 = tens[0], tens[1]

    def _setup_functions(self, n, h1, h2):
        """Coefficient matrices of the ``M_ab`` (and ``V_1``, ``V_cos``,
        ``V_sin``), grouped by the prefix of ``B1`` they need."""
        n1, n2 = 5**h1, 5**h2
        funcs = []  # (coefficients over joints 1..n-1 as (n1, n2), L1)
        if self._inertia or self._coriolis:
            for a, _b, s0, s1 in self.layout.pairs:
                c = np.zeros(5 ** (n - 1))
                c[: s1 - s0] = self.theta[s0:s1]  # constant in joints 1..a
                funcs.append((c.reshape(n1, n2), 5 ** max(h1 - a, 0)))
        if self._gravity:
            # V(q) = sum_a u_a(q_0) V_a(q_1 .. q_n-1) with u = [1, cos, sin]
            # of q_0 (degree 2; the layout drops V's constant)
            g0, g1 = self.layout.gravity
            V = np.concatenate([[0.0], self.theta[g0:g1]]).reshape(3, -1)
            for a in range(3):
                c = np.zeros((5,) * (n - 1))
                c[(slice(0, 3),) * (n - 1)] = V[a].reshape((3,) * (n - 1))
                funcs.append((c.reshape(n1, n2), n1))
        # group by L1 (largest first), merging small groups upwards while cheap
        levels = sorted({L for _, L in funcs})
        members = {L: [i for i, (_, L1) in enumerate(funcs) if L1 == L] for L in levels}
        groups = []
        for k, L in enumerate(levels):
            if k + 1 < len(levels):
                nxt = levels[k + 1]
                extra = len(members[L]) * (1 + h2) * (n2 + 1 + h1) * (nxt - L)
                if extra < _CALL_COST:
                    members[nxt] = members[L] + members[nxt]
                    continue
            groups.append((L, members[L]))
        specs, base = [], 0  # (Ct, Z, L, slice of the flat output) per group
        out_pos = np.empty((len(funcs), n), dtype=int)  # flat index of [f, d1..]
        for L, rows in sorted(groups, key=lambda g: -g[0]):
            r = len(rows)
            Ct = np.stack([funcs[i][0][:L] for i in rows], axis=0)  # (r, L, n2)
            Ct = np.ascontiguousarray(Ct.transpose(2, 0, 1).reshape(n2, r * L))
            Z = np.empty((1 + h2, r * L))
            size = (1 + h2) * r * (1 + h1)
            specs.append((Ct, Z, L, slice(base, base + size)))
            for k, i in enumerate(rows):
                # Y[q, k, l]: q along H2 (0: value), l along H1 (0: value)
                at = base + (np.arange(1 + h2)[:, None] * r + k) * (1 + h1)
                out_pos[i, 0] = at[0, 0]
                out_pos[i, 1 : 1 + h1] = at[0, 0] + np.arange(1, 1 + h1)
                out_pos[i, 1 + h1 :] = at[1:, 0]
            base += size
        self._flat = np.empty(base)
        self._specs = specs  # for predict_rows
        self._groups = [
            (
                self._B2,
                Ct,
                Z,
                Z.reshape(-1, L),
                self._B1[:, :L].T,
                self._flat[sl].reshape(-1, 1 + h1),
            )
            for Ct, Z, L, sl in specs
        ]
        self._out_pos = out_pos
        self._R = np.empty((len(funcs), n))

    def _setup_assembly(self, n, n_funcs):
        """What turns the functions into torques: the symmetric ``M`` and the
        weights of the gradient sum."""
        self._n_pairs = len(self.layout.pairs) if self._inertia or self._coriolis else 0
        if self._n_pairs:
            where = np.empty((n, n), dtype=int)
            for k, (a, b, _, _) in enumerate(self.layout.pairs):
                where[a, b] = where[b, a] = k
            self._sym = where.reshape(-1)
            self._z = np.zeros((n, n))
            a_idx = np.array([p[0] for p in self.layout.pairs])
            b_idx = np.array([p[1] for p in self.layout.pairs])
            self._qq_idx = a_idx * n + b_idx
            self._cw = np.where(a_idx == b_idx, -0.5, -1.0)
        # weights of the functions in the gradient sum (qd qd and [1, cos, sin])
        self._wv = np.zeros(n_funcs)

    def _setup_friction(self, n):
        fr = tuple(t for t in ("viscous", "coulomb", "stribeck") if t in self.terms)
        self._fric = None
        if not fr:
            return
        # torque i on [u, [u > 0], [u < 0] (, both times g)] of the motor
        # velocities u (u = qd without a transmission)
        F = lagrangian_to_paper(self.theta, self.layout, fr)
        # on [u, sign u, sign^2 u (, sign u g, sign^2 u g)]
        self._fric = np.zeros((n, 5 if "stribeck" in fr else 3, n))
        col = 0
        if "viscous" in fr:
            self._fric[:, 0], col = F[:, :n], n
        for at, name in ((1, "coulomb"), (3, "stribeck")):
            if name in fr:
                pos, neg = F[:, col : col + n], F[:, col + n : col + 2 * n]
                self._fric[:, at] = (pos - neg) / 2.0
                self._fric[:, at + 1] = (pos + neg) / 2.0
                col += 2 * n
        # as one (n, k n) product with those features
        self._uf = np.empty((self._fric.shape[1], n))
        self._fric = self._fric.reshape(n, -1)
        self._motors = getattr(self.layout, "transmission", None)
        self._stribeck = getattr(self.layout, "stribeck_velocity", None)

    # ----------------------------------------------------------- evaluation
    def __call__(self, q, qd, qdd):
        """Joint torques for one sample.

        Parameters
        ----------
        q, qd, qdd : ndarray of shape (n_joints,)
            Float64 joint angles (radians), velocities and accelerations.
            Not validated.

        Returns
        -------
        tau : ndarray of shape (n_joints,)
        """
        A2 = self._A2
        np.subtract(q, self.center, out=A2[0])
        np.multiply(A2[0], 2.0, out=A2[1])
        np.cos(A2, out=self._cos_out)
        np.sin(A2, out=self._sin_out)
        R = self._functions()
        n = self.n_joints
        if self._n_pairs:
            z = self._z  # [qdd_j, qd_j qd_1, ..., qd_j qd_{n-1}]
            np.multiply(qd[:, None], qd, out=z)
            if self._coriolis:
                # -1/2 d/dq (qd^T M qd) and dV/dq_1.. with one product
                w = self._wv
                z.take(self._qq_idx, out=w[: self._n_pairs])
                w[: self._n_pairs] *= self._cw
            else:
                z[:, 1:] = 0.0
            z[:, 0] = qdd if self._inertia else 0.0
            T = R[: self._n_pairs].take(self._sym, axis=0)  # (n*n, [M, dM/dq_l])
            tau = T.reshape(n, -1) @ z.reshape(-1)
        else:
            tau = np.zeros(n)
        if self._gravity:
            self._wv[self._n_pairs :] = self._F0[0, :3]  # [1, cos, sin] of q_0
        if self._coriolis or self._gravity:
            acc = self._wv @ R
            acc[0] = self._df0 @ R[self._n_pairs :, 0] if self._gravity else 0.0
            tau += acc
        if self._fric is not None:
            uf = self._uf
            if self._motors is None:
                uf[0] = qd
            else:
                np.dot(self._motors, qd, out=uf[0])  # the motors' velocities
            coulomb_odd_even(uf[0], self.coulomb_velocity, out=uf[1:3])
            if uf.shape[0] == 5:  # the Stribeck features: times g(u)
                np.multiply(uf[1:3], stribeck_factor(uf[0], self._stribeck), out=uf[3:])
            tau += self._fric @ uf.reshape(-1)
        return tau

    def _functions(self):
        """Every function and its gradient along joints 1..n-1: ``(r, n)``."""
        self._F0.reshape(-1).take(self._gidx, out=self._G)
        self._G *= self._gscale
        for F, T, out in self._stages:
            np.multiply(F, T, out=out)
        if self._sparse is not None:
            return self._sparse(self._B1, self._B2)
        for B, Ct, Z, Zr, B1, out in self._groups:
            np.dot(B, Ct, out=Z)
            np.dot(Zr, B1, out=out)
        return self._flat.take(self._out_pos, out=self._R)

    def predict_rows(self, X):
        """Joint torques of the rows ``[q, qd, qdd]`` of ``X`` (a small batch).

        Parameters
        ----------
        X : ndarray of shape (n_samples, 3 * n_joints)
            Float64 rows ``[q, qd, qdd]``: joint angles (radians), velocities
            and accelerations. Not validated.

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            The predicted joint torques of each row.
        """
        n, m = self.n_joints, X.shape[0]
        q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
        th = q - self.center
        F = np.stack(  # (m, n, 5): f and f' of every joint
            [np.ones_like(th), np.cos(th), np.sin(th), np.cos(2 * th), np.sin(2 * th)],
            axis=-1,
        )
        dF = F[:, :, [0, 2, 1, 4, 3]] * np.array([0.0, -1, 1, -2, 2])
        B = []
        for J in (range(1, 1 + self._h1), range(1 + self._h1, n)):
            h = len(J)
            t_of_row = np.arange(h + 1)[None, :, None] - 1  # row r: d/dq of J[r-1]
            S = None
            for t in range(h - 1, -1, -1):
                fr = np.where(t_of_row == t, dF[:, None, J[t]], F[:, None, J[t]])
                S = fr if S is None else (fr[..., :, None] * S[..., None, :])
                S = S.reshape(m, h + 1, -1)
            B.append(S)
        B1, B2 = B
        if self._sparse is not None:
            R = self._sparse.rows(B1, B2)
        else:
            flat = np.empty((m, self._flat.size))
            for Ct, _, L, sl in self._specs:
                Z = (B2 @ Ct).reshape(m, -1, L)
                flat[:, sl] = (Z @ B1[:, :, :L].transpose(0, 2, 1)).reshape(m, -1)
            R = flat[:, self._out_pos]  # (m, functions, [f, df/dq_1 ..])
        tau = np.zeros((m, n))
        npairs = self._n_pairs
        wv = np.zeros((m, R.shape[1]))
        if npairs:
            z = np.zeros((m, n, n))
            if self._coriolis:
                z[:, :, 1:] = qd[:, :, None] * qd[:, None, 1:]
                wv[:, :npairs] = (
                    self._cw
                    * (qd[:, :, None] * qd[:, None, :]).reshape(m, -1)[:, self._qq_idx]
                )
            if self._inertia:
                z[:, :, 0] = qdd
            T = R[:, :npairs][:, self._sym].reshape(m, n, -1)
            tau += np.einsum("mik,mk->mi", T, z.reshape(m, -1))
        if self._gravity:
            wv[:, npairs:] = F[:, 0, :3]
        if self._coriolis or self._gravity:
            acc = np.einsum("mf,mfl->ml", wv, R)
            acc[:, 0] = 0.0
            if self._gravity:
                acc[:, 0] = np.einsum("ma,ma->m", dF[:, 0, :3], R[:, npairs:, 0])
            tau += acc
        if self._fric is not None:
            u = motor_velocities(qd, self._motors)
            odd, even = coulomb_odd_even(u, self.coulomb_velocity)
            parts = [u, odd, even]
            if self._uf.shape[0] == 5:
                g = stribeck_factor(u, self._stribeck)
                parts += [odd * g, even * g]
            uf = np.concatenate(parts, axis=1)  # (m, 3 n or 5 n)
            tau += uf @ self._fric.T
        return tau
