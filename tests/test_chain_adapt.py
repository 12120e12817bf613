"""Online adaptation (partial_fit by recursive least squares with forgetting)
and payload identification of the factored chain, against Pinocchio's arm
with the load attached."""

import copy

import numpy as np
import pytest

from sklearn_kbm import KBMChainDynamics
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics
from sklearn_kbm.metrics import normalized_mean_squared_error

LOAD = dict(mass=1.5, com=[0.03, -0.02, 0.08])


@pytest.fixture(scope="module")
def panda4():
    robot = load_robot("panda", n_joints=4)
    X, y = make_inverse_dynamics(robot, 200, random_state=0)
    model = KBMChainDynamics(random_state=0).fit(X, y)
    loaded = load_robot("panda", n_joints=4, payload=LOAD)
    return model, loaded


def test_partial_fit_follows_a_load_with_forgetting(panda4):
    """Fitted on the bare arm (noise-free), adapted sample by sample to the
    arm carrying 1.5 kg: with forgetting the old data fade and the model
    becomes the loaded arm's, to rounding, on new angles."""
    model, loaded = panda4
    adapt = KBMChainDynamics(**{**model.get_params(), "forgetting": 0.98})
    adapt.fit(
        *make_inverse_dynamics(load_robot("panda", n_joints=4), 200, random_state=0)
    )
    Xl, yl = make_inverse_dynamics(loaded, 1500, random_state=5)
    Xt, yt = make_inverse_dynamics(loaded, 300, random_state=6)
    before = normalized_mean_squared_error(yt, adapt.predict(Xt))
    for a in range(0, 1500, 100):  # any batching: the same recursion
        adapt.partial_fit(Xl[a : a + 100], yl[a : a + 100])
    after = normalized_mean_squared_error(yt, adapt.predict(Xt))
    assert before > 1e-3  # the load matters
    assert after < 1e-10, after
    assert adapt.n_updates_ == 1500


def test_partial_fit_without_forgetting_is_least_squares(panda4):
    """With forgetting 1 the recursion after the fit is the least squares of
    the fit's rows (as the fit predicts them) and the new rows together:
    batches of any size give the same parameters."""
    model, loaded = panda4
    Xl, yl = make_inverse_dynamics(loaded, 90, random_state=7)
    a, b = copy.deepcopy(model), copy.deepcopy(model)
    a.partial_fit(Xl, yl)
    for i in range(0, 90, 7):
        b.partial_fit(Xl[i : i + 7], yl[i : i + 7])
    Xt, _ = make_inverse_dynamics(loaded, 100, random_state=8)
    pa, pb = a.predict(Xt), b.predict(Xt)
    np.testing.assert_allclose(pa, pb, rtol=0, atol=1e-7 * np.abs(pa).max())
    # the new rows pull the torques towards the loaded arm's, the fit's rows
    # hold them near the bare arm's: between the two
    yt_bare = model.predict(Xt)
    yt_load = loaded.inverse_dynamics(Xt)
    d_load = np.abs(pa - yt_load).mean()
    assert d_load < np.abs(yt_bare - yt_load).mean()
    assert np.abs(pa - yt_bare).mean() > 0


def test_first_partial_fit_is_fit_and_later_calls_validate():
    robot = load_robot("ur5", n_joints=2)
    X, y = make_inverse_dynamics(robot, 60, random_state=0)
    model = KBMChainDynamics(random_state=0).partial_fit(X, y)
    fitted = KBMChainDynamics(random_state=0).fit(X, y)
    np.testing.assert_array_equal(model.predict(X), fitted.predict(X))
    with pytest.raises(ValueError, match="features"):
        model.partial_fit(X[:, :5], y)


def _frame_free(com_last_frame):
    """Distance of a point from the last joint's axis (z of the chain's last
    frame; also of Pinocchio's last joint frame for the Panda's z joints)."""
    return float(np.hypot(com_last_frame[0], com_last_frame[1]))


