"""``partial_fit``'s steps for the KBM estimators: NLMS or RLS over the
samples in order, a chunk of design rows at a time (the array algorithms are
in :mod:`._estimation.incremental`)."""

from __future__ import annotations

import numpy as np

from ._estimation.incremental import (
    RLS_MAX_PARAMS,
    nlms_update,
    rls_init_matrix,
    rls_update,
)
from ._fit import FIT_MAX_BYTES, chunk_samples

__all__ = ["IncrementalMixin"]

#: ``rls_init="auto"``: ``P = RLS_AUTO_SCALE / s * I`` with ``s`` the mean
#: squared feature value of the first batch; RLS then equals ridge with an
#: ``alpha`` of ``1e-6`` times the per-sample scale (a negligible bias).
RLS_AUTO_SCALE = 1e6


class IncrementalMixin:
    """The incremental update of :meth:`partial_fit` (the estimator's
    structure gives the rows, its parameters the rule)."""

    def _incremental_update(self, X, Y):
        """NLMS or RLS steps over the samples in order, a chunk of design rows
        at a time (memory independent of the batch size)."""
        structure = self._structure
        W = self._get_W().copy()
        method = self.incremental
        if method == "auto":
            method = "rls" if self.n_params_ <= RLS_MAX_PARAMS else "nlms"
        step = chunk_samples(structure.rows_per_sample, self.n_params_)
        chunks = [slice(a, a + step) for a in range(0, X.shape[0], step)]
        if method == "nlms":
            # one normalised step per equation (row): invariant to row weights;
            # in Fourier coordinates, where the features are orthogonal over
            # the circle and the steps converge (in Bezier ones they crawl)
            W = structure.to_fourier(W)
            for sl in chunks:
                Phi, T = self._weighted_rows(X[sl], Y[sl], basis="fourier")
                nlms_update(
                    W, Phi, T, learning_rate=self.learning_rate, epsilon=self.epsilon
                )
            W = structure.from_fourier(W)
        else:  # rls
            P = getattr(self, "_P", None)
            if P is None:
                self._check_rls_size()
            for sl in chunks:
                Phi, T = self._weighted_rows(X[sl], Y[sl])
                if P is None:
                    init = self._rls_init_value(X, Y, chunks, Phi)
                    P = rls_init_matrix(self.n_params_, init)
                W, P = rls_update(
                    W,
                    P,
                    Phi,
                    T,
                    forgetting_factor=self.forgetting_factor,
                    rows_per_step=structure.rows_per_sample,
                )
            self._P = P
        self._set_W(W)
        self.n_samples_seen_ += X.shape[0]
        return self

    def _check_rls_size(self):
        """Refuse, before allocating, an RLS ``P`` beyond the limit of a fit's
        arrays."""
        p = self.n_params_
        if 8.0 * p * p > FIT_MAX_BYTES:
            raise ValueError(
                f"incremental='rls' keeps a {p} x {p} matrix "
                f"({8.0 * p * p / 2**30:.1f} GiB), more than the limit of "
                f"{FIT_MAX_BYTES / 2**30:.0f} GiB; use incremental='nlms' (or "
                f"'auto', which takes NLMS beyond {RLS_MAX_PARAMS} parameters)."
            )

    def _rls_init_value(self, X, Y, chunks, first):
        """RLS's initial ``P = value * I`` (``first``: the design rows of the
        first chunk)."""
        p = self.n_params_
        init = self.rls_init
        if not isinstance(init, str):
            return init
        # "auto": scale-aware, from the mean squared feature value of the batch
        # (a second pass over the design only for a batch of several chunks)
        parts = (
            [first]
            if len(chunks) == 1
            else (self._weighted_rows(X[sl], Y[sl])[0] for sl in chunks)
        )
        total, rows = 0.0, 0
        for Phi in parts:
            total += float(np.sum(Phi * Phi))
            rows += Phi.shape[0]
        s = total / max(rows, 1) / p
        return RLS_AUTO_SCALE / s if s > 0 else RLS_AUTO_SCALE
