"""Control-rate inference: one sample through the fast evaluators, against Pinocchio.

Every time is the median, over blocks of 100 back-to-back calls, of the mean
time per call (3,000 calls in all), and every ratio is to a reference
measured in the same run (Pinocchio's RNEA for torques, forwardKinematics +
updateFramePlacement for positions). Goals: one-sample torques <= 20x RNEA
(4 joints, both structures) and <= 40x (6 joints); FK position <= 10x
Pinocchio's; NLMS >= 50,000 updates/s (paper structure, 4 joints); RLS >=
1,000 updates/s (Lagrangian structure, 4 joints).

The 6-joint evaluators are built from random coefficients (their cost does
not depend on the values; fitting the 6-joint model takes minutes, see
bench_lagrangian_6dof.py): a dense paper-structure model; a Lagrangian model
folded into the paper's structure (random parameters mapped exactly, whose
structural zeros the evaluator skips: ``fast_predictor(form="paper")``); and
the same parameters evaluated directly (``LagrangianTorqueEvaluator``, what
``fast_predictor()`` returns for a Lagrangian model of 5 or more joints),
without and with friction.

Seven joints (``--seven``, goal <= 60x RNEA of the 7-joint Panda): the
direct evaluator of random parameters, dense (134,043 with friction), and
sparse with 6,000 random nonzeros (the most a 7-joint Bayesian fit keeps,
``WIDE_CANDIDATES_MAX``; spread at random, the sparse product's worst case);
and, with ``--seven-model PATH`` (a pickled fitted 7-joint model, e.g. from
``bench_seven_joints.py --save-models``), that model's ``fast_predictor()``.

Run: ``python benchmarks/bench_control.py`` (``--seven`` adds the 7-joint rows,
``--only-seven`` runs them alone).
"""

import os
import time

import numpy as np


