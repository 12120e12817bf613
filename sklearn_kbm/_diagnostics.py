"""What a fit warns about: too few samples, unexcited inputs, a rank-deficient
design (with the terms that weigh most in the undetermined directions)."""

from __future__ import annotations

import numpy as np

from ._warnings import warn_user

__all__ = ["Diagnostics"]


class Diagnostics:
    """The fit diagnostics of a set-up model.

    Parameters
    ----------
    ctx : FitContext
        The model's fit context (:mod:`._fit`): its structure, estimation
        mode and parameter count.
    """

    def __init__(self, ctx):
        self.name = ctx.name
        self.minimum_norm = ctx.mode.minimum_norm
        self.structure = ctx.structure
        self.n_params = ctx.n_params

    def minimum_samples(self) -> int:
        """Fewest samples that give as many equations as parameters."""
        return int(np.ceil(self.n_params / self.structure.rows_per_sample))

    def warn_if_underdetermined(self, m):
        """Warn when ``m`` samples give fewer equations than parameters (ridge)."""
        p = self.n_params
        if self.minimum_norm and m * self.structure.rows_per_sample < p:
            warn_user(
                f"{self.name} has {p} parameters and got {m} samples; "
                f"at least {self.minimum_samples()} samples are needed for a "
                f"unique solution. Returning the minimum-norm solution "
                f"(estimation='sparse' or 'bayesian' can do with fewer)."
            )

    def warn_if_rank_deficient(self, m, basis, rank=None, null_space=None):
        """Warn when enough samples still leave parameters undetermined,
        naming the terms that weigh most in the undetermined directions
        (``null_space``, in the coordinates of ``basis``)."""
        p = self.n_params
        if rank is None or rank >= p or m * self.structure.rows_per_sample < p:
            return  # full rank, or the sample count already warned
        where = ""
        if null_space is not None and basis == "fourier":
            layout = self.structure.column_layout
            # The two Coulomb levels of a joint (qd > 0, qd < 0) and a constant
            # torque are one function wherever qd != 0: with no sample at
            # qd = 0 their split is undetermined but predicts nothing else.
            benign = (layout.block == "coulomb") | (
                (layout.block == "h") & (layout.joints == 0)
            )
            outside = null_space[~benign]
            if not outside.size or np.linalg.norm(outside, 2) < 1e-6:
                return
            where = (
                f"; the {p - rank} undetermined combinations weigh most on "
                + layout.describe(null_space)
            )
        warn_user(
            f"the {m} samples determine only {rank} of the {p} parameters of "
            f"{self.name} (numerical rank){where}. Returning the "
            f"minimum-norm solution: predictions that need the undetermined "
            f"terms are not determined by the data (sample where they act, or "
            f"use estimation='bayesian' or alpha > 0)."
        )

    def warn_if_unexcited(self, lo, hi):
        """Warn when the data leave parameters undetermined, naming the inputs
        that never vary (``lo``/``hi``: column-wise range of X)."""
        missing = self.structure.missing_excitation(lo, hi)
        if missing:
            warn_user(
                f"the samples do not determine every parameter of "
                f"{self.name}: " + "; ".join(missing) + ". Predictions "
                "that need the missing terms are not determined by the data."
            )
