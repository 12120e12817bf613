"""A first run on the built-in PUMA 560: ``python -m sklearn_kbm.demo``.

Fits the forward kinematics of the 4-joint PUMA 560 from 100 samples and
prints the test error on 1000 configurations over the whole joint circle.
"""

from __future__ import annotations

import time

import numpy as np


def main() -> dict:
    from sklearn_kbm import KBMForwardKinematics
    from sklearn_kbm.datasets import load_robot, make_forward_kinematics

    robot = load_robot("puma560", n_joints=4)
    Q, P = make_forward_kinematics(robot, 100, random_state=0)
    Qt, Pt = make_forward_kinematics(robot, 1000, random_state=1)
    t0 = time.perf_counter()
    model = KBMForwardKinematics().fit(Q, P)
    fit_s = time.perf_counter() - t0
    err = np.abs(model.predict(Qt) - Pt).max()
    out = {
        "robot": "puma560 (4 joints)",
        "task": "forward kinematics",
        "n_train": len(Q),
        "n_params": model.n_params_,
        "max_position_error_m": float(err),
        "fit_seconds": fit_s,
    }
    for k, v in out.items():
        print(f"{k:>22}: {v}")
    return out


if __name__ == "__main__":
    main()
