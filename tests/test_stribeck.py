"""The Stribeck term: ``KBMInverseDynamics(friction=True, stribeck_velocity=v_s)``.

The truth is Pinocchio's rigid-body torques of a 3-joint PUMA plus friction
with a break-away excess that fades with speed,
``b qd + (c+ + d+ g) [qd > 0] + (c- + d- g) [qd < 0]``, ``g = exp(-(qd /
v_s)^2)``, per joint or, through a coupled transmission, per motor. It lies
in the span of the model with that ``v_s``, so the fits are exact to
rounding; Coulomb friction alone is not.
"""

import pickle

import numpy as np
import pytest
from _evaluator_checks import assert_evaluator_equals

from sklearn_kbm import InverseDynamicsFeatures, KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

VS = 0.4
B, CP, CM, DP, DM = np.array(
    [
        [0.8, 1.1, 0.5],
        [2.0, 1.5, 0.9],
        [1.8, 1.2, 1.0],
        [1.5, 0.9, 0.6],
        [1.1, 1.3, 0.4],
    ]
)
R = np.diag([2.0, -3.0, 1.5])
R[2, 1] = 1.5  # motor 2 turns with joints 1 and 2


def friction(qd, transmission=None):
    """The friction torques at the joints (through ``R^T`` per motor)."""
    u = qd if transmission is None else qd @ transmission.T
    g = np.exp(-((u / VS) ** 2))
    f = B * u + (CP + DP * g) * (u > 0) - (CM + DM * g) * (u < 0)
    return f if transmission is None else f @ transmission


@pytest.fixture(scope="module")
def data():
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 400, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=1)
    # a third of the velocities near standstill, where the excess acts
    for Z in (X, Xt):
        Z[::3, 3:6] *= 0.2
    return X, y, Xt, yt, robot


@pytest.mark.parametrize("transmission", [None, R], ids=["joints", "motors"])
@pytest.mark.parametrize("structure", ["lagrangian", "paper"])
def test_stribeck_friction_is_learned_exactly(data, structure, transmission):
    X, y0, Xt, yt0, robot = data
    y = robot.inverse_dynamics(X) + friction(X[:, 3:6], transmission)
    yt = robot.inverse_dynamics(Xt) + friction(Xt[:, 3:6], transmission)
    scale = np.abs(yt).max()
    kw = dict(structure=structure, friction=True, transmission=transmission)
    model = KBMInverseDynamics(stribeck_velocity=VS, **kw).fit(X, y)
    assert np.abs(model.predict(Xt) - yt).max() < 1e-9 * scale
    if structure == "lagrangian":
        qd = Xt[:, 3:6]
        np.testing.assert_allclose(
            model.friction_torque(qd),
            friction(qd, transmission),
            rtol=0,
            atol=1e-9 * scale,
        )
    coulomb = KBMInverseDynamics(**kw).fit(X, y)
    assert np.abs(coulomb.predict(Xt) - yt).max() > 1e-3 * scale


@pytest.mark.parametrize("form", ["paper", "lagrangian"])
def test_evaluators_have_the_stribeck_term(data, form):
    """The control-rate evaluators (one sample, a batch, after pickling) and
    the adaptive one agree with ``predict`` to 1e-12, with smooth Coulomb
    switches and friction at the motors too."""
    X, _, Xt, _, robot = data
    y = robot.inverse_dynamics(X) + friction(X[:, 3:6], R)
    kw = dict(structure="lagrangian", friction=True, stribeck_velocity=VS)
    models = [
        KBMInverseDynamics(**kw).fit(X, y),
        KBMInverseDynamics(transmission=R, coulomb_velocity=0.05, **kw).fit(X, y),
    ]
    if form == "paper":
        models.append(KBMInverseDynamics(friction=True, stribeck_velocity=VS).fit(X, y))
    for model in models:
        ref = model.predict(Xt[:20])
        evaluators = [model.fast_predictor(form=form)]
        if form == "paper" and model.structure == "lagrangian":
            evaluators.append(model.adaptive_predictor())
        for ev in evaluators:
            ev = pickle.loads(pickle.dumps(ev))
            assert_evaluator_equals(ev, Xt[:20], ref, 3)


def test_stribeck_columns_and_names():
    X = np.random.default_rng(0).normal(size=(50, 6))
    f = InverseDynamicsFeatures(
        terms=("coulomb", "stribeck"), stribeck_velocity=VS
    ).fit(X)
    qd = X[:, 2:4]
    g = np.exp(-((qd / VS) ** 2))
    B = f.transform(X)
    np.testing.assert_array_equal(B[:, :4], np.hstack([qd > 0, qd < 0]))
    np.testing.assert_allclose(B[:, 4:], np.hstack([(qd > 0) * g, (qd < 0) * g]))
    assert list(f.get_feature_names_out()[4:6]) == ["[qd0>0]*g", "[qd1>0]*g"]


def test_stribeck_errors(data):
    X, y, _, _, _ = data
    with pytest.raises(ValueError, match="needs friction=True or 'coulomb'"):
        KBMInverseDynamics(friction="viscous", stribeck_velocity=VS).fit(X, y)
    with pytest.raises(ValueError, match="need stribeck_velocity"):
        InverseDynamicsFeatures(terms=("coulomb", "stribeck")).fit(X)


@pytest.mark.parametrize("transmission", [None, R], ids=["joints", "motors"])
def test_identification_with_stribeck_friction_is_exact(data, transmission):
    """``RigidBodyRegressor(stribeck_velocity=v_s)``: the identification of
    the same torques, exact with the term and not without it."""
    from sklearn_kbm.baselines import RigidBodyRegressor

    X, _, Xt, _, robot = data
    y = robot.inverse_dynamics(X) + friction(X[:, 3:6], transmission)
    yt = robot.inverse_dynamics(Xt) + friction(Xt[:, 3:6], transmission)
    scale = np.abs(yt).max()
    kw = dict(robot=robot, friction=True, transmission=transmission)
    exact = RigidBodyRegressor(stribeck_velocity=VS, **kw).fit(X, y)
    assert np.abs(exact.predict(Xt) - yt).max() < 1e-9 * scale
    coulomb = RigidBodyRegressor(**kw).fit(X, y)
    assert np.abs(coulomb.predict(Xt) - yt).max() > 1e-3 * scale
    with pytest.raises(ValueError, match="needs friction=True"):
        RigidBodyRegressor(robot=robot, stribeck_velocity=VS).fit(X, y)
