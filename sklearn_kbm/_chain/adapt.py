"""Online adaptation and payload identification of a fitted chain.

The chain's torques are linear in its linear parameters ``x`` (the links'
inertial parameters and the joint terms) once the geometry is fixed:
``tau = A(q, qd, qdd) x``. Both methods here keep the learned geometry and
work on ``x`` alone.

``partial_fit`` is recursive least squares with exponential forgetting
``lambda`` per sample. A batch of ``k`` samples (rows ``A_i``, weighted
targets ``b_i``) updates the state ``(x, P)`` exactly as the information
form

    P_new^-1 = lambda^k P^-1 + sum_i lambda^(k-1-i) A_i^T A_i
    x_new    = x + P_new sum_i lambda^(k-1-i) A_i^T (b_i - A_i x)

says, through the Woodbury identity in chunks (no inverse of ``P``). The
update moves ``x`` only within the directions the fit's rows determine (the
chain's unidentifiable combinations are structural: no later row sees them
either, and forgetting would blow ``P`` up along them): ``x = x_fit + V z``
with ``V`` the fit design's right singular vectors, and after ``fit``
``P = diag(1 / s^2)`` of its singular values, so that with ``lambda = 1``
the next batch is weighed against the training rows as one least squares
would.

``fit_payload`` identifies a load fixed to the last link: the residual
torques of loaded data against the model are linear in the load's ten
parameters in the last link's frame, which a physically consistent solve
(one body) and its covariance under the model's noise give.
"""

from __future__ import annotations

import copy

import numpy as np
from numpy.typing import ArrayLike
from sklearn.utils.validation import check_is_fitted, validate_data

from .adaptive import ChainRLSEvaluator
from .payload import given_arm_information, load_information, refine_with_load, summary
from .physical import body_parameters, link_bodies, physical_solve, pseudo_inertia

__all__ = ["ChainAdaptMixin"]

#: Samples per Woodbury step of the recursive least squares.
_CHUNK = 32


