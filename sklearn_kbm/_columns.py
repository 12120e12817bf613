"""One description of design columns: block, joints, harmonic order, basis change.

Every KBM design (the forward-kinematics features, the paper's ``B_(M,C,h)``,
the Lagrangian regressor) is a concatenation of *segments*: a few multipliers
(``qdd_j``, ``qd_j qd_k``, ``1``) times a tensor-product basis over a subset of
the joints, in that order (multiplier-major). :class:`ColumnLayout` turns a list
of segments into per-column arrays (the block of each column, the set of joints
its basis function depends on, its harmonic order), into prior groups, and into
the exact change of coefficients from the Fourier basis to the rational Bézier
basis (a Kronecker product of per-joint ``(d+1) x (d+1)`` matrices).

The joint set and the order are defined in *Fourier* coordinates: digit ``0`` of
a joint is the constant function, digits 1-2 are ``cos, sin`` and 3-4 are
``cos 2, sin 2``. In the Bézier basis no column is constant in any joint, so a
Bézier model is estimated in Fourier coordinates and mapped back (both bases
span the same functions: the predictions are the same).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ._basis import joint_factors

__all__ = ["ColumnLayout", "Segment", "GROUPINGS", "paper_segments"]

#: The named ways of grouping columns for the Bayesian prior.
GROUPINGS = ("block+joints+order", "block+joints", "block", "joints", "single")


@dataclass(frozen=True)
class Segment:
    """``n_mult`` multipliers times the degree-``degree`` tensor basis over ``joints``.

    ``drop_first`` drops the first tensor function of the segment (the constant
    of the Lagrangian potential ``V``).
    """

    block: str
    joints: tuple
    degree: int = 2
    n_mult: int = 1
    drop_first: bool = False

    @property
    def n_basis(self) -> int:
        return (self.degree + 1) ** len(self.joints)

    @property
    def n_columns(self) -> int:
        return self.n_mult * self.n_basis - int(self.drop_first)


class ColumnLayout:
    """Per-column description of a design built from :class:`Segment` s.

    Parameters
    ----------
    segments : list of Segment
    n_joints : int

    Attributes
    ----------
    block : ndarray of str, shape (p,)
        Block of each column (``"M_01"``, ``"V"``, ``"qdd2"``, ``"viscous"``, ...).
    joints : ndarray of int, shape (p,)
        Bit mask of the joints on which the column's (Fourier) basis function
        depends: bit ``j`` set if joint ``j`` is not constant in it.
    order : ndarray of int, shape (p,)
        Harmonic order of the basis function (sum over joints of 0, 1 or 2).
    n_params : int
    """

    def __init__(self, segments, n_joints: int):
        self.segments = list(segments)
        self.n_joints = int(n_joints)
        blocks, masks, orders = [], [], []
        for seg in self.segments:
            k, base = len(seg.joints), seg.degree + 1
            idx = np.arange(seg.n_basis)[:, None]
            # digit j of the tensor index (joint 0 most significant)
            digits = (idx // base ** np.arange(k - 1, -1, -1)) % base
            bits = (1 << np.asarray(seg.joints, dtype=int)).reshape(1, -1)
            mask = np.sum((digits > 0) * bits, axis=1)
            order = np.sum((digits + 1) // 2, axis=1)
            mask, order = np.tile(mask, seg.n_mult), np.tile(order, seg.n_mult)
            if seg.drop_first:
                mask, order = mask[1:], order[1:]
            blocks.append(np.full(seg.n_columns, seg.block, dtype=object))
            masks.append(mask)
            orders.append(order)
        self.block = np.concatenate(blocks) if blocks else np.zeros(0, object)
        self.joints = np.concatenate(masks) if masks else np.zeros(0, int)
        self.order = np.concatenate(orders) if orders else np.zeros(0, int)
        self.n_params = len(self.block)

    # ----------------------------------------------------------- groups
    def groups(self, grouping="block+joints+order") -> np.ndarray:
        """Integer group label of every column (``0 .. n_groups - 1``).

        ``grouping`` is one of ``"block+joints+order"`` (one group per block,
        set of joints the basis function depends on, and harmonic order),
        ``"block+joints"``, ``"block"``, ``"joints"``, ``"single"``, or an
        array of ``n_params`` non-negative integers.
        """
        return group_labels(self, grouping)

    def subset(self, columns) -> ColumnSubset:
        """The layout of the model that keeps only ``columns`` (sorted)."""
        return ColumnSubset(self, columns)

    # ------------------------------------------------------------ names
    def term(self, column: int) -> str:
        """Readable name of a column's Fourier function, e.g. ``"M_01: cos q1 sin 2q2"``.

        The multiplier of a block with several (``qdd_j``, ``qd_j qd_k``) is
        given by its index, ``[i]``.
        """
        col = int(column)
        for seg in self.segments:
            if col >= seg.n_columns:
                col -= seg.n_columns
                continue
            index = col + int(seg.drop_first)
            mult, tensor = divmod(index, seg.n_basis)
            base, k = seg.degree + 1, len(seg.joints)
            digits = [(tensor // base ** (k - 1 - i)) % base for i in range(k)]
            parts = [
                f"{'cos' if d % 2 else 'sin'} {'' if d < 3 else (d + 1) // 2}q{j}"
                for j, d in zip(seg.joints, digits)
                if d
            ]
            label = seg.block + (f"[{mult}]" if seg.n_mult > 1 else "")
            return f"{label}: {' '.join(parts) or '1'}"
        raise IndexError(f"column {column} of {self.n_params}")

    def describe(self, null_space, n_terms: int = 3) -> str:
        """The columns that weigh most in the directions ``null_space`` (p x k).

        The weights are rotation-invariant (the squared row norms of an
        orthonormal basis of the directions). Undetermined directions are
        often a tensor product (one joint's functions undetermined, times
        anything in the others), whose weights tie exactly; ties, to 1e-9,
        list first the terms that involve the most joints (so that the joints
        involved show), then the lower columns: rounding does not decide."""
        weight = np.sum(np.asarray(null_space) ** 2, axis=1)
        if not weight.size or weight.max() <= 0:
            return ""
        rounded = np.round(weight / weight.max(), 9)
        n_joints = np.array([bin(int(mask)).count("1") for mask in self.joints])
        # by weight, then joints involved, then column (lexsort: last key first)
        order = np.lexsort((np.arange(weight.size), -n_joints, -rounded))
        top = [c for c in order[:n_terms] if weight[c] > 0]
        return ", ".join(f"'{self.term(c)}'" for c in top)

    # ---------------------------------------------------- change of basis
    def to_fourier(self, W, *, basis, gamma) -> np.ndarray:
        """Fourier coefficients of the model with ``basis`` coefficients ``W``.

        The inverse of :meth:`from_fourier` (exact up to rounding; for a
        segment without its first function, up to a constant).
        """
        return self._map(W, basis=basis, gamma=gamma, inverse=False)

    def from_fourier(self, W, *, basis, gamma) -> np.ndarray:
        """Coefficients in ``basis`` of the model with Fourier coefficients ``W``.

        ``W`` has shape ``(p,)`` or ``(p, k)``; the result predicts the same
        values with the ``basis`` design (exactly, up to rounding). For a
        segment without its first function (the potential ``V``) the two
        results differ by a constant, which the model does not see.
        """
        return self._map(W, basis=basis, gamma=gamma, inverse=True)

    def _map(self, W, *, basis, gamma, inverse):
        if basis == "fourier":
            return W
        gamma = np.broadcast_to(np.asarray(gamma, dtype=float), (self.n_joints,))

        def matrix(degree, j):
            return _basis_map(degree, float(gamma[j]), inverse)

        return self._kron_apply(W, matrix, bezier_inverse=inverse)

    def map_coefficients(self, W, maps) -> np.ndarray:
        """Fourier coefficients of a model with coefficients ``W`` in the basis
        ``g_j = f_j @ maps[(degree, j)]`` of each joint (``f_j``: the Fourier
        functions of joint ``j``; joints missing from ``maps`` keep theirs).
        For a segment without its first function the maps must keep the
        constant first (upper-triangular maps do)."""
        return self._kron_apply(W, lambda d, j: maps.get((d, j)))

    def map_design(self, Phi, maps) -> np.ndarray:
        """``Phi @ T``: the design of the basis of :meth:`map_coefficients`
        from the Fourier design ``Phi`` (shape ``(r, p)``)."""
        out = self._kron_apply(
            np.asarray(Phi).T,
            lambda d, j: None if maps.get((d, j)) is None else maps[(d, j)].T,
        )
        return np.ascontiguousarray(out.T)

    def _runs(self):
        """The segments with consecutive runs of the same joints and degree
        merged (their multipliers stacked): one tensor product per run."""
        runs = getattr(self, "_runs_cache", None)
        if runs is None:
            runs = []
            for seg in self.segments:
                last = runs[-1] if runs else None
                if (
                    last is not None
                    and not seg.drop_first
                    and not last.drop_first
                    and (last.joints, last.degree) == (seg.joints, seg.degree)
                ):
                    runs[-1] = Segment(
                        last.block, last.joints, last.degree, last.n_mult + seg.n_mult
                    )
                else:
                    runs.append(seg)
            self._runs_cache = runs
        return runs

    def _kron_apply(self, W, matrix, *, bezier_inverse=False):
        """Apply ``matrix(degree, joint)`` (or nothing, if None) along every
        joint axis of every segment's coefficients ``W`` (shape ``(p,)`` or
        ``(p, k)``)."""
        W = np.asarray(W, dtype=float)
        squeeze = W.ndim == 1
        W2 = W.reshape(self.n_params, -1)
        out = np.empty_like(W2)
        col = 0
        for seg in self._runs():
            w = W2[col : col + seg.n_columns]
            if seg.drop_first:
                w = np.vstack([np.zeros((1, w.shape[1])), w])
            w = w.reshape(seg.n_mult, *([seg.degree + 1] * len(seg.joints)), -1)
            for axis, j in enumerate(seg.joints, start=1):
                T = matrix(seg.degree, j)
                if T is not None:
                    w = np.moveaxis(np.tensordot(T, w, axes=([1], [axis])), 0, axis)
            w = w.reshape(seg.n_mult * seg.n_basis, -1)
            if seg.drop_first and bezier_inverse:
                # the Bézier tensor basis sums to one: shifting every coefficient
                # by the first one changes the function by a constant only
                w = (w - w[:1])[1:]
            elif seg.drop_first:
                w = w[1:]  # the first function is the constant
            out[col : col + seg.n_columns] = w
            col += seg.n_columns
        return out[:, 0] if squeeze else out


def group_labels(layout, grouping="block+joints+order") -> np.ndarray:
    """The groups of :meth:`ColumnLayout.groups` for any layout with
    ``block``, ``joints``, ``order`` and ``n_params``."""
    if isinstance(grouping, str):
        if grouping == "single":
            keys = np.zeros(layout.n_params, dtype=int)
        elif grouping == "block":
            keys = layout.block
        elif grouping == "joints":
            keys = layout.joints
        elif grouping == "block+joints":
            keys = np.array(
                [f"{b}|{j}" for b, j in zip(layout.block, layout.joints)], dtype=object
            )
        elif grouping == "block+joints+order":
            keys = np.array(
                [
                    f"{b}|{j}|{o}"
                    for b, j, o in zip(layout.block, layout.joints, layout.order)
                ],
                dtype=object,
            )
        else:
            raise ValueError(
                f"groups must be one of {GROUPINGS} or an array of "
                f"{layout.n_params} integer labels; got {grouping!r}."
            )
        _, labels = np.unique(keys, return_inverse=True)
        return labels.astype(int)
    g = np.asarray(grouping)
    if (
        g.shape != (layout.n_params,)
        or g.dtype.kind not in "iu"
        or (g.size and g.min() < 0)
    ):
        raise ValueError(
            f"groups as an array must hold one non-negative integer label per "
            f"parameter: shape ({layout.n_params},); got shape {g.shape} and "
            f"dtype {g.dtype}."
        )
    _, labels = np.unique(g, return_inverse=True)  # dense 0..G-1
    return labels.astype(int)


class ColumnSubset:
    """The layout of a model that keeps only some columns of a
    :class:`ColumnLayout` (a serial chain's inertia): the per-column arrays,
    groups, names and the maps of the solve, in the kept columns' order.

    The Fourier coefficients of the kept columns are the model's; the
    change to the Bézier basis mixes every column of a joint and has no
    subset (a model on a subset is solved and stored in Fourier
    coordinates). The per-joint maps of :meth:`map_design` are upper
    triangular, and a subset closed under lowering a joint's digit (as the
    serial chain's) is mapped onto itself: scattering, mapping and
    gathering is exact.
    """

    def __init__(self, parent: ColumnLayout, columns):
        self.parent = parent
        self.columns = np.asarray(columns, dtype=int)
        self.n_joints = parent.n_joints
        self.segments = parent.segments
        self.block = parent.block[self.columns]
        self.joints = parent.joints[self.columns]
        self.order = parent.order[self.columns]
        self.n_params = self.columns.size

    def groups(self, grouping="block+joints+order") -> np.ndarray:
        """As :meth:`ColumnLayout.groups`, over the kept columns."""
        return group_labels(self, grouping)

    def term(self, column: int) -> str:
        """The name of kept column ``column`` (:meth:`ColumnLayout.term`)."""
        return self.parent.term(int(self.columns[int(column)]))

    describe = ColumnLayout.describe

    def to_fourier(self, W, *, basis, gamma) -> np.ndarray:
        """The identity: a subset's model is in Fourier coordinates."""
        return self._fourier_only(W, basis)

    def from_fourier(self, W, *, basis, gamma) -> np.ndarray:
        """The identity: a subset's model is in Fourier coordinates."""
        return self._fourier_only(W, basis)

    @staticmethod
    def _fourier_only(W, basis):
        if basis != "fourier":
            raise ValueError(
                "a model on a subset of the columns (serial_chain_columns=True) is "
                f"solved in the Fourier basis; got basis={basis!r}."
            )
        return W

    def _scatter(self, W):
        W = np.asarray(W, dtype=float)
        full = np.zeros((self.parent.n_params,) + W.shape[1:])
        full[self.columns] = W
        return full

    def map_coefficients(self, W, maps) -> np.ndarray:
        """:meth:`ColumnLayout.map_coefficients` of the kept columns."""
        return self.parent.map_coefficients(self._scatter(W), maps)[self.columns]

    def map_design(self, Phi, maps) -> np.ndarray:
        """:meth:`ColumnLayout.map_design` of the kept columns."""
        full = np.zeros((Phi.shape[0], self.parent.n_params))
        full[:, self.columns] = Phi
        return np.ascontiguousarray(self.parent.map_design(full, maps)[:, self.columns])


@functools.lru_cache(maxsize=256)
def _basis_map(degree, gamma, inverse):
    """:func:`fourier_to_bezier` (or its inverse), cached and read-only."""
    T = fourier_to_bezier(degree, gamma)
    T = np.linalg.inv(T) if inverse else T
    T.setflags(write=False)
    return T


def fourier_to_bezier(degree: int, gamma: float) -> np.ndarray:
    """``T`` with ``bezier(theta) = fourier(theta) @ T`` for one joint.

    Both bases span the same trigonometric polynomials, so ``T`` is exact; it is
    obtained from both bases evaluated at ``2 (degree + 1)`` angles.
    """
    theta = np.linspace(-2.5, 2.5, 2 * (degree + 1))[:, None]
    F, _ = joint_factors(theta, degree=degree, gamma=1.0 / 3.0, basis="fourier")
    B, _ = joint_factors(theta, degree=degree, gamma=gamma, basis="bezier")
    T, *_ = np.linalg.lstsq(F[:, 0], B[:, 0], rcond=None)
    return T


def paper_segments(terms, n):
    """Column segments of ``B_(M,C,h)`` (the paper's inverse-dynamics
    features), in the order of ``InverseDynamicsFeatures.transform``."""
    distal = tuple(range(1, n))
    segments = []
    for t in terms:
        if t == "inertia":
            segments += [Segment(f"qdd{j}", distal, 4) for j in range(n)]
        elif t == "coriolis":
            j, k = np.triu_indices(n)
            segments += [Segment(f"qd{a}*qd{c}", distal, 4) for a, c in zip(j, k)]
        elif t == "gravity":
            segments.append(Segment("h", tuple(range(n)), 2))
        elif t == "viscous":
            segments.append(Segment("viscous", (), n_mult=n))
        else:  # "coulomb", "stribeck"
            segments.append(Segment(t, (), n_mult=2 * n))
    return segments
