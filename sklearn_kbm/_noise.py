"""A noise level per joint for the Lagrangian model (``output_weights="noise"``).

The Lagrangian structure shares its parameters between the torques of all the
joints, so one noise precision ``beta`` covers every design row; the rows of
joint ``j`` are weighted by ``w_j`` (``output_weights_``), so that the model's
noise on joint ``j`` has the standard deviation

    sigma_j = 1 / (w_j sqrt(beta))                  (``noise_std_``)

and the predictive intervals follow it. ``"auto"`` weights are ``1 / span_j``
of the training torques: noise proportional to each torque's range, the
paper's noise model. A measured arm's sensors are not like that (Baxter's
series-elastic wrist: torques of 0.1 N m with noise of the same order).

``"noise"`` starts from the ``"auto"`` weights and moves them to the evidence's
noise of each joint. With the posterior of the current weights, joint ``j``
has the residual ``rss_j`` over its ``m`` training torques and the number of
well-determined parameters its rows carry,

    gamma_j = sum_i beta w_j^2 phi_ij^T Sigma phi_ij

(the part of the posterior variance of its rows that is not noise; they add
up to the ``gamma`` of the evidence), and MacKay's update of a precision per
joint is ``beta_j = (m - gamma_j) / rss_j``. The weights become
``w_j = sqrt(beta_j / beta_ref)`` (the noisiest joint keeps weight 1) and the
model is refitted, until no weight moves by more than ``NOISE_TOL``
(at most ``NOISE_MAX_ROUNDS`` refits). At the fixed point
``beta w_j^2 = beta_j``: the evidence's noise model holds per joint, and the
shared parameters are estimated by weighted (generalised) least squares, each
torque trusted as far as its noise allows.

The weights are those of the evidence's posterior: the refits skip the
positive-inertia step (``final=False``), which the fit runs once on the model
it returns (at 7 joints its check took 274 s, as long as a refit).

``gamma_j`` is summed over at most ``LEVERAGE_SAMPLES`` training samples
(evenly spread) and scaled to all of them: at 7 joints one row's posterior
variance costs ``k^2`` for ``k`` posterior columns.
"""

from __future__ import annotations

import numpy as np
from sklearn.exceptions import ConvergenceWarning

from ._fit import FitStatistics, fit_from_statistics, sample_statistics
from ._warnings import warn_user

__all__ = [
    "LEVERAGE_SAMPLES",
    "NOISE_MAX_RATIO",
    "NOISE_MAX_ROUNDS",
    "NOISE_TOL",
    "ROUNDING",
    "fit_joint_noise",
    "joint_noise_weights",
]

#: Most refits of ``output_weights="noise"`` after the first fit.
NOISE_MAX_ROUNDS = 4

#: The refits stop once no weight changes by more than this fraction.
NOISE_TOL = 0.02

#: Largest ratio of two joints' noise levels relative to their torque ranges
#: (of the weights to the ``"auto"`` ones): residuals further apart than this
#: are at rounding level, as on noise-free torques, not noise.
NOISE_MAX_RATIO = 1e3

#: Residuals below this fraction of every torque's range (RMS) are rounding:
#: the weights of noise-free torques are kept.
ROUNDING = 1e-9

#: Most training samples whose posterior variance gives ``gamma_j``.
LEVERAGE_SAMPLES = 500


def joint_noise_weights(estimator, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """The row weights of the evidence's noise per joint, from a fitted
    Bayesian Lagrangian model and its validated training samples.

    Parameters
    ----------
    estimator : KBMInverseDynamics
        Fitted with ``estimation="bayesian"``, ``structure="lagrangian"``.
    X : ndarray of shape (m, 3 * n_joints)
        The training inputs.
    Y : ndarray of shape (m, n_joints)
        Their torques.

    Returns
    -------
    weights : ndarray of shape (n_joints,)
        ``sqrt(beta_j)`` of each joint, scaled so that the smallest is 1
        (each within ``NOISE_MAX_RATIO`` of the others relative to the
        ``"auto"`` weights).
    """
    m = X.shape[0]
    Y = Y.reshape(m, -1)
    rss = np.sum((Y - estimator.predict(X).reshape(m, -1)) ** 2, axis=0)
    span = np.ptp(Y, axis=0)
    if np.all(rss <= (ROUNDING * span) ** 2 * m):  # noise-free: nothing to weigh
        return estimator.output_weights_.copy()
    idx = np.unique(np.linspace(0, m - 1, min(m, LEVERAGE_SAMPLES)).round().astype(int))
    # predictive variance = parameter variance + 1 / (beta w_j^2)
    beta_w2 = estimator.alpha_ * estimator.output_weights_**2
    var = estimator._predict_std(X[idx]).reshape(idx.size, -1) ** 2
    gamma = np.sum(var * beta_w2 - 1.0, axis=0) * (m / idx.size)
    dof = np.clip(m - gamma, 1.0, m)
    tiny = np.finfo(float).tiny
    beta_j = dof / np.maximum(rss, tiny * dof)
    # relative to the "auto" weights, within NOISE_MAX_RATIO of each other
    span = np.where(span > 0, span, 1.0)
    r = np.sqrt(beta_j) * span
    r = np.clip(r / r.max(), 1.0 / NOISE_MAX_RATIO, 1.0) / span
    return r / r.min()


def fit_joint_noise(estimator, X, Y, plan, warm):
    """Refit a Bayesian Lagrangian model with the weights of its noise per
    joint until they settle (``output_weights="noise"``).

    Parameters
    ----------
    estimator : KBMInverseDynamics
        Fitted once with the starting weights.
    X, Y : ndarray
        Its validated training samples.
    plan : FitPlan
        The fit's plan.
    warm : dict
        What the previous fit left for the next: its precisions, from which
        each refit starts, and on a wide design its candidate columns
        (:func:`~._wide.fit_wide_bayesian`), so that the refits skip the
        screening.

    Returns
    -------
    estimator : KBMInverseDynamics
        Refitted; ``n_noise_rounds_`` says how many refits ran.
    """
    rounds = 0
    while True:
        w = joint_noise_weights(estimator, X, Y)
        moved = float(np.max(np.abs(w / estimator.output_weights_ - 1.0)))
        if moved <= NOISE_TOL:
            break
        if rounds == NOISE_MAX_ROUNDS:
            warn_user(
                f"the noise weights per joint still moved by {moved:.1%} after "
                f"{NOISE_MAX_ROUNDS} refits (output_weights='noise'); the model "
                f"keeps the last weights. Pass its output_weights_ as "
                f"output_weights to refit from them.",
                ConvergenceWarning,
            )
            break
        estimator.output_weights_ = w
        if plan.solver == "dual" and warm:  # the screening is not run again
            Z = estimator._structure.excitation_inputs(X)
            stats = FitStatistics(plan, X.shape[0], Z.min(axis=0), Z.max(axis=0))
        else:
            stats = sample_statistics(plan, X, Y, validate=False)
        fit_from_statistics(stats, data=(X, Y), warm=warm, final=False)
        rounds += 1
    estimator.n_noise_rounds_ = rounds
    return estimator
