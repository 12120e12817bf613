"""The compared methods, each configured as its authors would use it, and their scores."""

from __future__ import annotations

import time
import warnings
from collections import Counter

import numpy as np

from ._registry import REGISTRY, Setting, build_method, method_names

__all__ = [
    "DEFAULT_METHODS",
    "METHODS",
    "evaluate",
    "has_std",
    "make_method",
    "nmse",
]

#: Every method of the simulated tables (one registry for them and the logs,
#: :mod:`._registry`). ``kbm-<structure>-<estimation>`` are the KBM models
#: (Fourier basis; ``chain``: the Lagrangian structure with
#: ``serial_chain_columns=True``); ``gpr`` is one ARD GPR per joint (the
#: inverse-dynamics literature's set-up), ``gpr-shared`` scikit-learn's
#: multi-output GPR whose joints share one kernel and noise level;
#: ``kbm-factored`` the chain kept as a product of joint factors
#: (:class:`~sklearn_kbm.KBMChainDynamics`).
METHODS = method_names("simulation")

#: What runs unless ``--methods`` says otherwise (the shared GPR is the
#: handicapped variant: available, not run by default; the serial chain's
#: models, ``kbm-chain-*``, the factored chain and ``delan``, Deep Lagrangian
#: Networks on JAX, the ``deep`` extra, are asked for by name).
DEFAULT_METHODS = tuple(
    m
    for m in METHODS
    if m not in ("gpr-shared", "kbm-factored", "delan")
    and not m.startswith("kbm-chain")
)


def has_std(name: str) -> bool:
    """Whether ``name`` predicts a standard deviation (``return_std=True``)."""
    return REGISTRY[name].has_std


def make_method(
    name,
    robot,
    *,
    noise,
    quick=False,
    random_state=0,
    lwpr_init_d=0.1,
    positive_inertia="auto",
):
    """An unfitted estimator for ``name``.

    KBM models use the Fourier basis; the ridge mode chooses ``alpha`` by GCV
    on noisy data (plain least squares when noise-free); the Bayesian and
    sparse modes set themselves from the data. GPR has ARD length scales and
    learned noise, per joint unless ``gpr-shared``, with one optimiser restart
    (none in the quick run); LWPR uses the reference library's defaults except
    ``init_d`` (wide fields suit 3n-D inputs).

    Parameters
    ----------
    name : str
        One of ``METHODS``.
    robot : Robot
        The robot (its number of joints sets GPR's input dimension; the
        rigid-body oracle uses its model).
    noise : float
        Relative noise level of the training torques; the ridge modes fit
        by plain least squares when it is 0.
    quick : bool, default=False
        Cheaper settings: no GPR optimiser restart, 2 LWPR epochs instead
        of 3.
    random_state : int, default=0
        Seed of GPR's optimiser restarts and LWPR's shuffling.
    lwpr_init_d : float, default=0.1
        LWPR's ``init_d``: the initial distance metric of its receptive
        fields, ``init_d * I`` in normalised input units (small values give
        wide fields).
    positive_inertia : {"auto", "enforce", "check", "off"}, default="auto"
        The KBM models' ``positive_inertia``.

    Returns
    -------
    estimator : estimator
        The unfitted scikit-learn regressor.

    Raises
    ------
    ValueError
        If ``name`` is not a known method.
    """
    setting = Setting(
        n_joints=robot.n_joints,
        robot=robot,
        noise=noise,
        quick=quick,
        random_state=random_state,
        lwpr_init_d=lwpr_init_d,
        positive_inertia=positive_inertia,
    )
    return build_method(name, setting, where="simulation")


def nmse(pred, y):
    """Mean over joints of MSE / variance of the test torques."""
    return float(np.mean(np.mean((pred - y) ** 2, axis=0) / np.var(y, axis=0)))


def _scores(pred, std, yt, noisy, sigma):
    mse = np.mean((pred - yt) ** 2, axis=0)
    per_joint = mse / np.var(yt, axis=0)
    worst = int(np.argmax(per_joint))
    out = dict(
        nmse=float(np.mean(per_joint)),
        nmse_per_joint=per_joint.tolist(),
        worst_joint=worst,
        worst_joint_nmse=float(per_joint[worst]),
        rmse_per_joint=np.sqrt(mse).tolist(),
    )
    if sigma is not None:
        out["rmse_over_sigma"] = (np.sqrt(mse) / sigma).tolist()
    if std is not None:
        out["mean_std_per_joint"] = np.mean(std, axis=0).tolist()
        if noisy is not None:
            out["coverage95"] = np.mean(
                np.abs(noisy - pred) <= 1.959964 * std, axis=0
            ).tolist()
    return out


def evaluate(name, model, X, y, tests, *, sigma=None, warning_counts=None):
    """Fit ``model``, then score it on every test set.

    Parameters
    ----------
    name : str
        The method's name (decides whether a standard deviation is asked for).
    model : estimator
    X, y : arrays
        Training data.
    tests : dict
        ``region -> (X_test, y_test)`` or ``(X_test, y_test, y_test_noisy)``;
        the noise-free torques are scored, the noisy ones (where given) give
        the coverage of the 95 % intervals.
    sigma : ndarray of shape (n_joints,) or None
        The training noise's standard deviation per joint (RMSE / sigma).
    warning_counts : Counter or None
        Warnings raised while fitting and predicting are caught and counted
        here by category (they would break up the progress bar).

    Returns
    -------
    fit_seconds : float
    results : dict
        ``region -> scores``.
    """
    counts = Counter() if warning_counts is None else warning_counts
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        model.fit(X, y)
        fit_s = time.perf_counter() - t0
        out = {}
        for key, test in tests.items():
            Xt, yt = test[0], test[1]
            noisy = test[2] if len(test) > 2 else None
            t0 = time.perf_counter()
            if has_std(name):
                pred, std = model.predict(Xt, return_std=True)
            else:
                pred, std = model.predict(Xt), None
            dt = (time.perf_counter() - t0) / len(Xt)
            out[key] = _scores(pred, std, yt, noisy, sigma)
            out[key]["predict_seconds_per_sample"] = dt
    counts.update(type(w.message).__name__ for w in caught)
    return fit_s, out
