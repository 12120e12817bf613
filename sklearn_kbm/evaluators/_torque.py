"""Control-rate evaluators: a fitted model as explicit coefficient arrays.

``predict`` validates its input and builds the whole design; a controller
calls the model once per step with one sample, where that overhead is most of
the cost. These evaluators are built once from a fitted model and then do
only arithmetic, in the frequency basis ``cos(k . theta)``, ``sin(k . theta)``
(``_frequency``; any fitted basis is mapped to it exactly): the torque of the
paper's structure is

    tau = W [u (x) b4(q_2..q_n), b2(q), qd, [qd > 0], [qd < 0]]

with ``u = [qdd, qd_j qd_k (j <= k)]``, ``b4`` and ``b2`` the functions of
degree 4 and 2 (``|k_j| <= 2`` and ``<= 1``). The Lagrangian structure's
torques lie in the same span (its ``M``, ``C`` and ``g`` are trigonometric
polynomials of those degrees), so its evaluator is the paper's with
coefficients mapped exactly from the Lagrangian parameters (``_paper_map``);
the structural zeros of that map are skipped (``_prefix_groups``).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import blas

from .._friction import coulomb_odd_even, motor_velocities, stribeck_factor
from ._frequency import FrequencyBasis
from ._snapshot import Snapshot, fitted_structure

__all__ = ["TorqueEvaluator"]


class TorqueEvaluator(Snapshot):
    """One-sample (and small-batch) inverse dynamics of a fitted model.

    Built from a fitted :class:`~sklearn_kbm.KBMInverseDynamics` of either
    structure (also by its :meth:`~sklearn_kbm.KBMInverseDynamics.fast_predictor`).
    Every term (inertia,
    Coriolis, gravity, friction) is folded into one coefficient array ``G``
    so that a call is: the frequency basis ``b4``, i.e. ``cos(k . theta)``
    and ``sin(k . theta)`` of joints 2..n (``|k_j| <= 2``: one ``cos`` and
    one ``sin`` call on ``K theta``), a vector ``u`` of
    ``[qdd, qd qd^T, 1, cos theta_1, sin theta_1, qd, sign qd, sign^2 qd]``,
    and ``tau = (G b4) u``. The model's coefficients are mapped to this
    basis exactly (products of cosines and sines are sums of cosines and
    sines of sums, with weights ``+-1/2**r``).

    Calls do no input validation: ``q``, ``qd``, ``qdd`` must be float64
    arrays of ``n_joints`` values each (``predict_rows``: an array of shape
    ``(m, 3 n_joints)``), in the model's units and column order. The
    evaluator is a snapshot: later ``fit`` or ``partial_fit`` calls on the
    model do not change it. It can be pickled (e.g. to hand it to a control
    process) and deep-copied: both rebuild it, with what it has adapted. It
    is not thread-safe (calls share buffers): one evaluator per thread.

    Parameters
    ----------
    model : KBMInverseDynamics
        A fitted model (paper or Lagrangian structure, any basis, any
        estimation mode); its coefficients are mapped exactly.

    Attributes
    ----------
    coef : ndarray of shape (n_joints, p)
        Fourier coefficients of the paper's structure ``B_(M,C,h)`` with
        ``terms`` that it was built from (:meth:`nlms_step` adapts an internal
        copy).
    n_joints : int
        Number of joints.
    terms : tuple of str
        The fitted terms, a subset of ``("inertia", "coriolis", "gravity",
        "viscous", "coulomb")`` in the order of ``coef``'s column blocks.
    center : ndarray of shape (n_joints,)
        The angle (radians) that each joint's Fourier factors are centred on.
    transmission : ndarray of shape (n_joints, n_joints) or None
        The model's ``R``: its friction terms are of the motor velocities
        ``R qd`` (None: of the joint velocities).

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn_kbm import KBMInverseDynamics
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> from sklearn_kbm.evaluators import TorqueEvaluator
    >>> X, y = make_inverse_dynamics(load_robot("puma560", n_joints=3), 300, random_state=0)
    >>> ev = TorqueEvaluator(KBMInverseDynamics(structure="lagrangian").fit(X, y))
    >>> bool(np.allclose(ev(X[0, :3], X[0, 3:6], X[0, 6:]), y[0], atol=1e-8))
    True
    """

    def __init__(self, model):
        structure = fitted_structure(model, type(self).__name__)
        self._build(
            structure.paper_coefficients(model.coef_),
            n_joints=structure.n_joints,
            terms=structure.terms,
            center=structure.center,
            coulomb_velocity=structure.coulomb_velocity,
            transmission=structure.transmission,
            stribeck_velocity=structure.stribeck_velocity,
        )

    def _build(
        self,
        coef,
        *,
        n_joints,
        terms,
        center,
        coulomb_velocity=0.0,
        transmission=None,
        stribeck_velocity=None,
    ):
        n = int(n_joints)
        self.stribeck_velocity = stribeck_velocity
        self.n_joints = n
        self.coulomb_velocity = float(coulomb_velocity)
        # friction of the motors' velocities R qd (None: the joints')
        self.transmission = None if transmission is None else np.array(transmission)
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
            "stribeck": 2 * n,
        }
        self._sizes = sizes
        col = sum(sizes[t] for t in self.terms)
        if col != self.coef.shape[1]:
            raise ValueError(
                f"coef has {self.coef.shape[1]} columns; terms {self.terms} of "
                f"{n} joints need {col}."
            )
        # slots of u: qdd (n), qd qd^T (n^2), joint 1's factors (3), qd (n),
        # sign(qd) (n), sign(qd)^2 (n): the span of [qd > 0], [qd < 0]; both
        # times g(qd) for the Stribeck levels
        sl = {}
        k = 0
        for name, size in (
            ("inertia", n),
            ("coriolis", n * n),
            ("gravity", 3),
            ("viscous", n),
            ("coulomb", 2 * n),
            ("stribeck", 2 * n),
        ):
            if name in self.terms:
                sl[name] = slice(k, k + size)
                k += size
        self._slots, self._k, self._K4 = sl, k, K4
        # b4 of joints 2..n (and joint 1's cos, sin: the head)
        basis = self._basis = FrequencyBasis(self.center, max_freq=2, first=1)
        nb = self._nb = basis.size
        self._mask = self._support()
        self._H = self._fold(self.coef)
        self._groups = _prefix_groups(self._H, basis, k)
        u = self._u = np.empty(k)
        self._phi = np.empty((k, nb))
        # views of u that each call fills (None: the term is not fitted)
        self._u_qdd = u[sl["inertia"]] if "inertia" in sl else None
        self._u_qq = u[sl["coriolis"]].reshape(n, n) if "coriolis" in sl else None
        self._u_grav = None
        if "gravity" in sl:  # u[g:g+3] = joint 1's [1, cos, sin]
            u[sl["gravity"].start] = 1.0
            self._u_grav = u[sl["gravity"].start + 1 : sl["gravity"].stop]
        self._u_qd = u[sl["viscous"]] if "viscous" in sl else None
        self._u_sign = u[sl["coulomb"]].reshape(2, n) if "coulomb" in sl else None
        self._u_strib = u[sl["stribeck"]].reshape(2, n) if "stribeck" in sl else None

    def _init_args(self):
        return dict(
            coef=self.coef,
            n_joints=self.n_joints,
            terms=self.terms,
            center=self.center,
            coulomb_velocity=self.coulomb_velocity,
            transmission=self.transmission,
            stribeck_velocity=self.stribeck_velocity,
        )

    def _state(self):  # the coefficients, which nlms_step adapts
        return {"H": self._H, "grouped": self._groups is not None}

    def _set_state(self, state):
        np.copyto(self._H, state["H"])
        if not state["grouped"]:
            self._groups = None

    def _support(self):
        """``(k, nb)``: 1 where a slot of ``u`` times an entry of ``b4`` is
        one of the model's functions, else 0 (structurally)."""
        n, sl, basis = self.n_joints, self._slots, self._basis
        mask = np.zeros((self._k, self._nb))
        every = np.ones(self._nb, dtype=bool)
        every[1] = False  # the slot that is always 0
        if "inertia" in sl:
            mask[sl["inertia"]] = every
        if "coriolis" in sl:
            j, i2 = np.triu_indices(n)
            mask[sl["coriolis"].start + j * n + i2] = every
        if "gravity" in sl:
            mask[sl["gravity"], basis.grid(1)] = 1.0
        for name in ("viscous", "coulomb", "stribeck"):
            if name in sl:
                mask[sl[name], 0] = 1.0
        return mask

    def _fold(self, coef, n_out=None):
        """Coefficients of the paper's columns to ``H`` (``n_out * k``, ``nb``)."""
        n, k, K4, sl = self.n_joints, self._k, self._K4, self._slots
        n_out = n if n_out is None else n_out
        blocks, col = {}, 0
        for t in self.terms:
            blocks[t] = coef[:, col : col + self._sizes[t]]
            col += self._sizes[t]
        # first in the tensor-product basis of the model's Fourier features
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
        if "viscous" in blocks:
            G[:, sl["viscous"], 0] = blocks["viscous"]  # times the constant b4[0]
        for name in ("coulomb", "stribeck"):  # the Stribeck slots: times g
            if name in blocks:
                # c+ [qd > 0] + c- [qd < 0] = (c+ - c-)/2 sign + (c+ + c-)/2 sign^2
                pos, neg = blocks[name][:, :n], blocks[name][:, n:]
                G[:, sl[name], 0] = np.hstack([pos - neg, pos + neg]) / 2.0
        # then in the frequency basis, exactly
        H = self._basis.from_product(G.reshape(n_out * k, K4))
        H = H.reshape(n_out, k, -1) * self._mask  # exact zeros off the span
        return H.reshape(n_out * k, -1)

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
        coefficients (``phi``: the features ``u (x) b4`` of the model's span
        at this sample, ``e``: the prediction error), so that it adapts
        inside a control loop. In the frequency basis the step is better
        conditioned than in the Bezier one: its functions are orthogonal over
        the torus, all but the constant with the same norm. The torque
        function changes by ``mu e k(x, .) / (epsilon + k(x, x))`` with the
        kernel ``k(x, x') = phi(x) . phi(x')``, whose angular part is
        ``(prod_j (1 + 2 cos d_j + 2 cos 2 d_j) + 1) / 2`` of the angle
        differences ``d = q' - q``. It is not the model's ``partial_fit``,
        whose steps are in the model's own basis.

        Parameters
        ----------
        q : ndarray of shape (n_joints,)
            Float64 joint angles (radians). Not validated.
        qd : ndarray of shape (n_joints,)
            Joint velocities (radians per second).
        qdd : ndarray of shape (n_joints,)
            Joint accelerations (radians per second squared).
        tau : ndarray of shape (n_joints,)
            The measured joint torques (N m).
        learning_rate : float, default=1.0
            ``mu`` in (0, 2); 1 fits this sample exactly.
        epsilon : float, default=1e-8
            Regulariser of the normalisation ``epsilon + |phi|^2``.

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
        u = self._u
        b = self._basis(q)
        if self._u_qdd is not None:
            self._u_qdd[...] = qdd
        if self._u_qq is not None:
            np.multiply(qd[:, None], qd, out=self._u_qq)
        if self._u_grav is not None:
            self._u_grav[...] = self._basis.head  # cos, sin of joint 1
        if self.transmission is not None and (
            self._u_qd is not None or self._u_sign is not None
        ):
            qd = self.transmission @ qd  # friction: the motors' velocities
        if self._u_qd is not None:
            self._u_qd[...] = qd
        if self._u_sign is not None:
            coulomb_odd_even(qd, self.coulomb_velocity, out=self._u_sign)
        if self._u_strib is not None:
            g = stribeck_factor(qd, self.stribeck_velocity)
            np.multiply(self._u_sign, g, out=self._u_strib)
        return b, u

    def predict_rows(self, X):
        """Joint torques of the rows ``[q, qd, qdd]`` of ``X`` (a small batch).

        Parameters
        ----------
        X : ndarray of shape (n_samples, 3 * n_joints)
            Float64 rows ``[q, qd, qdd]``: joint angles (radians), velocities
            and accelerations, in the model's units and column order. Not
            validated.

        Returns
        -------
        tau : ndarray of shape (n_samples, n_joints)
            The predicted joint torques of each row (the model's torque units,
            e.g. N m).
        """
        n, sl = self.n_joints, self._slots
        q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
        m = X.shape[0]
        b, head = self._basis.rows(q)
        U = np.empty((m, self._k))
        if "inertia" in sl:
            U[:, sl["inertia"]] = qdd
        if "coriolis" in sl:
            U[:, sl["coriolis"]] = (qd[:, :, None] * qd[:, None, :]).reshape(m, -1)
        if "gravity" in sl:
            g = sl["gravity"].start
            U[:, g], U[:, g + 1 : g + 3] = 1.0, head
        u = motor_velocities(qd, self.transmission)
        if "viscous" in sl:
            U[:, sl["viscous"]] = u
        if "coulomb" in sl:
            c = sl["coulomb"].start
            odd, even = coulomb_odd_even(u, self.coulomb_velocity)
            U[:, c : c + n], U[:, c + n : c + 2 * n] = odd, even
            if "stribeck" in sl:
                c, g = sl["stribeck"].start, stribeck_factor(u, self.stribeck_velocity)
                U[:, c : c + n], U[:, c + n : c + 2 * n] = odd * g, even * g
        Z = (b @ self._H.T).reshape(m, n, self._k)
        return np.einsum("mik,mk->mi", Z, U)


