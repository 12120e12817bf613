"""Seven-joint arms in ``kbm-bench``: the comparison table, at the sizes a
7-joint model can be fitted at on one machine.

The paper's suite fits every method at every size of every figure; at 7 joints
only the Lagrangian structure's two-stage Bayesian fit runs (the paper
structure has 549,000 parameters per joint, the Lagrangian ridge 134,022
normal equations), and each of its fits takes minutes. This table fits the
methods that can run, once per size: KBM (Lagrangian, Bayesian), one ARD GPR
per joint (capped: cubic in the samples) and the rigid-body oracle.

Data as in the 4-joint suite, around the centre of each joint's range:
training on +-45 deg per joint, tests on +-45 deg (interpolation) and on
+-90 deg (extrapolation), noise-free test torques scored, noisy ones for the
coverage of the 95 % intervals.
"""

from __future__ import annotations

import time

import numpy as np

from ._methods import evaluate, make_method

__all__ = [
    "SEVEN_DEFAULT",
    "SEVEN_METHODS",
    "seven_regions",
    "run_seven",
    "seven_table",
]

#: The methods of the 7-joint table.
SEVEN_METHODS = (
    "kbm-lagrangian-bayesian",
    "kbm-chain-bayesian",
    "kbm-factored",
    "gpr",
    "rigid-body",
)

#: What the 7-joint table runs unless ``--methods`` names others.
SEVEN_DEFAULT = ("kbm-lagrangian-bayesian", "kbm-factored", "gpr", "rigid-body")


def seven_regions(robot):
    """``(train, test)`` angle ranges: +-45 deg around the centre of every
    joint's range, and the region of twice that half-width.

    Parameters
    ----------
    robot : Robot
        The arm (its joint limits ``lower``, ``upper``).

    Returns
    -------
    train, test : ndarray of shape (n_joints, 2)
        The angle ranges (radians).
    """
    from sklearn_kbm.datasets import paper_regions

    n = robot.n_joints
    center = 0.5 * (robot.lower + robot.upper)
    return paper_regions(n, center=center, volume_factor=2.0**n)


def run_seven(
    robot,
    *,
    sizes=(1000, 2000),
    methods=SEVEN_METHODS,
    noise=0.05,
    caps=None,
    n_test=1000,
    seed=0,
    log=print,
):
    """Fit every method at every size on ``robot``; score both regions.

    Parameters
    ----------
    robot : Robot
        A 7-joint arm (any joint count works; the table is meant for 7).
    sizes : tuple of int, default=(1000, 2000)
        Training samples.
    methods : tuple of str, default=SEVEN_METHODS
    noise : float, default=0.05
        Relative noise of the training torques (the paper's model).
    caps : dict or None, default=None
        Most training samples per method (GPR: 1000 by default); a capped
        method is fitted at its cap and its row says so.
    n_test : int, default=1000
        Test samples per region.
    seed : int, default=0
    log : callable, default=print
        Progress lines.

    Returns
    -------
    rows : list of dict
        One per method and size: ``robot``, ``method``, ``n_requested``,
        ``n_train``, ``capped``, ``fit_seconds`` and the scores of
        ``"interpolation"`` and ``"extrapolation"`` (see ``evaluate``).
    """
    from sklearn_kbm.datasets import make_inverse_dynamics
    from sklearn_kbm.datasets._samplers import add_paper_noise

    caps = {"gpr": 1000} if caps is None else caps
    train, test = seven_regions(robot)
    tests = {}
    for k, (region, r) in enumerate(
        (("interpolation", train), ("extrapolation", test))
    ):
        Xt, yt = make_inverse_dynamics(
            robot, n_test, q_range=r, random_state=seed + 7 + k
        )
        rng = np.random.default_rng(seed + 11 + k)
        tests[region] = (Xt, yt, add_paper_noise(yt, noise, rng) if noise else None)
    rows = []
    for n in sizes:
        X, y0 = make_inverse_dynamics(robot, n, q_range=train, random_state=seed + n)
        sigma = noise * (y0.max(0) - y0.min(0)) if noise else None
        rng = np.random.default_rng(seed + n + 1)
        y = add_paper_noise(y0, noise, rng) if noise else y0
        for method in methods:
            m = min(n, caps.get(method, n))
            log(f"{robot.name}: {method}, {m} samples{' (capped)' if m < n else ''}")
            model = make_method(method, robot, noise=noise, random_state=seed)
            t0 = time.perf_counter()
            fit_s, scores = evaluate(
                method,
                model,
                X[:m],
                y[:m],
                {key: t if t[2] is not None else t[:2] for key, t in tests.items()},
                sigma=sigma,
            )
            rows.append(
                dict(
                    robot=robot.name,
                    method=method,
                    n_requested=int(n),
                    n_train=int(m),
                    capped=m < n,
                    noise=float(noise),
                    fit_seconds=fit_s,
                    total_seconds=time.perf_counter() - t0,
                    **scores,
                )
            )
    return rows


def seven_table(rows) -> str:
    """The 7-joint rows as a text table: nMSE in both regions, the worst
    joint's RMSE over the noise (extrapolation), the lowest coverage of the
    95 % intervals (interpolation), fit time."""
    head = (
        f"{'robot':<8} {'method':<26} {'n':>6} {'nMSE interp':>12} "
        f"{'nMSE extrap':>12} {'worst RMSE/sigma':>17} {'min cov.':>9} {'fit s':>8}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        i, e = r["interpolation"], r["extrapolation"]
        worst = max(e["rmse_over_sigma"]) if "rmse_over_sigma" in e else float("nan")
        cov = min(i["coverage95"]) if "coverage95" in i else None
        n = f"{r['n_train']}{'*' if r['capped'] else ''}"
        lines.append(
            f"{r['robot']:<8} {r['method']:<26} {n:>6} {i['nmse']:>12.3g} "
            f"{e['nmse']:>12.3g} {worst:>17.3g} "
            f"{'-' if cov is None else f'{cov:.2f}':>9} {r['fit_seconds']:>8.1f}"
        )
    if any(r["capped"] for r in rows):
        lines.append(
            "* capped: fitted on that many of the samples (GPR is cubic in them)"
        )
    return "\n".join(lines)
