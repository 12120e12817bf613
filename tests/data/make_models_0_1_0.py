"""Write the model files of sklearn_kbm 0.1.0 that ``tests/test_legacy_files.py``
loads: one skops file and one pickle, each holding a list of fitted models
(every structure and estimation mode), plus the inputs and the predictions
that 0.1.0 made on them (``expected.npz``).

Run once, with the package at 0.1.0 (main 76e144a); the files are committed.
Later versions must load them and predict the same.
"""

import pickle
from pathlib import Path

import numpy as np

import sklearn_kbm
from sklearn_kbm import KBMForwardKinematics, KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
from sklearn_kbm.io import dump

OUT = Path(__file__).parent / "models_0_1_0"


def models():
    out = []
    for n, structure, estimation, friction in [
        (2, "paper", "ridge", False),
        (2, "paper", "bayesian", True),
        (3, "lagrangian", "ridge", True),
        (3, "lagrangian", "bayesian", True),
        (3, "lagrangian", "sparse", False),
    ]:
        robot = load_robot("puma560", n_joints=n)
        X, y = make_inverse_dynamics(robot, 150, noise=0.01, random_state=0)
        Xt, _ = make_inverse_dynamics(robot, 20, random_state=1)
        m = KBMInverseDynamics(
            structure=structure, estimation=estimation, friction=friction
        ).fit(X, y)
        out.append((m, Xt))
    rng = np.random.default_rng(0)
    Q = rng.uniform(-2, 2, size=(40, 2))
    P = np.c_[np.cos(Q[:, 0]) + np.cos(Q.sum(1)), np.sin(Q[:, 0]) + np.sin(Q.sum(1))]
    fk = KBMForwardKinematics(estimation="bayesian").fit(Q, P)
    out.append((fk, rng.uniform(-2, 2, size=(20, 2))))
    return out


def main():
    assert sklearn_kbm.__version__ == "0.1.0"
    OUT.mkdir(exist_ok=True)
    pairs = models()
    fitted = [m for m, _ in pairs]
    arrays = {}
    for i, (m, Xt) in enumerate(pairs):
        arrays[f"X{i}"] = Xt
        arrays[f"y{i}"] = m.predict(Xt)
        if m.estimation == "bayesian":
            arrays[f"std{i}"] = m.predict(Xt, return_std=True)[1]
    np.savez(OUT / "expected.npz", **arrays)
    dump(fitted, OUT / "models.skops")
    with open(OUT / "models.pkl", "wb") as f:
        pickle.dump(fitted, f, protocol=4)


if __name__ == "__main__":
    main()
