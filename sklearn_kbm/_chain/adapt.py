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
from sklearn.utils.validation import check_is_fitted, validate_data

from .adaptive import ChainRLSEvaluator
from .physical import link_bodies, physical_solve, pseudo_inertia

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
            (3,) from ``covariance``, and ``excitation`` (10,): the singular values of the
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
            theta, coef, cov_marginal = _refine_with_load(
                model, X, Y, params, max_iter, tare
            )
            trial = copy.deepcopy(model)
            trial.geometry_, trial.coef_ = theta, coef
            estimate, refined = trial, "estimate"
            params = trial._solve_payload(X, Y)
            if np.all(np.linalg.eigvalsh(pseudo_inertia(coef[: 10 * n]))[:, 0] > 0):
                # the refined arm is a chain of bodies: it is the model
                model, refined, keeps = trial, "model", params
        A, _ = estimate._rows(X, Y)
        A = A[:, 10 * (n - 1) : 10 * n]
        # covariance under the model's noise: weighted rows have the std
        # noise_std_ * output_weights_ per joint
        s = np.tile(self.noise_std_ * self.output_weights_, len(X))
        s = np.where(s > 0, s, 1.0)
        Aw = A / s[:, None]
        _, sv, Vt = np.linalg.svd(Aw, full_matrices=False)
        keep = sv > 1e-12 * sv[0] if sv[0] > 0 else np.zeros(sv.size, bool)
        cov_given_arm = (Vt[keep].T / sv[keep] ** 2) @ Vt[keep]
        # with the refinement, the arm's own uncertainty is in the load's
        cov = cov_marginal if refine else cov_given_arm
        mass, com, inertia = (v[0] for v in link_bodies(params))
        # the centre of mass h / m by the delta method
        J = np.zeros((3, 10))
        J[:, 0] = -params[1:4] / params[0] ** 2
        J[:, 1:4] = np.eye(3) / params[0]
        model.coef_ = model.coef_.copy()
        model.coef_[10 * (n - 1) : 10 * n] += keeps
        model._set_links()
        model.payload_ = {
            "refined": refined,
            "mass": float(mass),
            "com": com,
            "inertia": inertia,
            "params": params,
            "covariance": cov,
            "covariance_given_arm": cov_given_arm,
            "mass_std": float(np.sqrt(cov[0, 0])),
            "com_std": np.sqrt(np.clip(np.diag(J @ cov @ J.T), 0.0, None)),
            "excitation": sv / sv[0] if sv[0] > 0 else sv,
        }
        return model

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


def _refine_with_load(model, X, Y, params, max_iter, tare=None):
    """Gauss-Newton on the arm (geometry and linear parameters, along the
    directions its fit determined, with the fit's Laplace approximation as
    the prior) and an unconstrained load, on loaded data and the unloaded
    ``tare`` data if given: the arm's refined ``(geometry, coef)``."""
    n = model.n_joints_
    R = model._cov_root  # covariance root of (geometry, coef): v_i sqrt(s2) / s_i
    norms = np.sqrt((R**2).sum(axis=0))
    V = R / norms
    info = 1.0 / norms  # the prior's weight per direction: s_i / sqrt(s2)
    ng = model.geometry_.size
    # the fit's common noise scale of the weighted rows
    sq = np.sqrt(np.mean((model.noise_std_ * model.output_weights_) ** 2))
    problems = [model._problem(X, Y)]
    if tare is not None:
        problems.append(model._problem(*tare))
    start = np.r_[model.geometry_, model.coef_]
    last = slice(10 * (n - 1), 10 * n)

    def evaluate(c, p):
        """Residuals (loaded rows, tare rows, prior) and the point's
        geometry, arm and arm-with-load parameters, and designs."""
        phi = start + V @ c
        theta, arm = phi[:ng], phi[ng:]
        loaded = arm.copy()
        loaded[last] += p
        As = [pr.design(theta) for pr in problems]
        r = [(pr.b - A @ x) / sq for pr, A, x in zip(problems, As, (loaded, arm))]
        return np.concatenate(r + [info * c]), (theta, loaded, arm, As)

    def jacobians(point):
        """The data residuals' derivatives in the arm's directions and the
        load, the tare's rows below the loaded ones."""
        theta, loaded, arm, As = point
        Jc, Jp = [], []
        for pr, A, x, carries in zip(problems, As, (loaded, arm), (True, False)):
            T = pr.torque_jacobian(theta, x[: 10 * n])
            Jc.append(-np.hstack([T, A]) @ V / sq)
            Jp.append(-A[:, last] / sq if carries else np.zeros((len(A), 10)))
        return np.vstack(Jc), np.vstack(Jp)

    c, p = np.zeros(V.shape[1]), params.copy()
    r, point = evaluate(c, p)
    f, mu = float(r @ r), None
    for _ in range(max_iter):
        Jc, Jp = jacobians(point)
        J = np.vstack(
            [np.hstack([Jc, Jp]), np.hstack([np.diag(info), np.zeros((c.size, 10))])]
        )
        g, H = J.T @ r, J.T @ J
        D = np.diag(np.maximum(np.diag(H), 1e-300))
        mu = 1e-6 * float(np.diag(H).max()) if mu is None else mu
        for _ in range(12):
            step = np.linalg.solve(H + mu * D, -g)
            rn, pn = evaluate(c + step[: c.size], p + step[c.size :])
            fn = float(rn @ rn)
            if fn < f:
                break
            mu *= 4
        if fn >= f:
            break
        gain = (f - fn) / f
        c, p = c + step[: c.size], p + step[c.size :]
        r, point, f = rn, pn, fn
        mu /= 3
        if gain < 1e-7:
            break
    # the load's covariance with the arm's uncertainty marginalised: the
    # (c, p) block of the inverse Gauss-Newton Hessian at the end point
    Jc, Jp = jacobians(point)
    # the Schur complement of the arm's block: the arm's directions may be
    # determined 1e15 times better than the load (a noise-free fit)
    Hcc = Jc.T @ Jc + np.diag(info**2)
    schur = Jp.T @ Jp - Jp.T @ Jc @ np.linalg.solve(Hcc, Jc.T @ Jp)
    cov = np.linalg.pinv(schur, rcond=1e-12, hermitian=True)
    phi = start + V @ c
    return phi[:ng], phi[ng:], cov