def median_seconds(fn, *args, n=3000, block=100):
    """Median over blocks of ``block`` back-to-back calls of the mean time per
    call (``n`` calls in all): timing single calls of about a microsecond
    measures the timer and the machine's jitter more than the call."""
    for _ in range(50):
        fn(*args)
    block = max(1, min(block, n // 10))
    ts = np.empty(max(n // block, 1))
    for i in range(ts.size):
        t0 = time.perf_counter()
        for _ in range(block):
            fn(*args)
        ts[i] = (time.perf_counter() - t0) / block
    return float(np.median(ts))


def rls_step(W, P, Phi, T, n):
    from sklearn_kbm.estimation import rls_update

    rls_update(W, P, Phi, T, forgetting_factor=0.999, rows_per_step=n)


def seven_joint_rows(report, model_path=None):
    """One-sample torques at 7 joints against Pinocchio's RNEA."""
    import pickle

    import pinocchio as pin

    from sklearn_kbm import LagrangianTorqueEvaluator
    from sklearn_kbm.datasets import load_robot
    from sklearn_kbm.experiments import lagrangian_layout, wide_candidates_max

    n = 7
    robot = load_robot("panda")
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.uniform(-1, 1, (3, n))
    t_rnea = median_seconds(pin.rnea, robot.model, robot.data, robot.config(q), qd, qdd)
    report("pinocchio.rnea, Panda, 7 joints", t_rnea)
    terms = ("inertia", "coriolis", "gravity", "viscous", "coulomb")
    layout = lagrangian_layout(n, friction=terms[3:])
    WIDE_CANDIDATES_MAX = wide_candidates_max()
    theta = rng.normal(size=layout.n_params)
    sparse = theta.copy()
    functions = layout.gravity[1]
    drop = rng.permutation(functions)[WIDE_CANDIDATES_MAX:]
    sparse[drop] = 0.0
    evs = [
        (f"dense ({layout.n_params} parameters)", theta),
        (f"sparse ({WIDE_CANDIDATES_MAX} random nonzeros)", sparse),
    ]
    for label, th in evs:
        ev = LagrangianTorqueEvaluator._from_arrays(
            th, layout=layout, terms=terms, center=0.0
        )
        report(
            f"  LagrangianTorqueEvaluator, {label}",
            median_seconds(ev, q, qd, qdd),
            t_rnea,
            "RNEA",
        )
    if model_path:
        with open(model_path, "rb") as f:
            model = pickle.load(f)
        ev = model.fast_predictor()
        nnz = np.count_nonzero(ev.theta[:functions])
        report(
            f"  fast_predictor() of the fitted model ({nnz} nonzeros)",
            median_seconds(ev, q, qd, qdd),
            t_rnea,
            "RNEA",
        )


def main(argv=None):
    import argparse

    import pinocchio as pin

    from sklearn_kbm import (
        KBMForwardKinematics,
        KBMInverseDynamics,
        LagrangianTorqueEvaluator,
        TorqueEvaluator,
    )
    from sklearn_kbm.datasets import (
        load_robot,
        make_forward_kinematics,
        make_inverse_dynamics,
    )
    from sklearn_kbm.estimation import rls_init_matrix
    from sklearn_kbm.experiments import lagrangian_layout, lagrangian_to_paper

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seven", action="store_true")
    ap.add_argument("--only-seven", action="store_true")
    ap.add_argument("--seven-model")
    args = ap.parse_args(argv)
    print(f"uptime: {os.popen('uptime').read().strip()}")
    rows = []

    def report(name, seconds, ref=None, ref_name=""):
        ratio = f"{seconds / ref:8.1f}x {ref_name}" if ref else ""
        print(f"{name:<52} {seconds * 1e6:10.2f} us  {ratio}")
        rows.append((name, seconds, ref))

    if args.seven or args.only_seven:
        seven_joint_rows(report, args.seven_model)
        if args.only_seven:
            print(f"uptime: {os.popen('uptime').read().strip()}")
            return

    for n in (4, 6):
        robot = load_robot("puma560", n_joints=n)
        X, y = make_inverse_dynamics(robot, 3000 if n == 4 else 10, random_state=0)
        x = X[0]
        q, qd, qdd = x[:n].copy(), x[n : 2 * n].copy(), x[2 * n :].copy()
        qp = robot.config(q)
        t_rnea = median_seconds(pin.rnea, robot.model, robot.data, qp, qd, qdd)
        report(f"pinocchio.rnea, {n} joints", t_rnea)
        if n == 4:
            for kw in (
                dict(structure="paper"),
                dict(structure="paper", friction=True),
                dict(structure="lagrangian"),
                dict(structure="lagrangian", friction=True),
            ):
                m = 2500 if kw["structure"] == "paper" else 400
                model = KBMInverseDynamics(**kw).fit(X[:m], y[:m])
                ev = model.fast_predictor()
                label = ", ".join(f"{k}={v}" for k, v in kw.items())
                report(
                    f"  fast_predictor()(q, qd, qdd) [{label}]",
                    median_seconds(ev, q, qd, qdd),
                    t_rnea,
                    "RNEA",
                )
                report(
                    f"  predict(X[:1]) [{label}]",
                    median_seconds(model.predict, X[:1], n=300),
                    t_rnea,
                    "RNEA",
                )
                if kw == dict(structure="paper"):
                    t_nlms = median_seconds(ev.nlms_step, q, qd, qdd, y[0])
                    report("  evaluator.nlms_step (paper, 4 joints)", t_nlms)
                    print(f"{'':<52} {1 / t_nlms:10.0f} updates/s (goal >= 50,000)")
                    model.set_params(incremental="nlms")
                    t_pf = median_seconds(model.partial_fit, X[:1], y[:1], n=300)
                    report("  partial_fit(1 sample), NLMS, paper", t_pf)
                if kw == dict(structure="lagrangian"):
                    model.set_params(incremental="rls")
                    t_pf = median_seconds(model.partial_fit, X[:1], y[:1], n=200)
                    report("  partial_fit(1 sample), RLS, Lagrangian", t_pf)
                    print(f"{'':<52} {1 / t_pf:10.0f} updates/s (goal >= 1,000)")
                    p = model.n_params_
                    Phi = model._design(X[:1])
                    P, W = rls_init_matrix(p, 10.0), np.zeros((p, 1))
                    T = y[:1].reshape(-1, 1)
                    t_rls = median_seconds(rls_step, W, P, Phi, T, n, n=500)
                    report(f"  rls_update step alone ({p} parameters)", t_rls)
                    ad = model.adaptive_predictor(drift=0.05)
                    t_ad = median_seconds(ad.rls_step, q, qd, qdd, y[0], n=500)
                    report("  adaptive_predictor(drift=0.05).rls_step", t_ad)
                    print(f"{'':<52} {1 / t_ad:10.0f} updates/s (goal >= 1,000)")
        else:
            terms = ("inertia", "coriolis", "gravity")
            layout = lagrangian_layout(n)
            theta = np.random.default_rng(0).normal(size=layout.n_params)
            lagrangian = lagrangian_to_paper(theta, layout, terms)
            dense = np.random.default_rng(0).normal(size=lagrangian.shape)
            fr = ("viscous", "coulomb")
            layout_f = lagrangian_layout(n, friction=fr)
            theta_f = np.random.default_rng(1).normal(size=layout_f.n_params)
            for label, ev in (
                (
                    "TorqueEvaluator, dense paper structure",
                    TorqueEvaluator._from_arrays(
                        dense, n_joints=n, terms=terms, center=0.0
                    ),
                ),
                (
                    "TorqueEvaluator, Lagrangian structure, folded",
                    TorqueEvaluator._from_arrays(
                        lagrangian, n_joints=n, terms=terms, center=0.0
                    ),
                ),
                (
                    "LagrangianTorqueEvaluator",
                    LagrangianTorqueEvaluator._from_arrays(
                        theta, layout=layout, terms=terms, center=0.0
                    ),
                ),
                (
                    "LagrangianTorqueEvaluator, friction",
                    LagrangianTorqueEvaluator._from_arrays(
                        theta_f, layout=layout_f, terms=terms + fr, center=0.0
                    ),
                ),
            ):
                report(
                    f"  {label}, 6 joints",
                    median_seconds(ev, q, qd, qdd),
                    t_rnea,
                    "RNEA",
                )

    robot = load_robot("ur5", n_joints=4)
    Q, P = make_forward_kinematics(robot, 200, random_state=0)
    fk = KBMForwardKinematics().fit(Q, P)
    ev = fk.fast_predictor()
    q = Q[0].copy()
    qp = robot.config(q)
    fid = robot.frame_id()

    def pin_fk():
        pin.forwardKinematics(robot.model, robot.data, qp)
        pin.updateFramePlacement(robot.model, robot.data, fid)

    t_fk = median_seconds(pin_fk)
    report("pinocchio FK + frame placement, UR5 4 joints", t_fk)
    report(
        "  fast_predictor()(q) [FK position]",
        median_seconds(ev, q),
        t_fk,
        "Pinocchio FK",
    )
    report(
        "  fast_predictor().jacobian(q)",
        median_seconds(ev.jacobian, q),
        t_fk,
        "Pinocchio FK",
    )
    report(
        "  predict(Q[:1])",
        median_seconds(fk.predict, Q[:1], n=300),
        t_fk,
        "Pinocchio FK",
    )
    closed_loop_table()
    print(f"uptime: {os.popen('uptime').read().strip()}")


def closed_loop_table():
    """The gallery's 1 kHz loop: tracking error before / after the tool, work per step."""
    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import load_robot, make_inverse_dynamics, paper_regions
    from sklearn_kbm.experiments import closed_loop

    robot = load_robot("puma560", n_joints=4)
    tool = load_robot("puma560", n_joints=4, payload=dict(mass=2.5, com=[0.2, 0, 0]))
    train, _ = paper_regions(4)
    X, y = make_inverse_dynamics(
        robot,
        1000,
        q_range=train,
        qd_range=1.5,
        qdd_range=3.0,
        noise=0.05,
        random_state=0,
    )
    model = KBMInverseDynamics(structure="lagrangian", estimation="bayesian").fit(X, y)
    runs = {
        "PD only": dict(),
        "PD + learned": dict(evaluator=model.fast_predictor()),
        "PD + learned, NLMS mu=1": dict(
            evaluator=model.fast_predictor(), adapt="nlms", learning_rate=1.0
        ),
        "PD + learned, RLS P0=0.01": dict(
            evaluator=model.adaptive_predictor(rls_init=0.01), adapt="rls"
        ),
        "PD + learned, RLS posterior, drift": dict(
            evaluator=model.adaptive_predictor(rls_init="posterior", drift=0.05),
            adapt="rls",
        ),
        "PD + true model": dict(true_model=True),
    }
    print("closed loop, 1 kHz, tool attached at 3 s (RMS tracking error, rad):")
    print(
        f"{'controller':<28}{'1-3 s':>10}{'3-4 s':>10}{'5-6 s':>10}{'work median':>13}{'p99':>9}"
    )
    ref = None
    for label, kw in runs.items():
        r = closed_loop(robot, tool, bandwidth=30, **kw)
        t, e = r["t"], r["error"]
        rms = [
            np.sqrt(np.mean(e[(t > a) & (t < b)] ** 2))
            for a, b in ((1, 3), (3, 4), (5, 6.1))
        ]
        print(
            f"{label:<28}{rms[0]:10.2e}{rms[1]:10.2e}{rms[2]:10.2e}"
            f"{1e6 * r['work_median_s']:10.0f} us{1e6 * r['work_p99_s']:6.0f} us"
        )
        if label == "PD + true model":
            ref = rms[2]
    print(f"(true-model controller 5-6 s: {ref:.2e} rad)")


if __name__ == "__main__":
    main()
