"""Fitting on a Dask cluster: partial normal equations per chunk, summed in a tree.

A KBM fit is a sum over samples: each chunk of samples gives its partial
normal equations ``Phi^T Phi``, ``Phi^T y`` (``p x p`` and ``p x k``), which a
worker computes where the chunk lives; the partial sums are added pairwise in
a tree (``split_every`` at a time), and the solve (ridge, GCV, the Bayesian
or sparse mode) runs once on the client. The result equals :meth:`fit` on the
same data to rounding. Memory per worker: one chunk's design plus two
``p x p`` matrices (``p^2 * 8`` bytes each: 27 MB for the paper structure with
4 joints, 3.5 MB for the Lagrangian structure with 4, 4.3 GB with 6).

Needs ``dask`` (``pip install "sklearn_kbm[dask]"``); a
``distributed.Client`` is used when one is active, else Dask's default
scheduler.
"""

from __future__ import annotations

from ._fit import begin_fit, chunk_samples, fit_from_statistics, sample_statistics

#: The building blocks of :func:`fit_dask` (and of ``fit`` and
#: ``fit_batches``), for other ways of gathering samples: ``begin_fit`` sets
#: an estimator up from its first samples and returns the fit's plan,
#: ``sample_statistics(plan, X, y)`` gives the mergeable statistics of any
#: samples (``stats.merge(other)``), ``fit_from_statistics(stats)`` solves
#: and stores; ``chunk_samples`` is the samples per design block.
__all__ = [
    "begin_fit",
    "chunk_samples",
    "fit_dask",
    "fit_from_statistics",
    "sample_statistics",
]


def _merge(parts):
    """Sum of partial statistics (one node of the reduction tree).

    Added into the first part's arrays: each partial result feeds exactly one
    node of the tree, and a fresh ``p x p`` copy costs far more than the sum
    (41 s against 0.8 s for the 4 GB Gram matrix of 6 joints, measured).
    """
    out = parts[0]
    for part in parts[1:]:
        out.merge(part)
    return out


def fit_dask(estimator, X, y, *, split_every: int = 8):
    """Fit a KBM estimator on Dask arrays, chunk by chunk, on a cluster.

    Parameters
    ----------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        Unfitted or fitted; it is refitted (every ``estimation`` mode, row
        weights and friction as in :meth:`fit`).
    X : dask.array.Array of shape (n_samples, n_features)
        Chunked along the samples only (one column chunk).
    y : dask.array.Array of shape (n_samples,) or (n_samples, n_outputs)
        With the same row chunks as ``X``.
    split_every : int, default=8
        Fan-in of the tree that sums the partial normal equations.

    Returns
    -------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        The estimator passed in, fitted.

    Notes
    -----
    ``output_weights="auto"`` comes from the targets' range over all chunks
    (one extra pass over ``y``), as in :meth:`fit`. The Bayesian mode works from the normal equations:
    on noise-free data its residuals are then exact only to about
    ``1e-16`` of the targets' power (``fit`` on in-memory data computes them
    from the design).

    Examples
    --------
    >>> import dask.array as da
    >>> from sklearn_kbm import KBMInverseDynamics
    >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
    >>> from sklearn_kbm.distributed import fit_dask
    >>> robot = load_robot("puma560", n_joints=3)
    >>> X, y = make_inverse_dynamics(robot, 600, random_state=0)
    >>> model = fit_dask(
    ...     KBMInverseDynamics(), da.from_array(X, chunks=(150, -1)),
    ...     da.from_array(y, chunks=(150, -1)),
    ... )
    >>> bool(abs(model.predict(X) - y).max() < 1e-8)
    True
    """
    import dask
    import dask.array as da

    if not isinstance(X, da.Array) or not isinstance(y, da.Array):
        raise TypeError(
            f"fit_dask needs dask arrays X and y; got {type(X).__name__} and "
            f"{type(y).__name__} (use fit or fit_batches for in-memory data)."
        )
    if X.ndim != 2 or X.numblocks[1] != 1:
        raise ValueError(
            f"X must be 2-D and chunked along the samples only; got {X.ndim} "
            f"dimensions and {X.numblocks} blocks (rechunk with chunks=(rows, -1))."
        )
    if y.shape[0] != X.shape[0] or y.chunks[0] != X.chunks[0]:
        raise ValueError(
            f"y must have the row chunks of X: {X.chunks[0][:3]}...; got "
            f"{y.chunks[0][:3]}... (rechunk y like X)."
        )
    if y.ndim == 2 and y.numblocks[1] != 1:
        y = y.rechunk({1: -1})
    Xb = X.to_delayed().ravel()
    yb = y.to_delayed().ravel()
    # the set-up (feature layout, row weights) on the client, from the first
    # chunk and the targets' range over all chunks (so that
    # output_weights="auto" is that of fit on all the data)
    X0, y0, y_lo, y_hi = dask.compute(Xb[0], yb[0], y.min(axis=0), y.max(axis=0))
    _, _, plan = begin_fit(estimator, X0, y0, y_range=(y_lo, y_hi), solver="normal")
    stats = dask.delayed(sample_statistics)
    level = [stats(plan, a, b) for a, b in zip(Xb, yb)]
    merge = dask.delayed(_merge)
    k = max(int(split_every), 2)
    while len(level) > 1:
        level = [merge(level[i : i + k]) for i in range(0, len(level), k)]
    (total,) = dask.compute(level[0])
    # the workers' statistics carry copies of the plan: the client's own
    # plan stores the solution into this estimator
    total.plan = plan
    return fit_from_statistics(total)
