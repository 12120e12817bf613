"""The known-support reference: how well a model in KBM's basis does on the
7-joint arms when it is told which coefficients are not zero.

``datasets.lagrangian_parameters`` gives a rigid-body arm's exact Lagrangian
parameters in the Fourier basis (134,022 at 7 joints). Most are zero: the
support is what an arm needs. Two fits on the support columns alone, from the
same noisy samples as ``bench_seven_joints.py`` (5 % noise, training on +-45
deg around the centre of each joint's range, 1000 noise-free test samples on
+-45 and +-90 deg), rows weighted by ``1 / sigma`` of their joint: weighted
least squares, and the package's evidence maximisation with its default
groups (``"block+joints+order"``), i.e. KBM's Bayesian mode told the support.
The rigid-body oracle knows the kinematics too (about 70 parameters).
Reported per robot and sample count: the support's size, the torque error of
the exact parameters (against Pinocchio), each fit's test nMSE and worst
joint, and the variance formula of least squares with well-conditioned
columns, ``mean_j (sigma_j^2 / var_j) p / n_rows``.

``--inertia``: the same question for the learned inertia matrix of 4-joint
arms (issue table of ``bench_positive_inertia.py``: 5 % noise, trained on the
paper's +-45 deg region, 2000 random angles per region): the relative
Frobenius error of ``M`` of KBM's Bayesian fit (all 666 columns) against that
of the Bayesian fit told the support.

Run: ``python benchmarks/bench_support_bound.py --robots panda,xarm7
--sizes 1000,2000,5000 [--inertia]``; results in
``benchmarks/results/support_bound.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

OUT = Path(__file__).parent / "results" / "support_bound.json"


def run(name, sizes, noise=0.05, seed=0):
    from sklearn_kbm.datasets import (
        add_paper_noise,
        lagrangian_parameters,
        load_robot,
        make_inverse_dynamics,
    )
    from sklearn_kbm.estimation import evidence_maximisation
    from sklearn_kbm.experiments import (
        lagrangian_design,
        lagrangian_layout,
        seven_regions,
    )

    robot = load_robot(name)
    n = robot.n_joints
    train, test = seven_regions(robot)
    t0 = time.perf_counter()
    theta = lagrangian_parameters(robot)
    truth_s = time.perf_counter() - t0
    support = np.flatnonzero(np.abs(theta) > 1e-10 * np.abs(theta).max())
    groups = lagrangian_layout(n).columns.groups("block+joints+order")
    tests = []
    for k, r in enumerate((train, test)):
        Xt, yt = make_inverse_dynamics(
            robot, 1000, q_range=r, random_state=seed + 7 + k
        )
        tests.append((Xt, yt, lagrangian_design(Xt, n, support)))
    exact = max(
        float(np.abs(P @ theta[support] - yt.ravel()).max() / np.abs(yt).max())
        for _, yt, P in tests
    )
    rows = []
    for m in sizes:
        X, y0 = make_inverse_dynamics(robot, m, q_range=train, random_state=seed + m)
        y = add_paper_noise(y0, noise, np.random.default_rng(seed + m + 1))
        sigma = noise * (y0.max(0) - y0.min(0))
        t0 = time.perf_counter()
        P = lagrangian_design(X, n, support)
        w = np.tile(1.0 / sigma, m)  # rows weighted by 1 / noise sigma
        A = (P * w[:, None] ** 2).T @ P
        b = (P * w[:, None] ** 2).T @ y.ravel()
        T = y.ravel() * w
        fits = {"least_squares": np.linalg.solve(A, b)}
        fit_s = time.perf_counter() - t0
        res = evidence_maximisation(
            A, b, float(T @ T), T.size, groups[support], max_iter=300, tol=1e-6
        )
        fits["bayesian"] = res.coef
        row = dict(
            robot=name,
            n_train=m,
            noise=noise,
            support=int(support.size),
            n_params=int(theta.size),
            exact_parameters_max_rel_error=exact,
            truth_s=round(truth_s, 1),
            fit_s=round(fit_s, 1),
            uptime=os.popen("uptime").read().strip(),
        )
        for region, (_, yt, Pt) in zip(("interpolation", "extrapolation"), tests):
            formula = float(np.mean(sigma**2 / np.var(yt, 0)) * support.size / (m * n))
            row[region] = {"variance_formula": formula}
            for fit, coef in fits.items():
                pred = (Pt @ coef).reshape(-1, n)
                per = np.mean((pred - yt) ** 2, 0) / np.var(yt, 0)
                row[region][fit] = dict(
                    nmse=float(per.mean()),
                    nmse_per_joint=per.round(6).tolist(),
                    worst_rmse_over_sigma=float(
                        np.max(np.sqrt(np.mean((pred - yt) ** 2, 0)) / sigma)
                    ),
                )
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def inertia_rows(rows="puma560:500,puma560:2000,ur5:500,panda:500,panda:2000"):
    import sys
    import warnings

    sys.path.insert(0, str(Path(__file__).parent))
    from bench_positive_inertia import _data

    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import lagrangian_parameters, load_robot
    from sklearn_kbm.estimation import evidence_maximisation

    out = []
    for spec in rows.split(","):
        name, m = spec.split(":")
        robot = load_robot(name, n_joints=4)
        X, y, train, test = _data(robot, int(m), 0)
        theta = lagrangian_parameters(robot)
        support = np.flatnonzero(np.abs(theta) > 1e-10 * np.abs(theta).max())
        rng = np.random.default_rng(2)
        Qs = {
            "45": rng.uniform(*train.T, (2000, 4)),
            "90": rng.uniform(*test.T, (2000, 4)),
        }
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = KBMInverseDynamics(
                structure="lagrangian", estimation="bayesian", basis="fourier"
            ).fit(X, y)
        st = model._structure
        Phi, T = model._weighted_rows(X, y, basis="fourier")
        t = T[:, 0]
        P = Phi[:, support]
        groups = st.column_layout.groups("block+joints+order")[support]
        res = evidence_maximisation(P.T @ P, P.T @ t, float(t @ t), t.size, groups)
        told = np.zeros(theta.size)
        told[support] = res.coef
        row = dict(robot=name, n_train=int(m), support=int(support.size))
        for k, Q in Qs.items():
            Mt = robot.inertia_matrix(Q)
            for fit, coef in (("kbm", model.coef_), ("support_known", told)):
                M = st.inertia_matrix(Q, coef)
                row[f"{fit}_rel_err_M_{k}"] = round(
                    float(np.linalg.norm(M - Mt) / np.linalg.norm(Mt)), 4
                )
        out.append(row)
        print(json.dumps(row), flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", default="panda,xarm7")
    ap.add_argument("--sizes", default="1000,2000,5000")
    ap.add_argument("--noise", type=float, default=0.05)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--inertia", action="store_true", help="4-joint M errors only")
    args = ap.parse_args(argv)
    if args.inertia:
        path = Path(args.out).with_name("support_bound_inertia.json")
        path.write_text(json.dumps(inertia_rows(), indent=1))
        return
    sizes = [int(s) for s in args.sizes.split(",")]
    rows = []
    for name in args.robots.split(","):
        rows += run(name, sizes, args.noise)
        Path(args.out).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