def test_fit_payload_recovers_the_load_noise_free(panda4):
    model, loaded = panda4
    Xl, yl = make_inverse_dynamics(loaded, 300, random_state=9)
    with_load = model.fit_payload(Xl, yl)
    p = with_load.payload_
    assert p["mass"] == pytest.approx(LOAD["mass"], rel=1e-6)
    # frame-free: the centre of mass's distance from the last axis
    assert _frame_free(p["com"]) == pytest.approx(_frame_free(LOAD["com"]), rel=1e-5)
    Xt, yt = make_inverse_dynamics(loaded, 300, random_state=10)
    nmse = normalized_mean_squared_error(yt, with_load.predict(Xt))
    assert nmse < 1e-14
    # the load is a rigid body, and so the loaded last link
    assert with_load.link_mass_[-1] > model.link_mass_[-1]
    ev = np.linalg.eigvalsh(p["inertia"])
    assert np.all(ev[:2].sum() >= ev[2] - 1e-12)
    assert type(with_load) is KBMChainDynamics and not hasattr(model, "payload_")


def test_fit_payload_uncertainty_under_noise(panda4):
    """At 2 % noise: the mass within a few of its standard deviations, and
    the standard deviation shrinks with more data (as 1 / sqrt(n))."""
    model, loaded = panda4
    Xl, yl0 = make_inverse_dynamics(loaded, 4000, random_state=11)
    rng = np.random.default_rng(12)
    sigma = 0.02 * (yl0.max(0) - yl0.min(0))
    yl = yl0 + rng.normal(size=yl0.shape) * sigma
    # the model's noise level is that of its own (noise-free) fit: give it
    # the loaded data's
    noisy = copy.deepcopy(model)
    noisy.noise_std_ = sigma
    small = noisy.fit_payload(Xl[:1000], yl[:1000]).payload_
    large = noisy.fit_payload(Xl, yl).payload_
    assert abs(large["mass"] - LOAD["mass"]) < 4 * large["mass_std"]
    assert large["mass_std"] == pytest.approx(small["mass_std"] / 2, rel=0.15)
    assert abs(large["mass"] - LOAD["mass"]) / LOAD["mass"] < 0.02


def test_adaptive_predictor_steps_equal_partial_fit(panda4):
    """The control-rate evaluator: its torques equal predict, the regressor
    of the exported model times the parameters; one rls_step per sample is
    partial_fit one sample at a time (forgetting 0.99)."""
    model, loaded = panda4
    model = copy.deepcopy(model)
    model.set_params(forgetting=0.99)
    ev = model.adaptive_predictor(forgetting_factor=0.99)
    Xl, yl = make_inverse_dynamics(loaded, 40, random_state=13)
    n = 4
    np.testing.assert_allclose(
        ev(Xl[0, :n], Xl[0, n : 2 * n], Xl[0, 2 * n :]),
        model.predict(Xl[:1])[0],
        rtol=1e-10,
    )
    for x, t in zip(Xl, yl):
        ev.rls_step(x[:n], x[n : 2 * n], x[2 * n :], t)
    model.partial_fit(Xl, yl)
    np.testing.assert_allclose(
        ev.coef, model.coef_, rtol=0, atol=1e-8 * np.abs(model.coef_).max()
    )
    Xt, _ = make_inverse_dynamics(loaded, 5, random_state=14)
    for x in Xt:
        np.testing.assert_allclose(
            ev(x[:n], x[n : 2 * n], x[2 * n :]),
            model.predict(x[None])[0],
            rtol=0,
            atol=1e-8 * np.abs(model.predict(Xt)).max(),
        )


