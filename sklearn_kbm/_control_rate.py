"""The control-rate evaluators of a fitted :class:`KBMInverseDynamics`: one
torque in microseconds (``fast_predictor``), adapted by RLS at every step
(``adaptive_predictor``)."""

from __future__ import annotations

from sklearn.utils.validation import check_is_fitted

from .evaluators import (
    LagrangianTorqueEvaluator,
    RLSTorqueEvaluator,
    TorqueEvaluator,
)

__all__ = ["ControlRateMixin"]


class ControlRateMixin:
    """``fast_predictor`` and ``adaptive_predictor`` of the KBM inverse
    dynamics (its structure object chooses the evaluator's form)."""

    def fast_predictor(
        self, *, form: str = "auto"
    ) -> TorqueEvaluator | LagrangianTorqueEvaluator:
        """A control-rate evaluator of the fitted torques: one sample in microseconds.

        The model is converted once into explicit Fourier coefficients
        (mapped exactly from any ``basis``). The evaluator does no input
        validation and is a snapshot of the model (see
        :mod:`sklearn_kbm.evaluators`); :meth:`predict` keeps its checks.

        Parameters
        ----------
        form : {"auto", "paper", "lagrangian"}, default="auto"
            ``"paper"``: a :class:`~sklearn_kbm.evaluators.TorqueEvaluator`,
            the coefficients of the paper's structure ``B_(M,C,h)`` (the
            Lagrangian structure's torques lie in that span, and its
            parameters are mapped onto it exactly by index arithmetic); it
            also adapts by NLMS (``nlms_step``). ``"lagrangian"`` (Lagrangian
            structure, 3 or more joints): a
            :class:`~sklearn_kbm.evaluators.LagrangianTorqueEvaluator`, which
            evaluates ``M``, its gradient and ``dV/dq`` from the Lagrangian
            parameters directly, with ten times fewer coefficients at 6
            joints. ``"auto"``: ``"lagrangian"`` for a Lagrangian model of 5
            or more joints (where it is the faster; user guide,
            :ref:`control-rate`), else ``"paper"``.

        Returns
        -------
        evaluator : TorqueEvaluator or LagrangianTorqueEvaluator
            ``evaluator(q, qd, qdd)`` for one sample, ``evaluator.predict_rows(X)``
            for a small batch.

        Examples
        --------
        >>> import numpy as np
        >>> from sklearn_kbm import KBMInverseDynamics
        >>> from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
        >>> robot = load_robot("puma560", n_joints=3)
        >>> X, y = make_inverse_dynamics(robot, 400, random_state=0)
        >>> model = KBMInverseDynamics(basis="fourier").fit(X, y)
        >>> tau = model.fast_predictor()(X[0, :3], X[0, 3:6], X[0, 6:])
        >>> bool(np.allclose(tau, model.predict(X[:1])[0], rtol=1e-10, atol=1e-10))
        True
        """
        check_is_fitted(self)
        if form not in ("auto", "paper", "lagrangian"):
            raise ValueError(
                f"form must be 'auto', 'paper' or 'lagrangian'; got {form!r}."
            )
        chosen = self._structure.default_evaluator(form)
        if chosen == "lagrangian":
            return LagrangianTorqueEvaluator(self)
        return TorqueEvaluator(self)

    def adaptive_predictor(
        self,
        *,
        forgetting_factor: float = 1.0,
        rls_init: float | str = "auto",
        inflation: float = 100.0,
        drift: float = 0.0,
    ) -> RLSTorqueEvaluator:
        """A control-rate evaluator that adapts by RLS (Lagrangian structure).

        As :meth:`fast_predictor`, plus ``rls_step(q, qd, qdd, tau)``: one
        recursive-least-squares step on the model's Lagrangian parameters
        from a measured sample; see
        :class:`~sklearn_kbm.evaluators.RLSTorqueEvaluator`, which this
        builds, for the parameters and the user guide
        (:ref:`control-rate`) for what each setting achieves in a 1 kHz loop.

        Parameters
        ----------
        forgetting_factor : float, default=1.0
            RLS's ``lambda`` in (0, 1]; below 1 old samples fade (``drift``
            tracks a changing load more reliably).
        rls_init : float or {"auto", "posterior"}, default="auto"
            ``P`` at the start: ``"posterior"`` (a model fitted with
            ``estimation="bayesian"``): ``inflation * beta * Sigma``, the
            Bayesian fit's posterior covariance; a float ``c``: ``P = c * I``
            (in Fourier coordinates, with torques scaled by
            ``output_weights_``); ``"auto"``: ``"posterior"`` where the model
            has a posterior, else ``1.0``.
        inflation : float, default=100.0
            Factor on the posterior covariance (``rls_init="posterior"``).
        drift : float, default=0.0
            ``P += drift * P0`` after every step (``P0``: ``P`` at the
            start): the parameters' random walk per step; 0 for a load that
            does not change.

        Returns
        -------
        evaluator : RLSTorqueEvaluator
            ``evaluator(q, qd, qdd)``, ``evaluator.rls_step(q, qd, qdd, tau)``.
        """
        return RLSTorqueEvaluator(
            self,
            forgetting_factor=forgetting_factor,
            rls_init=rls_init,
            inflation=inflation,
            drift=drift,
        )
