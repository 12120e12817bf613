"""Baselines: LWPR against the reference library's published accuracy, GPR,
and the rigid-body oracle against Pinocchio."""

import numpy as np
import pinocchio as pin
import pytest

from sklearn_kbm.baselines import LWPRRegressor, RigidBodyRegressor, make_gpr
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics


def _cross(X):
    return np.maximum.reduce(
        [
            np.exp(-10 * X[:, 0] ** 2),
            np.exp(-50 * X[:, 1] ** 2),
            1.25 * np.exp(-5 * (X**2).sum(1)),
        ]
    )


@pytest.mark.parametrize("n_epochs", [1, pytest.param(3, marks=pytest.mark.slow)])
def test_lwpr_cross_demo_matches_reference_library(n_epochs):
    """LWPR's own 2-D demo: the reference library reaches nMSE ~0.02 on the
    noise-free 41x41 grid after 3 epochs with ~40 receptive fields (one
    epoch here: 0.027 and 44 fields measured; three are marked slow)."""
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (10_000, 2))
    y = _cross(X) + rng.normal(0, 0.1, len(X))
    g = np.linspace(-1, 1, 41)
    G = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    model = LWPRRegressor(
        init_d=50,
        init_alpha=250,
        norm_in=None,
        norm_out=None,
        n_epochs=n_epochs,
        random_state=0,
    ).fit(X, y)
    nmse = np.mean((model.predict(G) - _cross(G)) ** 2) / np.var(_cross(G))
    assert nmse < 0.044
    assert 20 <= model.n_receptive_fields_ <= 80


def test_lwpr_learns_1d_incrementally():
    rng = np.random.default_rng(1)
    X = rng.uniform(-np.pi, np.pi, (3000, 1))
    y = np.sin(2 * X[:, 0])
    Xt = np.linspace(-3, 3, 200)[:, None]
    model = LWPRRegressor(init_d=50, norm_in=None)
    errors = []
    for start in range(0, 3000, 100):  # a stream of batches
        model.partial_fit(X[start : start + 100], y[start : start + 100])
        errors.append(np.sqrt(np.mean((model.predict(Xt) - np.sin(2 * Xt[:, 0])) ** 2)))
    assert errors[-1] < 0.02 and errors[-1] < errors[0] / 2
    assert model.n_samples_seen_ == 3000


def test_lwpr_partial_fit_equals_fit_with_the_same_seed():
    rng = np.random.default_rng(2)
    X = rng.uniform(-1, 1, (400, 2))
    y = np.c_[np.sin(3 * X[:, 0]) * X[:, 1], X[:, 0] ** 2]
    fit = LWPRRegressor(n_epochs=2, random_state=7, meta=True, diag_only=False).fit(
        X, y
    )
    inc = LWPRRegressor(
        meta=True, diag_only=False, norm_in=fit.norm_in_, norm_out=fit.norm_out_
    )
    perm_rng = np.random.RandomState(7)
    for _ in range(2):
        order = perm_rng.permutation(len(X))
        inc.partial_fit(X[order], y[order])
    Xt = rng.uniform(-1, 1, (100, 2))
    assert np.array_equal(inc.predict(Xt), fit.predict(Xt))
    assert inc.n_receptive_fields_ == fit.n_receptive_fields_


@pytest.mark.slow  # about 90 s: the default run stays near 10 minutes
def test_lwpr_full_metric_and_meta_learning_fit():
    rng = np.random.default_rng(3)
    X = rng.uniform(-1, 1, (3000, 2))
    y = np.sin(2 * (X[:, 0] + X[:, 1]))  # oriented along the diagonal
    Xt = rng.uniform(-0.8, 0.8, (300, 2))
    yt = np.sin(2 * (Xt[:, 0] + Xt[:, 1]))
    for kw in (
        dict(diag_only=False),
        dict(meta=True),
        dict(diag_only=False, meta=True),
    ):
        m = LWPRRegressor(init_d=5, n_epochs=3, random_state=0, **kw).fit(X, y)
        assert np.mean((m.predict(Xt) - yt) ** 2) / np.var(yt) < 0.02


def test_lwpr_rejects_nan_and_inf():
    X = np.zeros((5, 2))
    X[2, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        LWPRRegressor().fit(X, np.zeros(5))
    X[2, 1] = np.inf
    with pytest.raises(ValueError, match="infinity"):
        LWPRRegressor().partial_fit(X, np.zeros(5))
    with pytest.raises(ValueError, match="init_d"):
        LWPRRegressor(init_d=np.ones((3, 3))).fit(np.zeros((5, 2)), np.zeros(5))


def test_gpr_learns_hyperparameters_on_torques():
    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 150, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 200, random_state=1)
    gpr = make_gpr(6, n_restarts_optimizer=1, random_state=0).fit(X, y)
    pred = gpr.predict(Xt)
    assert pred.shape == (200, 2)
    assert np.all(1 - np.mean((pred - yt) ** 2, 0) / np.var(yt, 0) > 0.9)
    ls = gpr[-1].kernel_.k1.k2.length_scale
    assert ls.shape == (6,) and not np.allclose(ls, 1.0)


