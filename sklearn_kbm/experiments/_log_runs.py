"""``kbm-bench --log``: the comparison on a measured log, given by its path.

The log (read by :func:`~sklearn_kbm.datasets.read_joint_log`, filtered by
:func:`~sklearn_kbm.datasets.inverse_dynamics_from_log`) is split so that no
test row has a neighbour in training: one trajectory by time (the first 70 %
trains), several by trajectory (the last ones, in order of first appearance,
that hold 30 % of the rows, test; each is also scored alone). Every method
trains on the same random training rows at each size (GPR per joint capped
where its fit time demands, the cap marked) and is scored by the nMSE per
joint, the worst joint and the coverage of its 95 % intervals.
"""

from __future__ import annotations

import inspect
import time
import warnings

import numpy as np

from .._semiparametric import last_groups
from ._registry import REGISTRY, Setting, build_method, method_names

__all__ = [
    "DEFAULT_LOG_METHODS",
    "LOG_METHODS",
    "NEEDS_KINEMATICS",
    "log_method",
    "log_table",
    "run_log",
    "split_log",
]

#: Every method ``kbm-bench --log`` knows: rigid-body identification with
#: friction, KBM's Lagrangian Bayesian model (``kbm``; ``kbm-noise`` with a
#: noise level per joint), the semi-parametric model of the identification
#: and KBM (``semi``; ``semi-noise``; ``semi-gate``, gated on held-out
#: trajectories), GPR per joint and LWPR; ``kbm-factored`` the chain kept
#: as a product of joint factors (:class:`~sklearn_kbm.KBMChainDynamics`,
#: with friction: rigid-body identification that learns the kinematics too)
#: and ``factored-semi-gate`` that model plus a gated KBM model of its
#: residual (no URDF needed).
LOG_METHODS = ("rigid-body",) + tuple(
    m for m in method_names("log") if m != "rigid-body"
)

#: The methods that need the arm's kinematics (``--urdf``).
NEEDS_KINEMATICS = tuple(m for m in LOG_METHODS if REGISTRY[m].needs_kinematics)

#: What runs unless ``--methods`` says otherwise (without ``--urdf``, the
#: ones that do not need the kinematics).
DEFAULT_LOG_METHODS = (
    "rigid-body",
    "kbm-factored",
    "kbm-noise",
    "semi-gate",
    "gpr",
    "lwpr",
)


def log_kbm_params(
    *,
    transmission=None,
    coulomb_velocity: float = 0.0,
    stribeck_velocity: float | None = None,
    serial_chain: bool = False,
) -> dict:
    """The friction (and layout) parameters of a log's KBM models, as
    ``kbm_params``.

    Parameters
    ----------
    transmission : array-like of shape (n_joints, n_joints) or None, default=None
        ``R`` with ``q_motor = R q``: the friction at the motors.
    coulomb_velocity : float, default=0.0
        Smooth Coulomb switches ``tanh(qd / v_c)``; 0 keeps the sign.
    stribeck_velocity : float or None, default=None
        The Stribeck levels' velocity scale; None: no Stribeck term.
    serial_chain : bool, default=False
        Keep only the columns of a serial chain's inertia matrix.

    Returns
    -------
    kbm_params : dict
        Only the parameters that differ from ``KBMInverseDynamics``'s
        defaults, for ``log_method`` and ``run_log``.

    Examples
    --------
    >>> from sklearn_kbm.experiments import log_kbm_params
    >>> log_kbm_params(coulomb_velocity=0.03)
    {'coulomb_velocity': 0.03}
    """
    params = {}
    if transmission is not None:
        params["transmission"] = transmission
    if coulomb_velocity:
        params["coulomb_velocity"] = coulomb_velocity
    if stribeck_velocity:
        params["stribeck_velocity"] = stribeck_velocity
    if serial_chain:
        params["serial_chain_columns"] = True
    return params


