"""Smooth Coulomb friction (``coulomb_velocity``): the columns against their
definition, and models fitted to Pinocchio's torques plus a known smooth
friction, exact with it and not without it."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm._friction import coulomb_columns, coulomb_odd_even
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

V = 0.05  # rad/s


def test_coulomb_columns_are_the_sign_or_its_smooth_version():
    qd = np.array([-1.0, -0.01, 0.0, 0.02, 3.0])
    pos, neg = coulomb_columns(qd)
    assert pos.tolist() == [0, 0, 0, 1, 1] and neg.tolist() == [1, 1, 0, 0, 0]
    pos, neg = coulomb_columns(qd, V)
    assert_allclose(pos, 1.0 / (1.0 + np.exp(-2.0 * qd / V)), rtol=1e-14, atol=1e-16)
    assert_allclose(pos + neg, 1.0, rtol=1e-15)
    odd, even = coulomb_odd_even(qd, V)
    assert_allclose(odd, pos - neg, atol=1e-15) and assert_allclose(even, 1.0)
    odd, even = coulomb_odd_even(qd)
    assert odd.tolist() == [-1, -1, 0, 1, 1] and even.tolist() == [1, 1, 0, 1, 1]


def _smooth_friction(qd):
    """A known joint friction: viscous, asymmetric smooth Coulomb levels."""
    n = qd.shape[1]
    b = np.linspace(0.5, 1.5, n)
    c_pos, c_neg = np.linspace(1.0, 2.0, n), -np.linspace(0.6, 1.4, n)
    pos, neg = coulomb_columns(qd, V)
    return b * qd + c_pos * pos + c_neg * neg


@pytest.fixture(scope="module")
def data():
    robot = load_robot("puma560", n_joints=3)
    # slow velocities: most samples within a few V of zero, where the smooth
    # switch and the sign differ
    X, y = make_inverse_dynamics(robot, 600, qd_range=0.2, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 200, qd_range=0.2, random_state=1)
    return X, y + _smooth_friction(X[:, 3:6]), Xt, yt + _smooth_friction(Xt[:, 3:6])


@pytest.mark.parametrize("structure", ["lagrangian", "paper"])
def test_smooth_coulomb_models_are_exact(data, structure):
    X, y, Xt, yt = data
    kw = dict(structure=structure, friction=True, basis="fourier")
    model = KBMInverseDynamics(coulomb_velocity=V, **kw).fit(X, y)
    scale = np.abs(yt).max()
    assert np.abs(model.predict(Xt) - yt).max() < 1e-8 * scale
    qd = Xt[:, 3:6]
    err = model.friction_torque(qd) - _smooth_friction(qd)
    if structure == "paper":
        # the smooth levels add up to a constant torque per joint, which the
        # paper's gravity block (it has a constant function) shares
        err -= err.mean(axis=0)
    assert np.abs(err).max() < 1e-8 * scale
    # the sign cannot represent it
    sign = KBMInverseDynamics(**kw).fit(X, y)
    assert np.abs(sign.predict(Xt) - yt).max() > 1e-3 * scale


@pytest.mark.parametrize("form", ["paper", "lagrangian"])
def test_evaluators_use_the_smooth_switch(data, form):
    X, y, Xt, _ = data
    model = KBMInverseDynamics(
        structure="lagrangian", friction=True, coulomb_velocity=V
    ).fit(X, y)
    ev = model.fast_predictor(form=form)
    ref = model.predict(Xt)
    assert_allclose(ev.predict_rows(Xt), ref, atol=1e-9 * np.abs(ref).max())
    x = Xt[0]
    assert_allclose(ev(x[:3], x[3:6], x[6:]), ref[0], atol=1e-9 * np.abs(ref).max())
    rls = model.adaptive_predictor()
    assert_allclose(rls.predict_rows(Xt[:5]), ref[:5], atol=1e-9 * np.abs(ref).max())