@pytest.mark.parametrize("name", ["puma560", "ur5", "panda", "kinova", "z1"])
def test_rigid_body_oracle_exact_from_a_handful_of_samples(name):
    robot = load_robot(name, n_joints=4 if name != "kinova" else None)
    n = robot.n_joints
    X, y = make_inverse_dynamics(robot, 12, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 200, random_state=1)
    oracle = RigidBodyRegressor(robot=robot).fit(X, y)
    assert oracle.rank_ < oracle.n_params_ == 10 * n  # rank deficient, handled
    assert np.abs(oracle.predict(Xt) - yt).max() < 1e-8 * max(1, np.abs(yt).max())


def test_rigid_body_oracle_with_friction_and_armature():
    robot = load_robot("puma560", n_joints=3, friction=True, armature=True)
    X, y = make_inverse_dynamics(robot, 30, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 200, random_state=1)
    exact = RigidBodyRegressor(robot=robot, friction=True, armature=True).fit(X, y)
    assert np.abs(exact.predict(Xt) - yt).max() < 1e-8
    rigid = RigidBodyRegressor(robot=robot).fit(X, y)
    assert np.abs(rigid.predict(Xt) - yt).max() > 1e-2


def test_rigid_body_oracle_with_friction_at_coupled_motors():
    """Pinocchio's torques plus the friction and rotor inertia of motors
    behind a coupled transmission (motor 3 turns with joints 2 and 3): the
    identification with that transmission is exact to rounding; joint-side
    friction is not; a diagonal transmission spans the joint-side model."""
    robot = load_robot("puma560", n_joints=3)
    R = np.diag([62.6, -107.8, 53.7])
    R[2, 1] = 53.7
    X, y = make_inverse_dynamics(robot, 120, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 200, random_state=1)
    rng = np.random.default_rng(2)
    J, fv, fp, fm = rng.uniform(1e-5, 1e-4, (4, 3)) * [[1], [10], [1e3], [1e3]]

    def motor_side(X, y):
        qd, qdd = X[:, 3:6], X[:, 6:]
        qdm = qd @ R.T
        f = J * (qdd @ R.T) + fv * qdm + fp * (qdm > 0) - fm * (qdm < 0)
        return y + f @ R  # R^T f per sample

    y, yt = motor_side(X, y), motor_side(Xt, yt)
    scale = np.abs(yt).max()
    kw = dict(robot=robot, friction=True, armature=True)
    exact = RigidBodyRegressor(transmission=R, **kw).fit(X, y)
    assert np.abs(exact.predict(Xt) - yt).max() < 1e-9 * scale
    joint = RigidBodyRegressor(**kw).fit(X, y)
    assert np.abs(joint.predict(Xt) - yt).max() > 1e-3 * scale
    diag = RigidBodyRegressor(transmission=np.diag(R), **kw).fit(X, y)
    np.testing.assert_allclose(
        diag.predict(Xt), joint.predict(Xt), rtol=0, atol=1e-9 * scale
    )
    with pytest.raises(ValueError, match="3 finite reduction ratios"):
        RigidBodyRegressor(transmission=[1.0, 2.0], **kw).fit(X, y)


def test_rigid_body_oracle_recovers_the_tool():
    """The identified change is the tool's inertial parameters (2.5 kg at 0.2 m
    along link 4's x axis) projected on the identifiable subspace."""
    base = load_robot("puma560", n_joints=4)
    tool = load_robot("puma560", n_joints=4, payload=dict(mass=2.5, com=[0.2, 0, 0]))
    X, y0 = make_inverse_dynamics(base, 40, random_state=0)
    y1 = tool.inverse_dynamics(X)
    a = RigidBodyRegressor(robot=base).fit(X, y0)
    b = RigidBodyRegressor(robot=base).fit(X, y1)
    frame = base.model.frames[base.model.getFrameId("link4", pin.FrameType.BODY)]
    dpi = np.zeros(40)
    dpi[30:] = frame.placement.act(
        pin.Inertia(2.5, np.array([0.2, 0, 0]), np.zeros((3, 3)))
    ).toDynamicParameters()
    R = a._regressor(X).reshape(-1, 40)
    _, s, Vt = np.linalg.svd(R, full_matrices=False)
    V = Vt[: a.rank_].T
    expected = V @ (V.T @ dpi)
    assert np.abs((b.coef_ - a.coef_) - expected).max() < 1e-8
    # the only parameters that changed are those the tool touches (link 4's)
    assert np.abs(b.predict(X) - a.predict(X) - (y1 - y0)).max() < 1e-9


