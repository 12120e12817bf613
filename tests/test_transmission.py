"""Friction at the motors: ``KBMInverseDynamics(transmission=R)``.

The truth is Pinocchio's rigid-body torques of a 3-joint PUMA plus the
friction and rotor inertia of motors behind a coupled transmission (motor 2
turns with joints 1 and 2, as a coupled wrist does): ``R^T (J R qdd + f(R
qd))`` with a viscous coefficient and two Coulomb levels per motor. Every
part of it is in the span of the model with that transmission, so the fits
are exact to rounding; joint-side friction cannot represent it.
"""

import pickle
import warnings

import numpy as np
import pytest
from _evaluator_checks import assert_evaluator_equals

from sklearn_kbm import InverseDynamicsFeatures, KBMInverseDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

R = np.diag([62.6, -107.8, 53.7])
R[2, 1] = 53.7  # motor 2 turns with joints 1 and 2
rng = np.random.default_rng(2)
J, FV, FP, FM = rng.uniform(1e-5, 1e-4, (4, 3)) * [[1], [10], [1e3], [1e3]]


def motor_friction(qd):
    """``R^T f(R qd)`` per row: the motors' friction at the joints."""
    u = qd @ R.T
    return (FV * u + FP * (u > 0) - FM * (u < 0)) @ R


def motor_side(X, y):
    return y + (J * (X[:, 6:] @ R.T)) @ R + motor_friction(X[:, 3:6])


@pytest.fixture(scope="module")
def data():
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 400, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=1)
    return X, motor_side(X, y), Xt, motor_side(Xt, yt)


@pytest.fixture(scope="module")
def lagrangian(data):
    X, y, _, _ = data
    return KBMInverseDynamics(
        structure="lagrangian", friction=True, transmission=R
    ).fit(X, y)


def test_motor_friction_is_learned_exactly(data, lagrangian):
    """Exact to rounding in both structures; joint-side friction misses it by
    more than 1e-4 of the torques; ``friction_torque`` is the motors'
    friction at the joints."""
    X, y, Xt, yt = data
    scale = np.abs(yt).max()
    assert np.abs(lagrangian.predict(Xt) - yt).max() < 1e-9 * scale
    paper = KBMInverseDynamics(friction=True, transmission=R).fit(X, y)
    assert np.abs(paper.predict(Xt) - yt).max() < 1e-9 * scale
    joint = KBMInverseDynamics(structure="lagrangian", friction=True).fit(X, y)
    assert np.abs(joint.predict(Xt) - yt).max() > 1e-4 * scale
    qd = Xt[:, 3:6]
    np.testing.assert_allclose(
        lagrangian.friction_torque(qd), motor_friction(qd), rtol=0, atol=1e-9 * scale
    )
    np.testing.assert_array_equal(lagrangian.transmission_, R)


def test_diagonal_transmission_spans_the_joint_side_model(data):
    """Motor k's friction on u_k = r_k qd_k is joint k's, rescaled: least
    squares makes the same predictions as without a transmission (the torques
    have the coupled motor's friction, which neither model spans)."""
    X, y, Xt, _ = data
    kw = dict(structure="lagrangian", friction=True)
    diag = KBMInverseDynamics(transmission=np.diag(R), **kw).fit(X, y)
    joint = KBMInverseDynamics(**kw).fit(X, y)
    np.testing.assert_allclose(
        diag.predict(Xt), joint.predict(Xt), rtol=0, atol=1e-9 * np.abs(y).max()
    )


@pytest.mark.parametrize("form", ["paper", "lagrangian"])
def test_evaluators_have_the_motor_friction(data, lagrangian, form):
    """The control-rate evaluators (one sample, a batch, after pickling) and
    the adaptive one agree with ``predict`` to 1e-12, with smooth Coulomb
    switches too."""
    X, y, Xt, _ = data
    models = [
        lagrangian,
        KBMInverseDynamics(
            structure="lagrangian", friction=True, transmission=R, coulomb_velocity=0.05
        ).fit(X, y),
    ]
    if form == "paper":  # the paper's structure has only this evaluator
        models.append(KBMInverseDynamics(friction=True, transmission=R).fit(X, y))
    for model in models:
        ref = model.predict(Xt[:20])
        evaluators = [model.fast_predictor(form=form)]
        if form == "paper" and model.structure == "lagrangian":
            evaluators.append(model.adaptive_predictor())  # of the paper's form
        for ev in evaluators:
            ev = pickle.loads(pickle.dumps(ev))
            assert_evaluator_equals(ev, Xt[:20], ref, 3)


