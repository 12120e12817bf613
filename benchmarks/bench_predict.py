"""One validated ``predict`` call of one sample, against one Pinocchio RNEA call.

``predict`` validates its input like every scikit-learn estimator; a user
calling it in a loop (a controller, a simulator) pays that validation and the
prediction for every sample. Goal: one-sample ``predict`` on the 4-joint PUMA
560 within 100 x one RNEA call measured in the same run, both structures.
Also reported: the path ``predict`` took before small batches went through
the cached evaluator (``validate_data`` and the design; the structure's
``predict``), and an 8-sample batch.

Each time is the median, over blocks of 100 back-to-back calls, of the mean
time per call (as in bench_control.py).

Run: ``python benchmarks/bench_predict.py``.
"""

import os
import warnings

import numpy as np
from bench_control import median_seconds
from sklearn.utils.validation import validate_data


def main():
    import pinocchio as pin

    from sklearn_kbm import KBMInverseDynamics
    from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

    print(f"load average before the run: {os.getloadavg()}")
    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(robot, 2500, random_state=0)
    q, qd, qdd = X[0, :4].copy(), X[0, 4:8].copy(), X[0, 8:].copy()
    model, data = robot.model, robot.model.createData()
    t_rnea = median_seconds(pin.rnea, model, data, q, qd, qdd)
    print(f"pinocchio.rnea, 4 joints: {t_rnea * 1e6:.2f} us")
    results = []
    for structure, m in (("paper", 2500), ("lagrangian", 400)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            est = KBMInverseDynamics(structure=structure).fit(X[:m], y[:m])
        x1, x8 = X[:1].copy(), X[:8].copy()

        def design_path(x, est=est):
            v = validate_data(est, x, reset=False, dtype=np.float64)
            return est._structure.predict(v, est.coef_)

        t1 = median_seconds(est.predict, x1)
        t8 = median_seconds(est.predict, x8)
        t_old = median_seconds(design_path, x1, n=1000)
        ok = t1 <= 100 * t_rnea
        results.append(ok)
        print(
            f"{structure}: predict(1 sample) {t1 * 1e6:.1f} us = {t1 / t_rnea:.1f} x "
            f"RNEA [{'PASS' if ok else 'MISS'} <= 100x]; predict(8 samples) "
            f"{t8 * 1e6:.1f} us; validate_data + design (the path before) "
            f"{t_old * 1e6:.1f} us = {t_old / t_rnea:.0f} x RNEA"
        )
    print(f"load average after the run: {os.getloadavg()}")
    return all(results)


if __name__ == "__main__":
    main()