def log_method(
    name: str,
    n_joints: int,
    *,
    physics=None,
    kbm_params=None,
    random_state: int = 0,
):
    """An unfitted estimator for ``name`` on a log of ``n_joints`` joints.

    Parameters
    ----------
    name : str
        One of ``LOG_METHODS``.
    n_joints : int
        Joints of the log.
    physics : estimator or None, default=None
        The rigid-body identification (e.g. ``RigidBodyRegressor(robot=robot,
        friction=True)``); needed by the methods of ``NEEDS_KINEMATICS``.
    kbm_params : dict or None, default=None
        More parameters of every KBM model, the semi-parametric residual
        included: e.g. ``transmission=R`` (friction at the motors) or
        ``coulomb_velocity=0.03`` (smooth Coulomb switches).
    random_state : int, default=0
        Seed of GPR's optimiser restart and LWPR's shuffling.

    Returns
    -------
    estimator : estimator
        The unfitted regressor.
    """
    setting = Setting(
        n_joints=n_joints,
        noise=0.05,
        friction=True,
        physics=physics,
        kbm_params=dict(kbm_params or {}),
        random_state=random_state,
    )
    return build_method(name, setting, where="log")


def split_log(X, y, groups, *, test_fraction: float = 0.3, names=None) -> dict:
    """Training and test rows of a log, never neighbours across the split.

    Parameters
    ----------
    X, y, groups : ndarray
        Rows ``[q, qd, qdd]``, torques and trajectory labels (the output of
        :func:`~sklearn_kbm.datasets.inverse_dynamics_from_log`).
    test_fraction : float, default=0.3
        Share of the rows that test: the last ones in time (one trajectory) or
        the last trajectories that hold it (several; at least one trains).
    names : dict or None, default=None
        Trajectory label -> name, for the tests of single trajectories.

    Returns
    -------
    data : dict
        ``"train"``: ``(X, y)``; ``"train_groups"`` (``None`` for one
        trajectory, split by time); ``"tests"``: name ->
        ``(X, y)`` (``"last 30 %"``, or ``"all test trajectories"`` and each
        one alone).
    """
    if np.unique(groups).size == 1:
        cut = int(round((1 - test_fraction) * X.shape[0]))
        return {
            "train": (X[:cut], y[:cut]),
            "train_groups": None,
            "tests": {f"last {100 * test_fraction:.0f} %": (X[cut:], y[cut:])},
        }
    held, _ = last_groups(groups, test_fraction, keep=1)
    test = np.isin(groups, held)
    tests = {"all test trajectories": (X[test], y[test])}
    for label in held:
        sel = groups == label
        tests[str((names or {}).get(label, label))] = (X[sel], y[sel])
    return {
        "train": (X[~test], y[~test]),
        "train_groups": groups[~test],
        "tests": tests,
    }


def _has_std(model) -> bool:
    if hasattr(model, "residual_") and getattr(model, "interval_scale_", 1) is None:
        return False
    return "return_std" in inspect.signature(model.predict).parameters


def _score(model, Xt, yt):
    if _has_std(model):
        p, s = model.predict(Xt, return_std=True)
        cov = np.mean(np.abs(yt - p) <= 1.959964 * s, axis=0).round(3).tolist()
    else:
        p, cov = model.predict(Xt), None
    per = np.mean((p - yt) ** 2, 0) / np.var(yt, 0)
    return dict(
        nmse=float(per.mean()),
        nmse_per_joint=per.tolist(),
        worst_joint=int(np.argmax(per)),
        coverage_per_joint=cov,
        n_test=int(yt.shape[0]),
    )