def test_per_output_gpr_learns_each_joints_kernel_and_beats_the_shared_one():
    # two outputs of very different scale and smoothness: a slow, large one
    # and a fast, small one; a shared kernel must compromise on both
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, size=(120, 2))
    Xt = rng.uniform(-1, 1, size=(300, 2))

    def f(X):
        return np.c_[100 * np.sin(X[:, 0]), 0.01 * np.sin(8 * X[:, 1])]

    y = f(X) + rng.normal(size=(120, 2)) * [1.0, 1e-4]
    per = make_gpr(2, n_restarts_optimizer=1, per_output=True, random_state=0).fit(X, y)
    shared = make_gpr(2, n_restarts_optimizer=1, random_state=0).fit(X, y)
    ls = [e[-1].kernel_.k1.k2.length_scale for e in per.estimators_]
    # joint 1 depends on x0 only (x1's length scale grows), joint 2 on x1 only
    assert ls[0][1] > 5 * ls[0][0] and ls[1][0] > 5 * ls[1][1]
    noise = [e[-1].kernel_.k2.noise_level for e in per.estimators_]
    assert not np.isclose(noise[0], noise[1], rtol=0.5)
    yt = f(Xt)
    nmse = [
        np.mean((m.predict(Xt) - yt) ** 2, 0) / np.var(yt, 0) for m in (per, shared)
    ]
    assert np.all(nmse[0] <= nmse[1]) and np.mean(nmse[0]) < 0.5 * np.mean(nmse[1])
    pred, std = per.predict(Xt, return_std=True)
    assert std.shape == (300, 2) and np.all(std[:, 1] < 1e-2 * std[:, 0])


@pytest.mark.parametrize("n_outputs", [1, 3])
def test_ard_gpr_likelihood_and_gradient_equal_scikit_learns(n_outputs):
    """The O(n^2 d) gradient against scikit-learn's n x n x d one (the
    independent truth), at random hyper-parameters, one and several outputs."""
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    from sklearn_kbm.baselines import ARDGaussianProcessRegressor

    rng = np.random.default_rng(3)
    X = rng.normal(size=(80, 5))
    y = np.sin(X[:, :n_outputs] * [1.0, 2.0, 0.5][:n_outputs]).squeeze()
    y = y + 0.05 * rng.normal(size=y.shape)
    kernel = ConstantKernel(2.0) * RBF([1.0] * 5) + WhiteKernel(1e-2)
    kw = dict(kernel=kernel, optimizer=None, normalize_y=True)
    ref = GaussianProcessRegressor(**kw).fit(X, y)
    fast = ARDGaussianProcessRegressor(**kw).fit(X, y)
    for _ in range(4):
        theta = ref.kernel_.theta + rng.normal(size=7)
        l_ref, g_ref = ref.log_marginal_likelihood(theta, eval_gradient=True)
        l_fast, g_fast = fast.log_marginal_likelihood(theta, eval_gradient=True)
        assert abs(l_fast - l_ref) <= 1e-10 * abs(l_ref)
        assert np.abs(g_fast - g_ref).max() <= 1e-9 * np.abs(g_ref).max()
        assert fast.log_marginal_likelihood(theta) == pytest.approx(l_ref, rel=1e-12)


def test_ard_gpr_fits_what_scikit_learns_fits():
    """Same optimiser, same likelihood: the learned kernel and predictions of
    scikit-learn's GaussianProcessRegressor, and the parent's code for a
    kernel it does not cover (an isotropic RBF)."""
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    from sklearn_kbm.baselines import ARDGaussianProcessRegressor

    rng = np.random.default_rng(4)
    X = rng.uniform(-1, 1, size=(60, 3))
    y = np.sin(3 * X[:, 0]) + 0.3 * X[:, 1] + 0.05 * rng.normal(size=60)
    Xt = rng.uniform(-1, 1, size=(50, 3))
    for kernel in (
        ConstantKernel() * RBF([1.0, 1.0, 1.0]) + WhiteKernel(1e-2),
        ConstantKernel() * RBF(1.0) + WhiteKernel(1e-2),
    ):
        kw = dict(
            kernel=kernel, normalize_y=True, n_restarts_optimizer=1, random_state=0
        )
        ref = GaussianProcessRegressor(**kw).fit(X, y)
        fast = ARDGaussianProcessRegressor(**kw).fit(X, y)
        assert np.allclose(fast.kernel_.theta, ref.kernel_.theta, rtol=1e-5, atol=1e-6)
        p_ref, s_ref = ref.predict(Xt, return_std=True)
        p_fast, s_fast = fast.predict(Xt, return_std=True)
        assert np.allclose(p_fast, p_ref, rtol=1e-5, atol=1e-7)
        assert np.allclose(s_fast, s_ref, rtol=1e-5, atol=1e-7)
    assert isinstance(make_gpr(3)[-1], ARDGaussianProcessRegressor)
