"""Positive-definite inertia matrices: the learned M(q) with and without
``positive_inertia="enforce"``, and open-loop rollouts of the learned arm.

Part 1, the table. 5 % noise (the paper's), trained on +-45 deg around 0,
``estimation="bayesian"``, Lagrangian structure, 4 joints. For each robot and
sample count, the unconstrained fit (``positive_inertia="off"``) and the
default one (``"enforce"``), on 2000 random angles per region (+-45, +-90,
the full circle): the fraction where M is not positive definite (smallest
eigenvalue <= 0), the relative Frobenius error of M against Pinocchio's, the
torque nMSE on 2000 noise-free test samples (+-45 and +-90 deg), the fit
times. For the enforced model also the smallest eigenvalue on 10^5 random
angles of the torus and at Nelder-Mead minimisers from the lowest ten, and
the branch-and-bound proof (``certify_inertia``) with its time.

Part 2, rollouts (``--rollout``). A computed-torque controller on the true
PUMA 560 (4 joints, Pinocchio) tracks sum-of-sines references within +-45 deg
at 1 kHz for 2 s and logs its torques; the learned model (5 % noise, 2000
samples, enforced), the same Bayesian fit told which of its parameters are
not zero (``datasets.lagrangian_parameters``: the best of this basis without
the kinematics) and the rigid-body identification of the same samples
(``RigidBodyRegressor``, the oracle) are then rolled out open loop under
those torques (RK4, zero-order hold, 1 ms). Reported: the joint-angle RMS
error over joints at 0.5 s and 2 s, the mean over ``--trajectories``
trajectories (default 20), every trajectory's errors, and the ratio of the
means to the oracle's with a 90 % bootstrap interval over trajectories.

Part 3 (``--auto``): the default ``positive_inertia="auto"`` on the same
rows: whether it kept the projection (the posterior's 99 % credible region)
and at what squared posterior distance.

Run: ``python benchmarks/bench_positive_inertia.py [--rows puma560:500,...]
[--skip-table] [--auto] [--rollout]``; results in ``benchmarks/results/positive_inertia.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path

import numpy as np
from scipy import optimize

ROWS = "puma560:500,puma560:2000,ur5:500,panda:500,panda:2000"
OUT = Path(__file__).parent / "results" / "positive_inertia.json"


def _data(robot, m, seed):
    from sklearn_kbm.datasets import (
        add_paper_noise,
        make_inverse_dynamics,
        paper_regions,
    )

    train, test = paper_regions(robot.n_joints)
    X, y0 = make_inverse_dynamics(robot, m, q_range=train, random_state=seed)
    y = add_paper_noise(y0, 0.05, np.random.default_rng(seed + 1))
    return X, y, train, test


def _lam_min(model, Q):
    M = model.inertia_matrix(np.atleast_2d(Q))
    return np.linalg.eigvalsh(0.5 * (M + M.transpose(0, 2, 1)))[:, 0]


def _adversarial(model, n=100_000, seed=0):
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-np.pi, np.pi, (n, model.n_joints_))
    lam = np.concatenate(
        [_lam_min(model, Q[a : a + 20_000]) for a in range(0, n, 20_000)]
    )
    found = [
        optimize.minimize(
            lambda q: _lam_min(model, q)[0], Q[i], method="Nelder-Mead"
        ).fun
        for i in np.argsort(lam)[:10]
    ]
    return float(lam.min()), float(min(found))


def table_row(name, m, seed=0):
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

    robot = load_robot(name, n_joints=4)
    X, y, train, test = _data(robot, m, seed)
    rng = np.random.default_rng(seed + 2)
    regions = {
        "45": rng.uniform(*train.T, (2000, 4)),
        "90": rng.uniform(*test.T, (2000, 4)),
        "full": rng.uniform(-np.pi, np.pi, (2000, 4)),
    }
    M_true = {k: robot.inertia_matrix(Q) for k, Q in regions.items()}
    tests = {
        k: make_inverse_dynamics(robot, 2000, q_range=r, random_state=seed + 3 + i)
        for i, (k, r) in enumerate((("interpolation", train), ("extrapolation", test)))
    }
    row = dict(robot=name, n_train=m, uptime=os.popen("uptime").read().strip())
    for mode in ("off", "enforce"):
        model = KBMInverseDynamics(
            structure="lagrangian", estimation="bayesian", positive_inertia=mode
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            model.fit(X, y)
            fit_s = time.perf_counter() - t0
        res = dict(fit_s=round(fit_s, 2))
        for k, Q in regions.items():
            M = model.inertia_matrix(Q)
            res[f"not_pd_{k}"] = float(np.mean(_lam_min(model, Q) <= 0))
            res[f"rel_err_M_{k}"] = float(
                np.linalg.norm(M - M_true[k]) / np.linalg.norm(M_true[k])
            )
        for k, (Xt, yt) in tests.items():
            res[f"nmse_{k}"] = float(
                np.mean(np.mean((model.predict(Xt) - yt) ** 2, 0) / np.var(yt, 0))
            )
        if mode == "enforce":
            cert = model.inertia_certificate_
            res.update(status=cert.status, projected=cert.projected, n_cuts=cert.n_cuts)
            lo, mini = _adversarial(model)
            res.update(min_eig_1e5=lo, min_eig_minimiser=mini)
            t0 = time.perf_counter()
            proof = model.certify_inertia(max_boxes=3_000_000)
            res.update(
                proof=proof.status,
                proof_boxes=proof.n_boxes,
                proof_s=round(time.perf_counter() - t0, 1),
                proof_lower_bound=proof.lower_bound,
            )
        row[mode] = res
    row["fit_ratio"] = round(row["enforce"]["fit_s"] / row["off"]["fit_s"], 2)
    return row


def auto_row(name, m, seed=0):
    """What the default ``positive_inertia="auto"`` does on a row's data:
    whether it kept the projection (inside the posterior's 99 % credible
    region) or the unconstrained model, the squared posterior distance of the
    projection against its limit, and the torque nMSE."""
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

    robot = load_robot(name, n_joints=4)
    X, y, train, test = _data(robot, m, seed)
    model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        model.fit(X, y)
        fit_s = time.perf_counter() - t0
    cert = model.inertia_certificate_
    row = dict(
        robot=name,
        n_train=m,
        uptime=os.popen("uptime").read().strip(),
        fit_s=round(fit_s, 2),
        status=cert.status,
        projected=bool(cert.projected),
        posterior_distance=cert.posterior_distance,
        credible_limit=cert.credible_limit,
    )
    for i, (k, r) in enumerate((("interpolation", train), ("extrapolation", test))):
        Xt, yt = make_inverse_dynamics(
            robot, 2000, q_range=r, random_state=seed + 3 + i
        )
        row[f"nmse_{k}"] = float(
            np.mean(np.mean((model.predict(Xt) - yt) ** 2, 0) / np.var(yt, 0))
        )
    return row


# --------------------------------------------------------------- rollouts
def _rk4_step(accel, q, qd, tau, dt):
    """One classical Runge-Kutta step of ``qdd = accel(q, qd, tau)``."""
    a1 = accel(q, qd, tau)
    q2, v2 = q + 0.5 * dt * qd, qd + 0.5 * dt * a1
    a2 = accel(q2, v2, tau)
    q3, v3 = q + 0.5 * dt * v2, qd + 0.5 * dt * a2
    a3 = accel(q3, v3, tau)
    q4, v4 = q + dt * v3, qd + dt * a3
    a4 = accel(q4, v4, tau)
    return (
        q + dt / 6 * (qd + 2 * v2 + 2 * v3 + v4),
        qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4),
    )


def _rollout(accel, q, qd, taus, dt):
    """Joint angles under the torques ``taus`` (zero-order hold)."""
    Q = [q]
    for tau in taus:
        q, qd = _rk4_step(accel, q, qd, tau, dt)
        Q.append(q)
    return np.array(Q)


def _accel_of_predictor(predict, n):
    """Forward dynamics of any inverse-dynamics predictor: the bias ``b`` at
    zero acceleration, ``M`` from the torques of unit accelerations at zero
    velocity minus gravity."""
    Z = np.zeros((n + 2, 3 * n))
    Z[2:, 2 * n :] = np.eye(n)

    def accel(q, qd, tau):
        Z[:, :n] = q
        Z[0, n : 2 * n] = qd
        T = predict(Z)
        M = (T[2:] - T[1]).T
        return np.linalg.solve(0.5 * (M + M.T), tau - T[0])

    return accel


def _aba_of(arm):
    import pinocchio as pin

    data = arm.createData()
    return lambda q, qd, tau: pin.aba(arm, data, q, qd, tau)


def _told_the_support(robot, X, y):
    """KBM's Bayesian fit (Fourier basis, default groups) on the columns of
    the arm's exact Lagrangian parameters that are not zero
    (``datasets.lagrangian_parameters``): the best this basis does from these
    samples without the kinematics (``bench_support_bound.py``)."""
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import lagrangian_parameters
    from sklearn_kbm.estimation import evidence_maximisation

    model = KBMInverseDynamics(
        structure="lagrangian",
        estimation="bayesian",
        basis="fourier",
        positive_inertia="off",
    ).fit(X, y)
    theta = lagrangian_parameters(robot)
    support = np.flatnonzero(np.abs(theta) > 1e-10 * np.abs(theta).max())
    Phi, T = model._weighted_rows(X, y, basis="fourier")
    P, t = Phi[:, support], T[:, 0]
    groups = model._structure.column_layout.groups("block+joints+order")[support]
    res = evidence_maximisation(P.T @ P, P.T @ t, float(t @ t), t.size, groups)
    model.coef_ = np.zeros(theta.size)
    model.coef_[support] = res.coef
    return model


def rollouts(n_traj=5, seconds=2.0, dt=1e-3, m=2000, seed=0, which=None):
    from sklearn_kbm import KBMChainDynamics, KBMInverseDynamics
    from sklearn_kbm.baselines import RigidBodyRegressor
    from sklearn_kbm.datasets import load_robot

    robot = load_robot("puma560", n_joints=4)
    n = 4
    X, y, _, _ = _data(robot, m, seed)
    fits = {
        "kbm_enforced": lambda: KBMInverseDynamics(
            structure="lagrangian", estimation="bayesian"
        ).fit(X, y),
        "kbm_unconstrained": lambda: KBMInverseDynamics(
            structure="lagrangian", estimation="bayesian", positive_inertia="off"
        ).fit(X, y),
        "kbm_told_the_support": lambda: _told_the_support(robot, X, y),
        # the factored chain: no kinematics given, consistent or not
        "chain_physical": lambda: KBMChainDynamics(random_state=seed).fit(X, y),
        "chain_unconstrained": lambda: KBMChainDynamics(
            physical=False, random_state=seed
        ).fit(X, y),
        # the geometry snapped to right angles and zero lengths where the
        # data allow it; without armature (the truth has none, and the
        # oracle is not given it), as the oracle's model class
        "chain_snapped": lambda: KBMChainDynamics(
            snap_geometry=True, random_state=seed
        ).fit(X, y),
        "chain_no_armature": lambda: KBMChainDynamics(
            armature=False, random_state=seed
        ).fit(X, y),
        "chain_snapped_no_armature": lambda: KBMChainDynamics(
            armature=False, snap_geometry=True, random_state=seed
        ).fit(X, y),
    }
    which = list(fits) if which is None else list(which)
    fitted = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rb = RigidBodyRegressor(robot=robot).fit(X, y)
        # the oracle of the chain's default model class: a rotor inertia per
        # joint too
        rba = RigidBodyRegressor(robot=robot, armature=True).fit(X, y)
        for name in which:
            fitted[name] = fits[name]()

    def true_accel(q, qd, tau):
        b = robot.inverse_dynamics(np.r_[q, qd, np.zeros(n)][None])[0]
        return np.linalg.solve(robot.inertia_matrix(q[None])[0], tau - b)

    models = {}
    for name, model in fitted.items():
        models[name] = model.forward_dynamics
        if name.startswith("chain"):
            # the chain's exported model: Pinocchio's ABA equals its
            # forward_dynamics to rounding (tests/test_chain_export.py), 100x
            # faster than the numpy Newton-Euler; an unconstrained link of
            # near-zero mass has no export (ValueError): the numpy path then
            try:
                models[name] = _aba_of(model.to_pinocchio())
            except ValueError:
                pass
    models["rigid_body_oracle"] = _accel_of_predictor(rb.predict, n)
    models["rigid_body_oracle_armature"] = _accel_of_predictor(rba.predict, n)
    steps = int(round(seconds / dt))
    marks = {"0.5s": int(round(0.5 / dt)), "2s": steps}
    errors = {k: {t: [] for t in marks} for k in models}
    rng = np.random.default_rng(seed + 10)
    for _ in range(n_traj):
        amp = rng.uniform(0.2, 0.6, n)
        freq = rng.uniform(0.2, 0.8, n)
        ph = rng.uniform(0, 2 * np.pi, n)

        def ref(t, amp=amp, freq=freq, ph=ph):
            w = 2 * np.pi * freq
            return (
                amp * np.sin(w * t + ph),
                amp * w * np.cos(w * t + ph),
                -amp * w**2 * np.sin(w * t + ph),
            )

        q, qd, _ = ref(0.0)
        taus, Qtrue = [], [q]
        Kp, Kd = 400.0, 40.0
        for k in range(steps):  # computed torque on the true arm, 1 kHz
            r, rd, rdd = ref(k * dt)
            M = robot.inertia_matrix(q[None])[0]
            b = robot.inverse_dynamics(np.r_[q, qd, np.zeros(n)][None])[0]
            tau = M @ (rdd + Kp * (r - q) + Kd * (rd - qd)) + b
            taus.append(tau)
            q, qd = _rk4_step(true_accel, q, qd, tau, dt)
            Qtrue.append(q)
        Qtrue = np.array(Qtrue)
        q0, qd0 = ref(0.0)[:2]
        for name, accel in models.items():
            Q = _rollout(accel, q0, qd0, taus, dt)
            for t, k in marks.items():
                errors[name][t].append(float(np.sqrt(np.mean((Q[k] - Qtrue[k]) ** 2))))
    out = {
        name: {t: float(np.mean(v)) for t, v in per.items()}
        for name, per in errors.items()
    }
    # the ratio of the mean errors to the oracle's, with a bootstrap over
    # trajectories (the same resample for both)
    boot = np.random.default_rng(seed + 20).integers(0, n_traj, (2000, n_traj))
    for name in which:
        for key, oracle in (
            ("ratio_to_oracle", errors["rigid_body_oracle"]),
            ("ratio_to_oracle_armature", errors["rigid_body_oracle_armature"]),
        ):
            out[name][key] = {}
            for t in marks:
                a, b = np.asarray(errors[name][t]), np.asarray(oracle[t])
                r = a[boot].mean(1) / b[boot].mean(1)
                out[name][key][t] = {
                    "ratio": float(a.mean() / b.mean()),
                    "bootstrap_90": np.percentile(r, [5, 95]).round(3).tolist(),
                }
    return out | {
        "per_trajectory": errors,
        "n_traj": n_traj,
        "uptime": os.popen("uptime").read().strip(),
    }


def seven_joints(m=1000, seed=0):
    """The 7-joint Panda (example-robot-data), 5 % noise, trained on +-45 deg
    around each joint's range centre: the fit with ``"check"``, then
    ``enforce_positive_inertia`` on it."""
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import (
        add_paper_noise,
        load_robot,
        make_inverse_dynamics,
        paper_regions,
    )

    robot = load_robot("panda")
    n = robot.n_joints
    center = 0.5 * (robot.lower + robot.upper)
    train, test = paper_regions(n, center=center, volume_factor=2.0**n)
    X, y0 = make_inverse_dynamics(robot, m, q_range=train, random_state=seed + m)
    y = add_paper_noise(y0, 0.05, np.random.default_rng(seed + m + 1))
    model = KBMInverseDynamics(
        structure="lagrangian",
        estimation="bayesian",
        basis="fourier",
        positive_inertia="check",
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        model.fit(X, y)
        fit_s = time.perf_counter() - t0
    rng = np.random.default_rng(seed + 2)
    regions = {
        "45": rng.uniform(*train.T, (2000, n)),
        "90": rng.uniform(*test.T, (2000, n)),
        "full": rng.uniform(-np.pi, np.pi, (2000, n)),
    }
    tests = {
        k: make_inverse_dynamics(robot, 1000, q_range=r, random_state=seed + 7 + i)
        for i, (k, r) in enumerate((("interpolation", train), ("extrapolation", test)))
    }

    def measure():
        res = {
            f"not_pd_{k}": float(np.mean(_lam_min(model, Q) <= 0))
            for k, Q in regions.items()
        }
        for k, (Xt, yt) in tests.items():
            res[f"nmse_{k}"] = float(
                np.mean(np.mean((model.predict(Xt) - yt) ** 2, 0) / np.var(yt, 0))
            )
        return res

    row = dict(
        robot="panda7",
        n_train=m,
        fit_s=round(fit_s, 1),
        uptime=os.popen("uptime").read().strip(),
    )
    row["check"] = measure() | {"status": model.inertia_certificate_.status}
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.enforce_positive_inertia()
    row["enforce_s"] = round(time.perf_counter() - t0, 1)
    cert = model.inertia_certificate_
    row["enforce"] = measure() | dict(status=cert.status, n_cuts=cert.n_cuts)
    lo, mini = _adversarial(model, n=20_000)
    row["enforce"].update(min_eig_2e4=lo, min_eig_minimiser=mini)
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", default=ROWS)
    parser.add_argument("--rollout", action="store_true")
    parser.add_argument("--trajectories", type=int, default=20, help="rollouts")
    parser.add_argument(
        "--rollout-models",
        default=None,
        help="comma-separated subset of the rollout's models (results under "
        "'rollout_<first>')",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=0,
        help="the rollout's training draw (results under '..._seed<k>' if not 0)",
    )
    parser.add_argument("--skip-table", action="store_true")
    parser.add_argument("--seven", type=int, default=0, help="7-joint Panda samples")
    parser.add_argument(
        "--auto", action="store_true", help="the default 'auto' on the table's rows"
    )
    args = parser.parse_args()
    results = json.loads(OUT.read_text()) if OUT.exists() else {}
    if not args.skip_table:
        rows = results.setdefault("table", [])
        for spec in args.rows.split(","):
            name, m = spec.split(":")
            row = table_row(name, int(m))
            rows[:] = [
                r for r in rows if (r["robot"], r["n_train"]) != (name, int(m))
            ] + [row]
            print(json.dumps(row), flush=True)
            OUT.write_text(json.dumps(results, indent=1))
    if args.auto:
        results["auto"] = []
        for spec in args.rows.split(","):
            name, m = spec.split(":")
            results["auto"].append(auto_row(name, int(m)))
            print(json.dumps(results["auto"][-1]), flush=True)
            OUT.write_text(json.dumps(results, indent=1))
    if args.seven:
        results["seven_joints"] = seven_joints(args.seven)
        print(json.dumps(results["seven_joints"]), flush=True)
        OUT.write_text(json.dumps(results, indent=1))
    if args.rollout:
        which = args.rollout_models.split(",") if args.rollout_models else None
        key = "rollout" if which is None else f"rollout_{which[0]}"
        key += f"_seed{args.seed}" if args.seed else ""
        results[key] = rollouts(n_traj=args.trajectories, which=which, seed=args.seed)
        print(json.dumps(results[key]), flush=True)
        OUT.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