def run_log(
    data,
    methods,
    *,
    sizes=(2000,),
    caps=None,
    physics=None,
    kbm_params=None,
    seed: int = 0,
    save=None,
    log=print,
) -> list:
    """Fit and score every method at every size on a split log.

    Parameters
    ----------
    data : dict
        From :func:`split_log`.
    methods : sequence of str
        Names of ``LOG_METHODS``.
    sizes : sequence of int, default=(2000,)
        Training samples, drawn at random from the training rows (the same
        draw for every method; fewer where the training part is smaller).
    caps : dict or None, default=None
        Method -> largest training set (the row says ``capped``).
    physics : estimator or None, default=None
        The rigid-body identification (see :func:`log_method`).
    kbm_params : dict or None, default=None
        More parameters of the KBM models (see :func:`log_method`).
    seed : int, default=0
        Seed of the draw and of the methods.
    save : callable or None, default=None
        Called with each row when it is done (a long run that is stopped keeps
        what it measured).
    log : callable, default=print
        Progress lines.

    Returns
    -------
    rows : list of dict
        Per method and size: ``method``, ``n_train``, ``capped``, ``fit_s``,
        ``predict_one_s`` (median time of a one-sample ``predict``),
        the semi-parametric gate (``gate``, ``interval_scale``,
        ``validation_mse``) or KBM's ``noise_std`` where they exist, and per
        test set its scores (``nmse``, ``nmse_per_joint``, ``worst_joint``,
        ``coverage_per_joint``, ``n_test``).
    """
    Xtr, ytr = data["train"]
    groups = data.get("train_groups")
    n_rows = Xtr.shape[0]
    caps = caps or {}
    rows = []
    for size in sizes:
        # in time order (the gate's split); a capped method gets a random
        # subset of the same rows
        full = np.sort(
            np.random.default_rng(seed).choice(n_rows, min(size, n_rows), replace=False)
        )
        for name in methods:
            m = min(full.size, caps.get(name, full.size))
            pick = full
            if m < full.size:
                sub = np.random.default_rng(seed + 1).choice(full, m, replace=False)
                pick = np.sort(sub)
            model = log_method(
                name,
                ytr.shape[1],
                physics=physics,
                kbm_params=kbm_params,
                random_state=seed,
            )
            kw = {}
            if name in ("semi-gate", "factored-semi-gate") and groups is not None:
                kw["groups"] = groups[pick]  # held out: whole trajectories
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model.fit(Xtr[pick], ytr[pick], **kw)
            row = dict(
                method=name,
                n_requested=int(size),
                n_train=int(m),
                capped=bool(m < full.size),
                fit_s=round(time.perf_counter() - t0, 2),
            )
            kbm = getattr(model, "residual_", model)
            if hasattr(kbm, "n_params_"):
                row["n_params"] = int(kbm.n_params_)
            if hasattr(kbm, "noise_std_"):
                row["noise_std"] = np.asarray(kbm.noise_std_).round(5).tolist()
            if getattr(model, "validation_mse_", None) is not None:
                row["gate"] = model.gate_.round(4).tolist()
                row["validation_mse"] = {
                    k: v.round(6).tolist() for k, v in model.validation_mse_.items()
                }
                if model.interval_scale_ is not None:
                    row["interval_scale"] = model.interval_scale_.round(4).tolist()
            row["predict_one_s"] = _predict_one_s(
                model, next(iter(data["tests"].values()))[0]
            )
            row["tests"] = {
                key: _score(model, Xt, yt) for key, (Xt, yt) in data["tests"].items()
            }
            rows.append(row)
            if save is not None:
                save(row)
            log(_line(row))
    return rows


def _predict_one_s(model, X, repeats=20):
    """Median wall time of a one-sample ``predict`` after a warm-up call (a
    JIT-compiled model compiles on its first)."""
    model.predict(X[:1])
    times = []
    for k in range(min(repeats, len(X))):
        t0 = time.perf_counter()
        model.predict(X[k : k + 1])
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _line(row):
    cap = "*" if row["capped"] else " "
    parts = [f"{row['method']:<11}{row['n_train']:>6}{cap}{row['fit_s']:>9.1f}"]
    for r in row["tests"].values():
        cov = r["coverage_per_joint"]
        cov = f"{min(cov):.2f}-{max(cov):.2f}" if cov else "-"
        worst = f"{r['worst_joint']}:{max(r['nmse_per_joint']):.3g}"
        parts.append(f"{r['nmse']:>9.3g} {worst:<10}{cov:>10}")
    return " | ".join(parts)


def log_table(rows) -> str:
    """The rows of :func:`run_log` as a text table, one column block per test set.

    Parameters
    ----------
    rows : list of dict
        From :func:`run_log`.

    Returns
    -------
    table : str
        Method, samples (``*``: capped), fit seconds, then per test set the
        nMSE, the worst joint and its nMSE, and the range of the per-joint
        coverage of the 95 % intervals.
    """
    if not rows:
        return "(no rows)"
    tests = list(rows[0]["tests"])
    head = f"{'method':<11}{'n':>6} {'fit s':>9}" + "".join(
        f" | {t[:30]:<30}" for t in tests
    )
    sub = " " * 26 + "".join(
        f" | {'nMSE':>9} {'worst':<10}{'cov 95':>10}" for _ in tests
    )
    lines = [head, sub, "-" * len(sub)] + [_line(r) for r in rows]
    lines.append("*: capped (fit time); worst: joint and its nMSE; cov 95: per joint.")
    return "\n".join(lines)
