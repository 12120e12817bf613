"""Plain least squares on normal equations, refined by the data's residuals:
a near-square system (170 samples x 4 torques for 666 parameters) loses
digits to the squared condition number; the refined fit is exact to rounding
against Pinocchio's torques."""

import numpy as np

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics


def _nmse(model, X, y):
    return float(
        np.mean(np.mean((model.predict(X) - y) ** 2, axis=0) / np.var(y, axis=0))
    )


def test_refinement_restores_the_digits_of_normal_equations(monkeypatch):
    import sklearn_kbm._estimation.least_squares as ls

    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(robot, 170, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 500, random_state=1)
    kw = dict(structure="lagrangian", solver="normal")
    refined = _nmse(KBMInverseDynamics(**kw).fit(X, y), Xt, yt)
    monkeypatch.setattr(ls, "REFINE_MAX_STEPS", 0)
    plain = _nmse(KBMInverseDynamics(**kw).fit(X, y), Xt, yt)
    assert refined <= 1e-18  # rounding of torques up to ~50 N m
    assert plain >= 1e4 * refined  # what the squared condition number costs
