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

import numpy as np

from ._estimation.least_squares import NormalEquations

__all__ = ["fit_dask"]


def _chunk_statistics(estimator, X, y):
    """Partial normal equations of one chunk (on a worker)."""
    X, Y = estimator._validate_Xy(X, y, reset=False)
    ne = NormalEquations(estimator.n_params_, estimator._n_outputs_rows)
    estimator._accumulate(ne, X, Y)
    return dict(
        A=ne.A,
        B=ne.B,
        yy=ne.yy,
        ysum=ne.ysum,
        n_rows=ne.n_rows,
        m=X.shape[0],
        lo=X.min(axis=0),
        hi=X.max(axis=0),
    )


def _merge(parts):
    """Sum of partial statistics (one node of the reduction tree).

    Added into the first part's arrays: each partial result feeds exactly one
    node of the tree, and a fresh ``p x p`` copy costs far more than the sum
    (41 s against 0.8 s for the 4 GB Gram matrix of 6 joints, measured).
    """
    out = dict(parts[0])
    for p in parts[1:]:
        for key in ("A", "B", "yy", "ysum"):
            out[key] += p[key]
        out["n_rows"] += p["n_rows"]
        out["m"] += p["m"]
        out["lo"] = np.minimum(out["lo"], p["lo"])
        out["hi"] = np.maximum(out["hi"], p["hi"])
    return out


def fit_dask(estimator, X, y, *, split_every: int = 8):
    """Fit a KBM estimator on Dask arrays, chunk by chunk, on a cluster.

    Parameters
    ----------
    estimator : KBMForwardKinematics or KBMInverseDynamics
        Unfitted or fitted; it is refitted (every ``estimation`` mode, row
        weights and friction as in :meth:`fit`).
    X : dask.array.Array of shape (m, n_features)
        Chunked along the samples only (one column chunk).
    y : dask.array.Array of shape (m,) or (m, n_outputs)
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
    estimator._validate_params()
    Xb = X.to_delayed().ravel()
    yb = y.to_delayed().ravel()
    # the set-up (feature layout, row weights) on the client, from the first
    # chunk and the targets' range over all chunks (so that
    # output_weights="auto" is that of fit on all the data)
    X0, y0, y_lo, y_hi = dask.compute(Xb[0], yb[0], y.min(axis=0), y.max(axis=0))
    X0, Y0 = estimator._validate_Xy(X0, y0, reset=True)
    Y_aug = np.vstack(
        [
            np.reshape(Y0, (len(Y0), -1)),
            np.reshape(y_lo, (1, -1)),
            np.reshape(y_hi, (1, -1)),
        ]
    )
    estimator._setup(
        np.vstack([X0, X0[:1], X0[:1]]), Y_aug if np.ndim(Y0) == 2 else Y_aug[:, 0]
    )
    estimator._check_mode_parameters()
    estimator._check_normal_size()
    estimator._prepare_normal(X0)  # the solve basis, from the first chunk
    stats = dask.delayed(_chunk_statistics)
    level = [stats(estimator, a, b) for a, b in zip(Xb, yb)]
    merge = dask.delayed(_merge)
    k = max(int(split_every), 2)
    while len(level) > 1:
        level = [merge(level[i : i + k]) for i in range(0, len(level), k)]
    (total,) = dask.compute(level[0])
    ne = NormalEquations(estimator.n_params_, estimator._n_outputs_rows)
    ne.A, ne.B, ne.yy, ne.ysum = total["A"], total["B"], total["yy"], total["ysum"]
    ne.n_rows = total["n_rows"]
    estimator._warn_if_unexcited(total["lo"], total["hi"])
    return estimator._store_batch(*estimator._solve_normal(ne, total["m"]), total["m"])
