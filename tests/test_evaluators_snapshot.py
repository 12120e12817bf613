"""Evaluators survive pickle and deepcopy (their buffers are views)."""

import numpy as np

from sklearn_kbm import (
    KBMForwardKinematics,
    KBMInverseDynamics,
)
from sklearn_kbm.datasets import (
    load_robot,
    make_forward_kinematics,
    make_inverse_dynamics,
)


def test_evaluators_survive_pickle_and_deepcopy():
    """Their buffers are views of one another: a pickled or deep-copied
    evaluator is rebuilt from its arguments and what it adapted, so it
    predicts, and goes on adapting, exactly as the original."""
    import copy
    import pickle

    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 400, random_state=0)
    Xt = X[:6]

    def torques(ev):
        return np.array([ev(x[:3], x[3:6], x[6:]) for x in Xt])

    paper = KBMInverseDynamics(friction=True).fit(X, y)
    lag = KBMInverseDynamics(structure="lagrangian", friction=True).fit(X, y)
    evaluators = [
        (paper.fast_predictor(), "nlms_step"),
        (lag.fast_predictor(), "nlms_step"),
        (lag.fast_predictor(form="lagrangian"), None),
        (lag.adaptive_predictor(), "rls_step"),
        (lag.adaptive_predictor(drift=0.05), "rls_step"),
    ]
    for ev, step in evaluators:
        if step is not None:  # adapt first: the copies must carry it
            for i in range(3):
                getattr(ev, step)(X[i, :3], X[i, 3:6], X[i, 6:], y[i] + 1.0)
        clones = [pickle.loads(pickle.dumps(ev)), copy.deepcopy(ev)]
        for clone in clones:
            np.testing.assert_array_equal(torques(clone), torques(ev))
        if step is not None:  # one more step on the original and on each copy
            x, tau = X[10], y[10] - 2.0
            expected = getattr(ev, step)(x[:3], x[3:6], x[6:], tau)
            for clone in clones:
                got = getattr(clone, step)(x[:3], x[3:6], x[6:], tau)
                np.testing.assert_array_equal(got, expected)
                np.testing.assert_array_equal(torques(clone), torques(ev))
    Q, P = make_forward_kinematics(load_robot("ur5", n_joints=3), 100, random_state=0)
    fk = KBMForwardKinematics().fit(Q, P).fast_predictor()
    clone = pickle.loads(pickle.dumps(fk))
    np.testing.assert_array_equal(clone(Q[1]), fk(Q[1]))
    np.testing.assert_array_equal(clone.jacobian(Q[1]), fk.jacobian(Q[1]))
