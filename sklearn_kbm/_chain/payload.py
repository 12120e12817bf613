"""A load on the last link, with the arm learned: its refinement and its
information.

The loaded torques are ``A(theta; q, qd, qdd) (x + E p)``: the arm's
geometry ``theta`` and linear parameters ``x`` as learned, the load's ten
parameters ``p`` added to the last link's (``E`` puts them there). The arm
is known only as well as its fit determined it: the fit's Laplace
approximation, ``(theta, x) ~ N(fit, R R^T)`` with ``R`` the covariance root
of :meth:`~sklearn_kbm._chain.fit.ChainProblem.laplace_root`, is the arm's
prior here. Writing the arm as ``fit + V c`` along the root's directions
``V`` (unit columns; ``info`` their prior precision roots), the loaded rows
(and the rows of a *tare*, the arm without the load on the same motion)
give the Gauss-Newton information of ``(c, p)``; the Schur complement of
its arm block is the load's information with the arm's uncertainty
marginalised out. At the true arm this is the Cramer-Rao bound of any
unbiased estimate of the load that learns the arm from the same data.

:func:`refine_with_load` maximises that posterior (Levenberg-Marquardt);
:func:`load_information` gives the marginal information at a point, whose
inverse ``fit_payload`` reports after the refinement and
``payload_precision`` before any loaded data exist (at a nominal load: a
plan); :func:`summary` turns it into standard deviations, infinite where a
quantity is not determined (the mass of a load on a 3-joint Panda, whose
last frame's origin lies on all three axes).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "arm_prior",
    "given_arm_information",
    "load_information",
    "refine_with_load",
    "row_noise",
    "summary",
]


def arm_prior(model):
    """``(V, info, sq)``: the arm's prior directions in ``(geometry, coef)``
    (unit columns), their prior precision roots ``s_i / sqrt(s2)``, and
    :func:`row_noise`."""
    R = model._cov_root  # covariance root of (geometry, coef): v_i sqrt(s2) / s_i
    norms = np.sqrt((R**2).sum(axis=0))
    return R / norms, 1.0 / norms, row_noise(model)


def row_noise(model):
    """The noise std of each joint's weighted rows (n_joints,)."""
    sq = model.noise_std_ * model.output_weights_
    top = sq.max()
    return np.where(sq > 0, sq, top if top > 0 else 1.0)


