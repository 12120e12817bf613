"""Study hooks: what the benchmarks measure inside the models, as public
functions of the experiments layer (the package's internals stay private).

These are for studies of the method (the column layouts, the chain's random
starts, the two-stage Bayesian fit's settings and stages); they follow the
package's internals and carry no deprecation period.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

import numpy as np

from .. import _wide
from .._chain.fit import ChainProblem, _start
from .._lagrangian import LagrangianLayout
from .._paper_map import lagrangian_to_paper
from .._structures import LagrangianStructure

__all__ = [
    "chain_problem",
    "chain_start_cost",
    "lagrangian_design",
    "lagrangian_layout",
    "lagrangian_to_paper",
    "wide_candidates_max",
    "wide_fit_settings",
]


def lagrangian_layout(n_joints: int, *, friction=()) -> LagrangianLayout:
    """The column layout of the Lagrangian model (``n_params``, the blocks of
    ``M``, the potential and friction), as ``KBMInverseDynamics`` builds it.

    Parameters
    ----------
    n_joints : int
        Joints.
    friction : tuple of str, default=()
        Friction terms (``"viscous"``, ``"coulomb"``, ``"stribeck"``).

    Returns
    -------
    layout : LagrangianLayout
        Its ``n_params`` is the model's parameter count.

    Examples
    --------
    >>> from sklearn_kbm.experiments import lagrangian_layout
    >>> lagrangian_layout(4).n_params
    666
    """
    return LagrangianLayout(n_joints, friction=tuple(friction))


def lagrangian_design(X, n_joints: int, columns=None) -> np.ndarray:
    """The Lagrangian model's rigid-body design (Fourier basis, unweighted
    rows, ``n_joints`` rows per sample) of rows ``X = [q, qd, qdd]``.

    Parameters
    ----------
    X : ndarray of shape (n_samples, 3 * n_joints)
        Rows ``[q, qd, qdd]``.
    n_joints : int
        Joints.
    columns : ndarray of int or None, default=None
        Sorted columns to form (None: all); only these are computed, so a
        sparse support of a wide model stays small.

    Returns
    -------
    Phi : ndarray of shape (n_samples * n_joints, n_columns)
        The design; its column groups are
        ``lagrangian_layout(n_joints).columns.groups(grouping)``.
    """
    structure = LagrangianStructure(
        LagrangianLayout(n_joints),
        terms=("inertia", "coriolis", "gravity"),
        basis="fourier",
        gamma=np.full(n_joints, 0.5),
        center=np.zeros(n_joints),
        output_weights=np.ones(n_joints),
    )
    return structure.design_columns(np.asarray(X, dtype=float), columns)


def chain_problem(X, y, n_joints: int, *, armature: bool = True) -> ChainProblem:
    """The least-squares problem that :class:`~sklearn_kbm.KBMChainDynamics`
    searches (its default row weights; armature columns as its default fit).

    Parameters
    ----------
    X : ndarray of shape (n_samples, 3 * n_joints)
        Rows ``[q, qd, qdd]``.
    y : ndarray of shape (n_samples, n_joints)
        Torques.
    n_joints : int
        Joints.
    armature : bool, default=True
        Whether the armature columns are in the problem.

    Returns
    -------
    problem : object
        Its ``norm2`` is the weighted targets' squared norm.
    """
    n = n_joints
    q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
    span = y.max(0) - y.min(0)
    extra = np.zeros((len(X), n, n if armature else 0))
    if armature:
        extra[:, np.arange(n), np.arange(n)] = qdd
    return ChainProblem(q, qd, qdd, y, span.max() / span, extra, g=9.81, rcond=1e-10)


def chain_start_cost(problem, seed: int, *, max_iter=100, length=0.05, tol=1e-3):
    """The cost one random start of the chain's search reaches.

    Parameters
    ----------
    problem : object
        From :func:`chain_problem`.
    seed : int
        The start's seed.
    max_iter, length, tol : float
        The start's Levenberg-Marquardt iterations, random link length and
        tolerance (the estimator's defaults).

    Returns
    -------
    cost : float
        The weighted residual sum of squares, relative to ``problem.norm2``.
    """
    return _start(problem, seed, max_iter, length, tol)[2] / problem.norm2


def wide_candidates_max() -> int:
    """Most candidate columns the two-stage Bayesian fit keeps (7 joints).

    Returns
    -------
    n : int
        The cap.
    """
    return _wide.WIDE_CANDIDATES_MAX


@contextmanager
def wide_fit_settings(*, rounds=None, group_share=None, stage_seconds=None):
    """Settings of the two-stage Bayesian fit within a ``with`` block.

    Parameters
    ----------
    rounds : int or None
        Screening rounds (None: the package's default).
    group_share : float or None
        Share of a group's energy its candidates keep (None: the default).
    stage_seconds : dict or None
        Filled with the wall time of the screening (``"screen"``) and the
        posterior (``"posterior"``) stages of the fits in the block.

    Yields
    ------
    settings : dict
        The settings in force (``rounds``, ``group_share``).
    """
    saved = (_wide.WIDE_ROUNDS, _wide.WIDE_GROUP_SHARE, _wide._screen, _wide._posterior)
    if rounds is not None:
        _wide.WIDE_ROUNDS = int(rounds)
    if group_share is not None:
        _wide.WIDE_GROUP_SHARE = float(group_share)
    if stage_seconds is not None:
        for key, name in (("screen", "_screen"), ("posterior", "_posterior")):
            setattr(_wide, name, _timed(getattr(_wide, name), key, stage_seconds))
    try:
        yield {"rounds": _wide.WIDE_ROUNDS, "group_share": _wide.WIDE_GROUP_SHARE}
    finally:
        (_wide.WIDE_ROUNDS, _wide.WIDE_GROUP_SHARE, _wide._screen, _wide._posterior) = (
            saved
        )


def _timed(fn, key, spent):
    def wrapper(*args, **kw):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kw)
        finally:
            spent[key] = spent.get(key, 0.0) + time.perf_counter() - t0

    return wrapper
