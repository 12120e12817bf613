"""``output_weights="noise"``: the Lagrangian model's noise per joint, against
the noise put into the torques (a known truth), and the evidence identity it
rests on."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.exceptions import ConvergenceWarning

import sklearn_kbm._fit as fit_module
import sklearn_kbm._noise as noise_module
import sklearn_kbm._wide as wide_module
from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm._noise import NOISE_TOL, joint_noise_weights
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics

#: Noise of each joint as a fraction of its torque range: not proportional to
#: the range, as the ``"auto"`` weights assume (joint 2 has ten times the
#: relative noise of joint 3, twenty times that of joints 0 and 1).
FRACTIONS = np.array([0.01, 0.01, 0.2, 0.02])


def _noisy(n_joints, m, seed, fractions):
    robot = load_robot("puma560", n_joints=n_joints)
    X, y = make_inverse_dynamics(robot, m, q_range=np.pi / 4, random_state=seed)
    Xt, yt = make_inverse_dynamics(
        robot, 3000, q_range=np.pi / 4, random_state=seed + 1
    )
    sigma = np.ptp(y, axis=0) * fractions
    rng = np.random.default_rng(seed + 2)
    yn = y + rng.normal(size=y.shape) * sigma
    ytn = yt + rng.normal(size=yt.shape) * sigma
    return X, yn, Xt, yt, ytn, sigma


def _scores(model, Xt, yt, ytn):
    mu, sd = model.predict(Xt, return_std=True)
    nmse = np.mean((mu - yt) ** 2, axis=0) / np.var(yt, axis=0)
    coverage = np.mean(np.abs(ytn - mu) <= 1.959964 * sd, axis=0)
    return nmse, coverage


def _count_calls(monkeypatch, module, name):
    """Wrap ``module.name`` so that each call appends to the returned list."""
    calls, fn = [], getattr(module, name)

    def counted(*args, **kwargs):
        calls.append(1)
        return fn(*args, **kwargs)

    monkeypatch.setattr(module, name, counted)
    return calls


@pytest.fixture(scope="module")
def heteroscedastic():
    """4-joint PUMA, 1500 samples on +-45 degrees, noise of FRACTIONS; the
    two fits ("auto" and "noise")."""
    X, y, Xt, yt, ytn, sigma = _noisy(4, 1500, 0, FRACTIONS)
    kw = dict(structure="lagrangian", estimation="bayesian")
    auto = KBMInverseDynamics(**kw).fit(X, y)
    noise = KBMInverseDynamics(**kw, output_weights="noise").fit(X, y)
    return X, y, Xt, yt, ytn, sigma, auto, noise


def test_the_noise_of_each_joint_is_learned_and_the_intervals_hold(heteroscedastic):
    """The learned noise of each joint is the one put in (to 5 %), the 95 %
    intervals cover 94-96 % of 3000 noisy test torques on every joint, and the
    torques are closer to the truth than with the range weights, which
    misjudge the noise by 2-5x and cover 68 % of joint 2."""
    X, y, Xt, yt, ytn, sigma, auto, noise = heteroscedastic
    assert_allclose(noise.noise_std_, sigma, rtol=0.05)
    nmse_n, cov_n = _scores(noise, Xt, yt, ytn)
    assert np.all((cov_n > 0.935) & (cov_n < 0.965)), cov_n
    nmse_a, cov_a = _scores(auto, Xt, yt, ytn)
    # the range weights get the noise wrong: these are what "noise" fixes
    assert np.max(np.abs(np.log(auto.noise_std_ / sigma))) > np.log(2.0)
    assert cov_a.min() < 0.8
    assert nmse_n.mean() < 0.5 * nmse_a.mean(), (nmse_n, nmse_a)
    assert 1 <= noise.n_noise_rounds_ <= noise_module.NOISE_MAX_ROUNDS
    assert not hasattr(auto, "n_noise_rounds_")


def test_the_weights_are_the_fixed_point_of_the_per_joint_evidence(
    heteroscedastic, monkeypatch
):
    """MacKay's update of a noise precision per joint holds at the end, from
    the public predictions over all the training samples: with ``gamma_j`` the
    part of joint j's predictive variance that is not noise,
    ``(m - gamma_j) / rss_j = 1 / noise_std_j^2`` (to 2 NOISE_TOL: weights
    settled within NOISE_TOL, squared). The joints' ``gamma_j`` add up to the
    posterior's own ``sum_k 1 - lambda_k Sigma_kk`` (to rounding: both are
    ``tr(Sigma beta Phi^T W Phi)``)."""
    X, y, *_, noise = heteroscedastic
    mu, sd = noise.predict(X, return_std=True)
    rss = np.sum((y - mu) ** 2, axis=0)
    gamma_j = np.sum(sd**2 / noise.noise_std_**2 - 1.0, axis=0)
    beta_j = (X.shape[0] - gamma_j) / rss
    assert_allclose(beta_j * noise.noise_std_**2, 1.0, rtol=2 * NOISE_TOL)
    # and the package's own update (gamma_j from LEVERAGE_SAMPLES) agrees
    assert_allclose(
        joint_noise_weights(noise, X, y), noise.output_weights_, rtol=NOISE_TOL
    )
    post = noise._posterior[0]
    lam = noise.lambda_[noise.groups_[post.active]]
    gamma = np.sum(1.0 - lam * np.diag(post.covariance()))
    assert gamma_j.min() > 0
    assert_allclose(gamma_j.sum(), gamma, rtol=1e-8)
    # gamma_j from a subset of the samples, as the refits use, is close to it
    monkeypatch.setattr(noise_module, "LEVERAGE_SAMPLES", 300)
    assert_allclose(joint_noise_weights(noise, X, y), noise.output_weights_, rtol=0.03)


def test_noise_free_torques_stay_exact():
    """On noise-free torques the residuals are rounding: the range weights
    are kept (no refit, no warning) and the fit stays exact."""
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 300, random_state=4)
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=5)
    model = KBMInverseDynamics(
        structure="lagrangian", estimation="bayesian", output_weights="noise"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        model.fit(X, y)
    assert_allclose(model.predict(Xt), yt, atol=1e-8 * np.abs(yt).max())
    auto = np.ptp(y, axis=0).max() / np.ptp(y, axis=0)
    assert_allclose(model.output_weights_, auto)
    assert model.n_noise_rounds_ == 0


def test_the_wide_fit_refits_from_its_candidates(monkeypatch):
    """On the two-stage path of wide designs (lowered to 3 joints), the
    refits skip the screening: it runs for the first fit only, and the noise
    per joint is still the one put in (to 10 %)."""
    monkeypatch.setattr(fit_module, "wide_params", lambda: 50)
    monkeypatch.setattr(wide_module, "SCREEN_ROWS", 300)
    calls = _count_calls(monkeypatch, wide_module, "_screen")
    X, y, *_, sigma = _noisy(3, 600, 6, FRACTIONS[:3])
    model = KBMInverseDynamics(
        structure="lagrangian", estimation="bayesian", output_weights="noise"
    ).fit(X, y)
    assert model.n_noise_rounds_ >= 1
    assert len(calls) == wide_module.WIDE_ROUNDS
    assert_allclose(model.noise_std_, sigma, rtol=0.1)


def test_noise_weights_say_what_they_need():
    X, y, *_ = _noisy(2, 50, 8, FRACTIONS[:2])
    ridge = KBMInverseDynamics(structure="lagrangian", output_weights="noise")
    with pytest.raises(ValueError, match="needs estimation='bayesian'"):
        ridge.fit(X, y)
    bayes = KBMInverseDynamics(
        structure="lagrangian", estimation="bayesian", output_weights="noise"
    )
    with pytest.raises(ValueError, match="needs all the samples at hand"):
        bayes.fit_batches([(X, y)])
    # the weights of a fit on all the samples can be given to the batches
    fitted = bayes.fit(X, y)
    again = KBMInverseDynamics(
        structure="lagrangian",
        estimation="bayesian",
        output_weights=fitted.output_weights_,
    ).fit_batches([(X[:25], y[:25]), (X[25:], y[25:])])
    assert_allclose(again.output_weights_, fitted.output_weights_)
    # the paper structure has a noise precision per joint already
    paper = KBMInverseDynamics(estimation="bayesian", output_weights="noise").fit(X, y)
    assert_allclose(paper.noise_std_, 1.0 / np.sqrt(paper.alpha_))
    assert not hasattr(paper, "n_noise_rounds_")


def test_weights_that_have_not_settled_are_reported(monkeypatch):
    """With no refit allowed, the weights of the first fit are kept and the
    fit warns by how much the noise weights would still move."""
    monkeypatch.setattr(noise_module, "NOISE_MAX_ROUNDS", 0)
    X, y, *_ = _noisy(2, 200, 9, FRACTIONS[:2] * [1.0, 20.0])
    model = KBMInverseDynamics(
        structure="lagrangian", estimation="bayesian", output_weights="noise"
    )
    with pytest.warns(ConvergenceWarning, match=r"still moved by \d+\.\d%"):
        model.fit(X, y)
    assert model.n_noise_rounds_ == 0
    auto = np.ptp(y, axis=0).max() / np.ptp(y, axis=0)
    assert_allclose(model.output_weights_, auto)


def test_the_inertia_is_made_positive_definite_once_on_the_final_model(monkeypatch):
    """The refits of the noise weights skip the positive-inertia step (at 7
    joints its check costs as much as a refit); it runs once, on the model the
    fit returns, whose ``M(q)`` is then positive definite on 20,000 random
    angles of the torus (eigenvalues, an independent check) though the same
    fit unconstrained is not."""
    import sklearn_kbm._physical as physical

    robot = load_robot("panda", n_joints=4)
    X, y = make_inverse_dynamics(robot, 500, q_range=np.pi / 4, random_state=10)
    rng = np.random.default_rng(11)
    y = y + rng.normal(size=y.shape) * np.ptp(y, axis=0) * [0.02, 0.02, 0.1, 0.05]
    calls = _count_calls(monkeypatch, physical, "project")
    kw = dict(structure="lagrangian", estimation="bayesian", output_weights="noise")
    model = KBMInverseDynamics(**kw).fit(X, y)
    assert model.n_noise_rounds_ >= 1
    assert len(calls) == 1
    q = rng.uniform(-np.pi, np.pi, size=(20000, 4))
    assert np.linalg.eigvalsh(model.inertia_matrix(q)).min() > 0
    off = KBMInverseDynamics(**kw, positive_inertia="off").fit(X, y)
    assert len(calls) == 1 and off.inertia_certificate_ is None
    assert np.linalg.eigvalsh(off.inertia_matrix(q)).min() < 0
    # the noise weights are the unconstrained posterior's: the same in both
    assert_allclose(model.output_weights_, off.output_weights_)