def test_rls_inflation_set_after_the_fit_speeds_adaptation(panda4):
    """rls_inflation is read at the first update after the fit: the same
    fitted model with 1e4 follows the load from 30 samples far closer than
    with 1 (which weighs them against the 200 training samples)."""
    model, loaded = panda4
    Xl, yl = make_inverse_dynamics(loaded, 30, random_state=15)
    Xt, yt = make_inverse_dynamics(loaded, 200, random_state=16)
    errors = {}
    for c in (1.0, 1e4):
        m = copy.deepcopy(model).set_params(rls_inflation=c)
        m.partial_fit(Xl, yl)
        errors[c] = normalized_mean_squared_error(yt, m.predict(Xt))
    assert errors[1e4] < 1e-3 * errors[1.0], errors


@pytest.fixture(scope="module")
def noisy_panda4():
    """A 4-joint Panda learned at 5 % noise from 300 samples, 2000 loaded
    samples and the unloaded arm's torques on the same motion, each with
    fresh noise, and the load estimated without a tare."""
    bare = load_robot("panda", n_joints=4)
    loaded = load_robot("panda", n_joints=4, payload=LOAD)
    Xl, yl0 = make_inverse_dynamics(loaded, 2000, random_state=50)
    X, y0 = make_inverse_dynamics(bare, 300, random_state=0)
    rng = np.random.default_rng(100)
    sigma = 0.05 * (y0.max(0) - y0.min(0))
    model = KBMChainDynamics(random_state=0).fit(
        X, y0 + rng.normal(size=y0.shape) * sigma
    )
    yl = yl0 + rng.normal(size=yl0.shape) * sigma
    yb = bare.inverse_dynamics(Xl) + rng.normal(size=yl0.shape) * sigma
    plain = model.fit_payload(Xl, yl).payload_
    return dict(model=model, Xl=Xl, yl0=yl0, yl=yl, yb=yb, sigma=sigma, plain=plain)


def test_fit_payload_std_holds_the_arms_uncertainty(noisy_panda4):
    """An arm learned at 5 % noise from 300 samples: its own errors bias the
    load (its mass off by up to 2 standard deviations of the estimate were
    the arm exact); the reported standard deviation, with the arm's
    uncertainty marginalised out by the refinement, is wider and covers the
    error. For the arm learned noise-free the two agree."""
    d = noisy_panda4
    p = d["plain"]
    given_arm = np.sqrt(p["covariance_given_arm"][0, 0])
    assert p["mass_std"] > 2 * given_arm
    assert abs(p["mass"] - LOAD["mass"]) < 2 * p["mass_std"]
    bare = load_robot("panda", n_joints=4)
    model = KBMChainDynamics(random_state=0).fit(
        *make_inverse_dynamics(bare, 300, random_state=0)
    )
    model.noise_std_ = d["sigma"]  # the loaded data's noise; the arm stays exact
    p = model.fit_payload(d["Xl"], d["yl"]).payload_
    assert p["mass_std"] == pytest.approx(
        np.sqrt(p["covariance_given_arm"][0, 0]), rel=0.05
    )


def test_a_tare_cancels_the_arms_errors_from_the_load(noisy_panda4):
    """The same arm, and the unloaded arm on the loaded data's motion: the
    arm's errors along what the load excites are then measured, not
    inherited. The mass error and its reported standard deviation both
    shrink, and the error stays within two of the latter."""
    d = noisy_panda4
    model, Xl, yl, yb = d["model"], d["Xl"], d["yl"], d["yb"]
    plain = d["plain"]
    tared = model.fit_payload(Xl, yl, tare=(Xl, yb)).payload_
    err_plain = abs(plain["mass"] - LOAD["mass"])
    err_tared = abs(tared["mass"] - LOAD["mass"])
    assert err_tared < 0.5 * err_plain
    assert tared["mass_std"] < 0.7 * plain["mass_std"]
    assert err_tared < 2 * tared["mass_std"]
    with pytest.raises(ValueError, match="refine=True"):
        model.fit_payload(Xl, yl, tare=(Xl, yb), refine=False)
    with pytest.raises(ValueError, match="pair"):
        model.fit_payload(Xl, yl, tare=Xl)