class ChainAdaptMixin:
    """``partial_fit`` (recursive least squares with forgetting) and
    ``fit_payload`` of a :class:`~sklearn_kbm.KBMChainDynamics`."""

    def _init_adaptation(self, problem):
        """The recursive least squares' basis and covariance of the fit's
        rows."""
        A = problem.design(self.geometry_)
        _, s, Vt = np.linalg.svd(A, full_matrices=False)
        keep = s > self.rcond * s[0] if s.size and s[0] > 0 else np.zeros(s.size, bool)
        self.rls_basis_ = Vt[keep].T
        self.rls_covariance_ = np.diag(1.0 / s[keep] ** 2)
        self.n_updates_ = 0

    def _rls_start(self):
        """The covariance the next update starts from: after the fit, times
        ``rls_inflation`` (read then, so that ``set_params`` after ``fit``
        counts)."""
        P = self.rls_covariance_
        return P * self.rls_inflation if self.n_updates_ == 0 else P

    def _rows(self, X, Y):
        problem = self._problem(X, Y)
        return problem.design(self.geometry_), problem.b

    def _rls_update(self, X, Y):
        """One batch of recursive least squares with forgetting."""
        n, lam = self.n_joints_, float(self.forgetting)
        x, P, V = self.coef_.copy(), self._rls_start(), self.rls_basis_
        for a in range(0, len(X), _CHUNK):
            A, b = self._rows(X[a : a + _CHUNK], Y[a : a + _CHUNK])
            Az = A @ V
            k = len(A) // n
            # sample i of k weighs lambda^(k-1-i); the prior lambda^k
            w = np.repeat(lam ** np.arange(k - 1, -1, -1.0), n)
            Pk = P / lam**k
            S = np.diag(1.0 / w) + Az @ Pk @ Az.T
            G = np.linalg.solve(S, Az @ Pk).T  # Pk Az^T S^-1
            x = x + V @ (G @ (b - A @ x))
            P = Pk - G @ (Az @ Pk)
            P = 0.5 * (P + P.T)
        self.coef_ = x
        self.rls_covariance_ = P
        self.n_updates_ += len(X)
        self._set_links()

    def _set_links(self):
        n = self.n_joints_
        self.link_mass_, self.link_com_, self.link_inertia_ = link_bodies(
            self.coef_[: 10 * n]
        )

    def partial_fit(self, X, y):
        """Adapt the linear parameters to new samples (geometry fixed).

        The first call on an unfitted estimator is :meth:`fit` (the geometry
        search needs a batch that determines it); later calls update the
        links' inertial parameters and the joint terms by recursive least
        squares with the forgetting factor ``forgetting`` per sample, the
        learned geometry and ``output_weights_`` fixed. The update is not
        constrained: after it, a link need not be a rigid body (use
        :meth:`fit_payload` for a physically consistent load).

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]``.
        y : array-like of shape (n_samples, n_joints) or (n_samples,)
            Joint torques (N m).

        Returns
        -------
        self : KBMChainDynamics
            The adapted estimator.
        """
        if not hasattr(self, "coef_"):
            return self.fit(X, y)
        X, Y = self._adapt_data(X, y)
        self._rls_update(X, Y)
        return self

    def _adapt_data(self, X, y):
        check_is_fitted(self)
        X, y = validate_data(
            self, X, y, reset=False, multi_output=True, y_numeric=True, dtype=np.float64
        )
        Y = y.reshape(len(y), -1)
        n = self.n_joints_
        if Y.shape[1] != n:
            raise ValueError(
                f"y has {Y.shape[1]} columns; the model was fitted to {n} joint torques."
            )
        return X, Y

    def adaptive_predictor(self, *, forgetting_factor=1.0, inflation=1.0):
        """A control-rate evaluator that adapts by recursive least squares.

        As :meth:`fast_predictor`, plus ``rls_step(q, qd, qdd, tau)``: one
        step of :meth:`partial_fit`'s recursion from a measured sample, in
        microseconds (Pinocchio's joint torque regressor of the exported
        model); see :class:`~sklearn_kbm.evaluators.ChainRLSEvaluator`.

        Parameters
        ----------
        forgetting_factor : float, default=1.0
            ``lambda`` in (0, 1] per step.
        inflation : float, default=1.0
            Factor on ``rls_covariance_`` at the start.

        Returns
        -------
        evaluator : ChainRLSEvaluator
            ``evaluator(q, qd, qdd)``, ``evaluator.rls_step(q, qd, qdd, tau)``.
        """
        check_is_fitted(self)
        return ChainRLSEvaluator(
            self, forgetting_factor=forgetting_factor, inflation=inflation
        )

    def fit_payload(self, X, y, *, tare=None, refine=True, max_iter=20):
        """Identify a load fixed to the last link from loaded joint data.

        The torques ``y`` of the arm carrying the load, less this model's
        prediction, are linear in the load's ten inertial parameters in the
        last link's frame (mass, first moment, inertia about the frame's
        origin). They are solved for with the load a rigid body (its
        pseudo-inertia positive definite, as the links' with
        ``physical=True``), with a weak prior around a reference body for
        what the motion does not excite, and their covariance follows from
        the model's noise (``noise_std_``).

        The learned arm's own errors enter the residual torques: a lever of
        the last frame learned a few per cent short scales the load's mass
        up by as much. With ``refine=True`` the load and the arm's
        parameters are first estimated together (Gauss-Newton on the loaded
        data's likelihood with the fit's Laplace approximation as the arm's
        prior, the arm moved only along the directions its fit determined);
        the load is then solved for at the refined arm as above and
        reported in ``payload_``. Where the refined arm's links all stay
        rigid bodies the returned model is the refined arm with the load
        (``payload_["refined"] == "model"``); else it is this model with the
        load solved at it, and only the estimate is the refined one
        (``"estimate"``; ``"no"`` without ``refine``). Measured with the
        7-joint Panda learned at 5 % noise, a 1 kg load: mass error 7.6 %
        without, 1.3 % with (the last lever 0.0798 m learned, 0.0888 m
        refined, 0.088 m true).

        A *tare*, joint data of the arm without the load on the same motion
        (as a scale is zeroed before it weighs), tells the refinement what
        the arm alone does along exactly the directions the load's
        excitation exercises: the arm's errors then cancel from the load
        instead of entering it. Measured on the same Panda, five draws of
        the arm, 10 s of loaded and 10 s of unloaded excitation: see the
        user guide's payload section.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]`` of the loaded arm.
        y : array-like of shape (n_samples, n_joints) or (n_samples,)
            Its joint torques (N m).
        tare : tuple (X_tare, y_tare) or None, default=None
            Rows ``[q, qd, qdd]`` and torques of the arm *without* the load,
            best on the same motion as ``X``. They enter the refinement as
            the arm's data (so they need ``refine=True``).
        refine : bool, default=True
            Refine the arm together with the load first.
        max_iter : int, default=20
            Gauss-Newton iterations of the refinement at most.

        Returns
        -------
        model : KBMChainDynamics
            A copy of this model with the load added to its last link, and
            ``payload_``: a dict with ``mass`` (kg), ``com`` (3,) (m, in the
            last link's frame: the last joint's axis is ``z``), ``inertia``
            (3, 3) about the centre of mass (kg m^2), ``params`` (10,),
            ``covariance`` (10, 10) of ``params`` (with ``refine=True`` the
            arm's own uncertainty marginalised out: the refinement's
            Gauss-Newton posterior of arm and load; ``covariance_given_arm``
            is the covariance were the arm exact), ``mass_std``, ``com_std``
            (3,) from ``covariance`` (infinite where the data do not
            determine them; :meth:`payload_precision` plans a motion that
            does), and ``excitation`` (10,): the singular values of the
            whitened regressor, relative to the largest (a direction near 0
            is not excited by the motion and is decided by the prior).
        """
        X, Y = self._adapt_data(X, y)
        if tare is not None:
            if not refine:
                raise ValueError(
                    "tare data enter the refinement of the arm; pass refine=True "
                    "(or tare=None)."
                )
            if not isinstance(tare, (tuple, list)) or len(tare) != 2:
                raise ValueError(
                    "tare must be a pair (X_tare, y_tare) of the unloaded arm's "
                    f"rows [q, qd, qdd] and torques; got {type(tare).__name__}."
                )
            tare = self._adapt_data(*tare)
        n = self.n_joints_
        model = copy.deepcopy(self)
        params = model._solve_payload(X, Y)
        estimate, refined, keeps = model, "no", params
        if refine:
            theta, coef, info_marginal = refine_with_load(
                model, X, Y, params, max_iter, tare
            )
            trial = copy.deepcopy(model)
            trial.geometry_, trial.coef_ = theta, coef
            estimate, refined = trial, "estimate"
            params = trial._solve_payload(X, Y)
            if np.all(np.linalg.eigvalsh(pseudo_inertia(coef[: 10 * n]))[:, 0] > 0):
                # the refined arm is a chain of bodies: it is the model
                model, refined, keeps = trial, "model", params
        info_given_arm, sv = given_arm_information(estimate, estimate._rows(X, Y)[0])
        given_arm = summary(params, info_given_arm)
        # with the refinement, the arm's own uncertainty is in the load's
        reported = summary(params, info_marginal) if refine else given_arm
        mass, com, inertia = (v[0] for v in link_bodies(params))
        model.coef_ = model.coef_.copy()
        model.coef_[10 * (n - 1) : 10 * n] += keeps
        model._set_links()
        model.payload_ = {
            "refined": refined,
            "mass": float(mass),
            "com": com,
            "inertia": inertia,
            "params": params,
            **reported,
            "covariance_given_arm": given_arm["covariance"],
            "excitation": sv / sv[0] if sv[0] > 0 else sv,
        }
        return model

    def payload_precision(
        self,
        X: ArrayLike,
        *,
        mass: float = 1.0,
        com: ArrayLike = (0.0, 0.0, 0.0),
        inertia: ArrayLike | None = None,
        tare: ArrayLike | None = None,
    ) -> dict:
        """How well a planned motion would determine a load, before it is run.

        The covariance that :meth:`fit_payload` would report for a load of
        about ``mass`` at ``com`` moved along the rows ``X`` (and a tare, the
        arm without the load, along ``tare``): the inverse Gauss-Newton
        information of the load with this model's own uncertainty
        marginalised (the fit's Laplace approximation), at this model. At
        the true arm it is the Cramer-Rao bound of any unbiased estimate
        that learns the arm from the same data. Plan the load's
        identification with it: which motion, how long, with or without a
        tare. Measured with one 7-joint Panda learned at 5 % noise from
        2000 samples: on 10 s of a sum of sines of up to 0.6 rad at the
        wrist, a 1 kg load's mass is determined to 1.75 % with a tare
        (2.76 % without), against 0.40 % were the arm exact; moving the
        last two joints over about their ranges (1.9 and 2.9 rad) brings it
        to 0.93 %. The last link's length (the common normal of the last
        two axes), which the bare arm's light wrist determines poorly, is
        confounded with the load's mass unless the wrist turns the load
        widely.

        Parameters
        ----------
        X : array-like of shape (n_samples, 3 * n_joints)
            Rows ``[q, qd, qdd]`` of the planned loaded motion.
        mass : float, default=1.0
            The load's expected mass (kg).
        com : array-like of shape (3,), default=(0, 0, 0)
            Its expected centre of mass in the last link's frame (m).
        inertia : array-like of shape (3, 3) or None, default=None
            Its expected inertia about the centre of mass (kg m^2); None: 0.
        tare : array-like of shape (n_tare, 3 * n_joints) or None
            Rows of a planned motion without the load (as ``fit_payload``'s
            ``tare``).

        Returns
        -------
        precision : dict
            ``covariance`` (10, 10) of the load's parameters (mass, first
            moment, inertia about the frame's origin), ``mass_std`` (kg) and
            ``com_std`` (3,) (m) from it (infinite where the motion does not
            determine them); ``covariance_given_arm``, ``mass_std_given_arm``
            and ``com_std_given_arm``: the same were the arm exact (the
            classical method's precision).
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        if tare is not None:
            tare = validate_data(self, tare, reset=False, dtype=np.float64)
        if not (np.isfinite(mass) and mass > 0):
            raise ValueError(f"mass must be a positive number of kg; got {mass!r}.")
        inertia = np.zeros((3, 3)) if inertia is None else inertia
        try:
            params = body_parameters(mass, com, inertia)[0]
        except ValueError as exc:
            raise ValueError(
                "com must have 3 entries (m) and inertia 3x3 entries (kg m^2)."
            ) from exc
        marginal, given, _ = load_information(self, X, params, tare)
        out = summary(params, marginal)
        out.update({f"{k}_given_arm": v for k, v in summary(params, given).items()})
        return out

    def _solve_payload(self, X, Y):
        """The load's ten parameters at this model, a rigid body."""
        n = self.n_joints_
        q, qd, qdd = self._split(X)
        residual = Y - self._torques(q, qd, qdd, self._extra(qd, qdd))
        A, b = self._rows(X, residual)
        empty = np.zeros((0, 10))
        params, _ = physical_solve(
            A[:, 10 * (n - 1) : 10 * n],
            b,
            1,
            empty,
            empty,
            rcond=self.rcond,
            noise_prior=True,
        )
        return params
