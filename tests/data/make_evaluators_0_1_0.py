"""Write pickles of the control-rate evaluators of sklearn_kbm 0.1.0 that
``tests/test_legacy_files.py`` loads (``evaluators.pkl``), with the torques
and positions 0.1.0 computed with them (``evaluators.npz``); the RLS
evaluator has taken steps before it was pickled.

Run once, with the package at 0.1.0 (main 76e144a); the files are committed.
"""

import pickle
from pathlib import Path

import numpy as np

import sklearn_kbm
from sklearn_kbm import KBMForwardKinematics, KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

OUT = Path(__file__).parent / "models_0_1_0"


def main():
    assert sklearn_kbm.__version__ == "0.1.0"
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 10, random_state=1)
    lag = KBMInverseDynamics(structure="lagrangian", friction=True).fit(X, y)
    rls = lag.adaptive_predictor(drift=0.01)
    for x, t in zip(Xt[:3], yt[:3]):
        rls.rls_step(x[:3], x[3:6], x[6:], t)
    rng = np.random.default_rng(0)
    Q = rng.uniform(-2, 2, size=(40, 2))
    P = np.c_[np.cos(Q[:, 0]) + np.cos(Q.sum(1)), np.sin(Q[:, 0]) + np.sin(Q.sum(1))]
    evaluators = {
        "torque": lag.fast_predictor(form="paper"),
        "lagrangian": lag.fast_predictor(form="lagrangian"),
        "rls": rls,
        "position": KBMForwardKinematics().fit(Q, P).fast_predictor(),
    }
    arrays = {"X": Xt, "Q": Q[:10]}
    for name, ev in evaluators.items():
        if name == "position":
            arrays[name] = ev.predict_rows(Q[:10])
        else:
            arrays[name] = ev.predict_rows(Xt)
    np.savez(OUT / "evaluators.npz", **arrays)
    with open(OUT / "evaluators.pkl", "wb") as f:
        pickle.dump(evaluators, f, protocol=4)


if __name__ == "__main__":
    main()
