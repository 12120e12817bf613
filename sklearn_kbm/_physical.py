"""A positive-definite inertia matrix for every fitted inverse-dynamics model.

User guide, :ref:`positive-inertia`. After each batch fit the model's ``M(q)``
is searched for angles where it is not positive definite
(:mod:`._inertia`); with ``positive_inertia="enforce"`` (the default of the
Bayesian mode) the coefficients are then moved to the nearest ones whose ``M`` is positive definite
(:mod:`._inertia_projection`: the constrained maximum a posteriori in the
Bayesian mode). ``certify_inertia`` proves it on the whole torus.
"""

from __future__ import annotations

from sklearn.utils.validation import check_is_fitted

from ._inertia import CERTIFY_MAX_BOXES
from ._inertia_projection import check, project
from ._warnings import warn_user

__all__ = ["PositiveInertiaMixin"]

#: ``positive_inertia="auto"`` enforces up to this many joints; beyond, it
#: checks: noisy 6-joint UR5 and PUMA fits (2000 samples) were still not
#: positive definite after the projection's 60 rounds (about half the fit's
#: time), nor was a 7-joint xArm7 fit.
AUTO_ENFORCE_MAX_JOINTS = 5
#: ``"auto"`` keeps a projection only inside this credible region of the
#: posterior: beyond it the data contradict a positive-definite ``M`` (a fit
#: with fewer torque rows than parameters, where forcing one multiplied the
#: test nMSE by 60-70 on a 4-joint PUMA of 60 samples).
AUTO_CREDIBLE = 0.99


class PositiveInertiaMixin:
    """``positive_inertia`` of :class:`~sklearn_kbm.KBMInverseDynamics`."""

    def _store_batch(self, W, info, m):
        super()._store_batch(W, info, m)
        self.inertia_certificate_ = None
        return self

    def _finish_batch(self):
        """The search, projection or check of ``positive_inertia`` on the
        final coefficients of a batch fit (not on the intermediate refits of
        ``output_weights="noise"``: at 7 joints the check alone takes as long
        as a refit)."""
        super()._finish_batch()
        mode, credible = self.positive_inertia, None
        if mode == "auto":
            mode = "off"
            if getattr(self, "_posterior", None):  # a Bayesian fit
                big = self.n_joints_ > AUTO_ENFORCE_MAX_JOINTS
                mode = "check" if big else "enforce"
                credible = AUTO_CREDIBLE
        if mode == "off" or "inertia" not in self.terms_:
            return self
        structure = self._structure
        if mode == "check":
            cert = check(structure, self.coef_)
        else:
            coef, cert = project(
                structure,
                self.coef_,
                getattr(self, "_posterior", None),
                credible=credible,
            )
            self.coef_ = coef
        self.inertia_certificate_ = cert
        if not cert.positive_definite:
            self._warn_not_pd(cert)
        return self

    def _warn_not_pd(self, cert):
        q = ", ".join(f"{v:.3f}" for v in cert.angles)
        if cert.projected:
            fix = "the projection did not reach it; refit with more samples"
        elif cert.credible_limit is not None:
            fix = (
                f"the nearest positive-definite model is outside the posterior's "
                f"{AUTO_CREDIBLE:.0%} credible region (squared distance at least "
                f"{cert.posterior_distance:.3g}, limit {cert.credible_limit:.3g}): "
                f"the data contradict it, and forcing it costs accuracy where the "
                f"data are. The unconstrained model is kept; refit with more "
                f"samples, or enforce_positive_inertia() for the positive-definite "
                f"one"
            )
        else:
            fix = "use positive_inertia='enforce' or enforce_positive_inertia()"
        warn_user(
            f"the learned inertia matrix is not positive definite: its smallest "
            f"(whitened) eigenvalue is {cert.min_eigenvalue:.3g} at q = [{q}]; "
            f"forward dynamics and energies are not physical there ({fix})."
        )

    def _incremental_update(self, X, Y):
        # NLMS and RLS steps are not constrained: the certificate is stale
        self.inertia_certificate_ = None
        return super()._incremental_update(X, Y)

    def certify_inertia(self, *, max_boxes: int = CERTIFY_MAX_BOXES):
        """Prove that the learned ``M(q)`` is positive definite for every ``q``.

        Branch and bound over boxes of the torus of joint angles, with a
        Taylor bound relative to ``M`` at each box centre (user guide,
        :ref:`positive-inertia`). The result is stored as
        ``inertia_certificate_``.

        Parameters
        ----------
        max_boxes : int, default=200000
            Boxes the proof may evaluate (a 4-joint model needs 1e4 to 1e6);
            where they run out the status is ``"sampled"``.

        Returns
        -------
        certificate : InertiaCertificate
            ``status`` ``"certified"`` (with ``lower_bound``, the proved
            smallest whitened eigenvalue), ``"sampled"`` (no counterexample,
            no proof) or ``"not positive definite"`` (with ``angles``).
        """
        check_is_fitted(self)
        self._require("inertia")
        cert = check(self._structure, self.coef_, prove=True, max_boxes=max_boxes)
        if self.inertia_certificate_ is not None:
            cert.projected = self.inertia_certificate_.projected
            cert.n_cuts = self.inertia_certificate_.n_cuts
        self.inertia_certificate_ = cert
        return cert

    def enforce_positive_inertia(
        self, *, prove: bool = False, max_boxes: int = CERTIFY_MAX_BOXES
    ):
        """Move the model to the nearest one whose ``M(q)`` is positive definite.

        What ``positive_inertia="enforce"`` does at the end of each batch fit,
        on demand (after :meth:`partial_fit`, or on a model fitted with
        ``"check"``). The nearest model is in the metric of the Bayesian
        posterior where there is one (the constrained maximum a posteriori),
        else in the mean square of ``M`` over the torus.

        Parameters
        ----------
        prove : bool, default=False
            Add constraints until the branch and bound of
            :meth:`certify_inertia` proves the result (or runs out of
            ``max_boxes``), not only until the search finds no violation.
        max_boxes : int, default=200000
            Budget of the proof.

        Returns
        -------
        self : object
            With the new ``coef_`` and ``inertia_certificate_``.
        """
        check_is_fitted(self)
        self._require("inertia")
        self.coef_, cert = project(
            self._structure,
            self.coef_,
            getattr(self, "_posterior", None),
            prove=prove,
            max_boxes=max_boxes,
        )
        self.inertia_certificate_ = cert
        if not cert.positive_definite:
            self._warn_not_pd(cert)
        return self