def _rows(sq, m):
    """The noise std of ``m`` weighted rows (a column)."""
    return np.tile(sq, m // sq.size)[:, None]


def _jacobians(problems, carries, theta, loaded, arm, designs, V, sq, n):
    """The data residuals' derivatives in the arm's directions ``c`` and in
    the load ``p``: a data set's rows stacked below the previous one's."""
    last = slice(10 * (n - 1), 10 * n)
    Jc, Jp = [], []
    for pr, A, carry in zip(problems, designs, carries):
        x = loaded if carry else arm
        T = pr.torque_jacobian(theta, x[: 10 * n])
        s = _rows(sq, len(A))
        Jc.append(-np.hstack([T, A]) @ V / s)
        Jp.append(-A[:, last] / s if carry else np.zeros((len(A), 10)))
    return np.vstack(Jc), np.vstack(Jp)


def _marginal(Jc, Jp, info):
    """The load's information with the arm marginalised: the Schur
    complement of the arm's block of the Gauss-Newton matrix (its inverse is
    the ``p`` block of the inverse; the arm's directions may be determined
    1e15 times better than the load: a noise-free fit)."""
    Hcc = Jc.T @ Jc + np.diag(info**2)
    return Jp.T @ Jp - Jp.T @ Jc @ np.linalg.solve(Hcc, Jc.T @ Jp)


def load_information(model, X, params, X_tare=None):
    """``(marginal, given_arm, sv)``: the load's information ``(10, 10)`` at
    the learned arm with the load ``params``, on loaded rows ``X`` and
    unloaded rows ``X_tare`` (the arm's uncertainty marginalised), the
    information were the arm exact, and the whitened load columns' singular
    values."""
    n = model.n_joints_
    V, info, sq = arm_prior(model)
    sets = [(X, True)] + ([] if X_tare is None else [(X_tare, False)])
    problems = [model._problem(x, np.zeros((len(x), n))) for x, _ in sets]
    carries = [c for _, c in sets]
    theta, arm = model.geometry_, model.coef_
    loaded = arm.copy()
    loaded[10 * (n - 1) : 10 * n] += params
    designs = [pr.design(theta) for pr in problems]
    Jc, Jp = _jacobians(problems, carries, theta, loaded, arm, designs, V, sq, n)
    return (_marginal(Jc, Jp, info), *given_arm_information(model, designs[0]))


def given_arm_information(model, design):
    """``(information, sv)``: the load's information were the arm exact, from
    the weighted design of the loaded rows (their std ``noise_std_ *
    output_weights_`` per joint), and its whitened columns' singular
    values."""
    n = model.n_joints_
    A = design[:, 10 * (n - 1) : 10 * n]
    Aw = A / _rows(row_noise(model), len(A))
    return Aw.T @ Aw, np.linalg.svd(Aw, compute_uv=False)


def summary(params, information):
    """``covariance`` (10, 10), ``mass_std`` and ``com_std`` (3,) of a load
    from its information: the covariance on the directions the information
    determines (a pseudo-inverse), a std infinite where its quantity is not
    among them (the centre of mass ``h / m`` by the delta method)."""
    w, U = np.linalg.eigh((information + information.T) / 2)
    keep = w > 1e-12 * w.max() if w.max() > 0 else np.zeros(w.size, bool)
    Uk, wk = U[:, keep], w[keep]
    J = np.zeros((4, 10))
    J[0, 0] = 1.0
    J[1:, 0] = -params[1:4] / params[0] ** 2
    J[1:, 1:4] = np.eye(3) / params[0]
    C = J @ Uk
    outside = np.linalg.norm(J - C @ Uk.T, axis=1) > 1e-6 * np.linalg.norm(J, axis=1)
    std = np.where(outside, np.inf, np.sqrt((C**2 / wk).sum(axis=1)))
    return {
        "covariance": (Uk / wk) @ Uk.T,
        "mass_std": float(std[0]),
        "com_std": std[1:],
    }


def refine_with_load(model, X, Y, params, max_iter, tare=None):
    """Gauss-Newton on the arm (geometry and linear parameters, along the
    directions its fit determined, with the fit's Laplace approximation as
    the prior) and an unconstrained load, on loaded data and the unloaded
    ``tare`` data if given.

    Returns
    -------
    theta, coef : ndarrays
        The arm's refined geometry and linear parameters.
    information : ndarray of shape (10, 10)
        The load's information at the end point, the arm marginalised.
    """
    n = model.n_joints_
    V, info, sq = arm_prior(model)
    ng = model.geometry_.size
    problems = [model._problem(X, Y)]
    if tare is not None:
        problems.append(model._problem(*tare))
    carries = [True, False][: len(problems)]
    start = np.r_[model.geometry_, model.coef_]
    last = slice(10 * (n - 1), 10 * n)

    def evaluate(c, p):
        """Residuals (loaded rows, tare rows, prior) and the point."""
        phi = start + V @ c
        theta, arm = phi[:ng], phi[ng:]
        loaded = arm.copy()
        loaded[last] += p
        As = [pr.design(theta) for pr in problems]
        r = [
            (pr.b - A @ (loaded if carry else arm)) / _rows(sq, len(A))[:, 0]
            for pr, A, carry in zip(problems, As, carries)
        ]
        return np.concatenate(r + [info * c]), (theta, loaded, arm, As)

    def jacobians(point):
        return _jacobians(problems, carries, *point, V, sq, n)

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
    phi = start + V @ c
    return phi[:ng], phi[ng:], _marginal(*jacobians(point), info)