def test_features_of_the_motor_velocities():
    """The friction columns of ``InverseDynamicsFeatures(transmission=R)`` are
    ``u = R qd`` and its Coulomb switches, named by motor."""
    X = np.random.default_rng(0).normal(size=(50, 9))
    f = InverseDynamicsFeatures(terms=("viscous", "coulomb"), transmission=R).fit(X)
    u = X[:, 3:6] @ R.T
    B = f.transform(X)
    np.testing.assert_allclose(B[:, :3], u, rtol=1e-15)
    np.testing.assert_array_equal(B[:, 3:], np.hstack([u > 0, u < 0]))
    assert list(f.get_feature_names_out()[[0, 3, 8]]) == [
        "qdm0",
        "[qdm0>0]",
        "[qdm2<0]",
    ]


def test_transmission_errors(data):
    X, y, _, _ = data
    with pytest.raises(ValueError, match="3 finite reduction ratios"):
        KBMInverseDynamics(friction=True, transmission=[1.0, 2.0]).fit(X, y)
    with pytest.raises(ValueError, match="needs friction=True"):
        KBMInverseDynamics(transmission=R).fit(X, y)


def test_saved_and_loaded_with_the_transmission(data, lagrangian, tmp_path):
    from sklearn_kbm.io import dump, load

    X, _, Xt, _ = data
    dump(lagrangian, tmp_path / "m.skops")
    back = load(tmp_path / "m.skops")
    np.testing.assert_array_equal(back.transmission_, R)
    np.testing.assert_array_equal(back.predict(Xt), lagrangian.predict(Xt))


def test_a_motor_that_never_turns_back_is_named(data):
    """With a transmission the Coulomb levels are the motors': motor 2 turns
    with ``qd1 + qd2`` (times 53.7). With ``qd2 = |w| - qd1`` every joint
    turns both ways but motor 2 only forwards: its level for negative
    velocities is unseen, and the warning names the motor; joint-side
    friction on the same rows has nothing to warn about."""
    X, y, _, _ = data
    X = X.copy()
    X[:, 5] = np.abs(X[:, 5]) - X[:, 4]
    assert ((X[:, 3:6] > 0).any(0) & (X[:, 3:6] < 0).any(0)).all()
    kw = dict(structure="lagrangian", friction=True)
    with pytest.warns(UserWarning, match="qdm2 is never negative.*of motor 2"):
        KBMInverseDynamics(transmission=R, **kw).fit(X, y)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        KBMInverseDynamics(**kw).fit(X, y)
    assert not [w for w in seen if "is never" in str(w.message)]


def test_design_columns_alone_are_the_full_designs(data, lagrangian):
    """Columns computed alone (the sparse design, ``predict``'s standard
    deviation) equal those of the full design, friction columns included."""
    X = data[0][:30]
    structure = lagrangian._structure
    full = structure.design(X, basis="fourier")
    p = full.shape[1]
    cols = np.sort(
        np.r_[
            np.random.default_rng(0).choice(p - 9, 40, replace=False),
            [p - 9, p - 5, p - 1],
        ]
    )
    np.testing.assert_allclose(
        structure.design_columns(X, cols, basis="fourier"),
        full[:, cols],
        rtol=1e-13,
        atol=1e-13,
    )


def test_intervals_with_the_motor_friction(data):
    """5 % noise: the Bayesian model's 95 % intervals cover 0.90-0.99 of the
    noisy test torques on every joint."""
    X, y, Xt, yt = data
    rng = np.random.default_rng(5)
    sigma = 0.05 * y.std(0)
    model = KBMInverseDynamics(
        structure="lagrangian", estimation="bayesian", friction=True, transmission=R
    ).fit(X, y + sigma * rng.normal(size=y.shape))
    noisy = yt + sigma * rng.normal(size=yt.shape)
    p, s = model.predict(Xt, return_std=True)
    cover = np.mean(np.abs(noisy - p) <= 1.96 * s, axis=0)
    assert ((cover > 0.9) & (cover < 0.99)).all(), cover


def test_noise_weights_on_the_wide_path_with_a_transmission(monkeypatch):
    """The two-stage fit of wide designs (lowered to 3 joints) with a noise
    level per joint refits from its candidates and tracks the motors'
    velocity ranges there too; it finds the noise put in (to 15 %)."""
    import sklearn_kbm._fit as fit_module
    import sklearn_kbm._wide as wide_module

    monkeypatch.setattr(fit_module, "wide_params", lambda: 50)
    monkeypatch.setattr(wide_module, "SCREEN_ROWS", 300)
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 600, random_state=3)
    y = motor_side(X, y)
    sigma = 0.05 * y.std(0)
    y = y + sigma * np.random.default_rng(4).normal(size=y.shape)
    model = KBMInverseDynamics(
        structure="lagrangian",
        estimation="bayesian",
        output_weights="noise",
        friction=True,
        transmission=R,
    ).fit(X, y)
    assert model.n_noise_rounds_ >= 1
    np.testing.assert_allclose(model.noise_std_, sigma, rtol=0.15)