#: Cost, in multiply-adds, counted for each extra matrix-vector call (a
#: numpy call costs 1-3 us, the time of ~10,000 multiply-adds).
_CALL_COST = 20_000


def _prefix_groups(H, basis, k):
    """Row blocks of ``H`` that need only part of the basis vector ``b4``.

    The functions of ``b4`` that are constant in joints ``2 .. t+1`` are a
    prefix of it (``basis.prefix``); a Lagrangian model's ``M_ij`` is
    constant in joints ``1 .. min(i, j)`` (exact zeros in ``H``). The
    gravity rows need only the degree-2 functions (``basis.grid(1)``). Rows
    are grouped by the part they need (zero rows dropped; small prefix groups
    merged upwards while that is cheaper than a call). Returns
    ``(blocks, selectors, output, slot)`` (``b4[selector]`` for each block),
    or None when the dense product is as cheap.
    """
    n_rows, nb = H.shape
    rows = np.arange(n_rows)
    nz = H != 0
    last = np.where(nz.any(axis=1), nb - 1 - np.argmax(nz[:, ::-1], axis=1), -1)
    m = basis.n_joints - basis.first
    sizes = [basis.prefix(t) for t in range(m + 1)]
    # the smallest prefix holding a row's last non-zero (0: a zero row)
    need = np.where(
        last >= 0, np.array(sizes)[np.searchsorted(sizes, last, "right")], 0
    )
    grid = basis.grid(1)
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
