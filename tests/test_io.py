"""Safe model files: the skops round trip, and refusal of untrusted content."""

import numpy as np
import pytest

skops_io = pytest.importorskip("skops.io")

from sklearn.pipeline import make_pipeline  # noqa: E402

from sklearn_kbm import (  # noqa: E402
    BezierFeatures,
    KBMForwardKinematics,
    KBMInverseDynamics,
)
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics  # noqa: E402
from sklearn_kbm.io import dump, load  # noqa: E402


class Payload:  # stands for any type a malicious file could carry
    pass


@pytest.mark.parametrize("structure", ["paper", "lagrangian"])
@pytest.mark.parametrize("estimation", ["ridge", "bayesian", "sparse"])
def test_round_trip_predicts_identically(structure, estimation, tmp_path):
    robot = load_robot("puma560", n_joints=2)
    X, y = make_inverse_dynamics(robot, 120, noise=0.01, random_state=0)
    model = KBMInverseDynamics(
        structure=structure, estimation=estimation, friction=True
    ).fit(X, y)
    model._column_layout()  # the cached layout travels too
    dump(model, tmp_path / "m.skops")
    back = load(tmp_path / "m.skops")
    assert np.array_equal(back.predict(X), model.predict(X))
    if estimation == "bayesian":
        assert np.array_equal(
            back.predict(X, return_std=True)[1], model.predict(X, return_std=True)[1]
        )


def test_pipeline_and_fk(tmp_path):
    Q = np.random.default_rng(0).uniform(-2, 2, size=(40, 2))
    y = np.c_[np.cos(Q[:, 0]), np.sin(Q.sum(1))]
    fk = KBMForwardKinematics(estimation="bayesian").fit(Q, y)
    dump(fk, tmp_path / "fk.skops")
    assert np.array_equal(load(tmp_path / "fk.skops").predict(Q), fk.predict(Q))
    from sklearn.linear_model import Ridge

    pipe = make_pipeline(BezierFeatures(), Ridge(alpha=1e-6)).fit(Q, y)
    dump(pipe, tmp_path / "p.skops")
    assert np.array_equal(load(tmp_path / "p.skops").predict(Q), pipe.predict(Q))


def test_untrusted_content_is_refused(tmp_path):
    model = KBMForwardKinematics().fit(np.array([[0.1], [0.5], [1.0]]), [1.0, 2, 3])
    model.extra_ = Payload()
    dump(model, tmp_path / "bad.skops")
    with pytest.raises(skops_io.exceptions.UntrustedTypesFoundException):
        load(tmp_path / "bad.skops")
    # and skops itself refuses the package's types unless they are listed
    good = KBMForwardKinematics().fit(np.array([[0.1], [0.5], [1.0]]), [1.0, 2, 3])
    dump(good, tmp_path / "good.skops")
    with pytest.raises(skops_io.exceptions.UntrustedTypesFoundException):
        skops_io.load(tmp_path / "good.skops")


def test_semiparametric_model_round_trip(tmp_path):
    """A rigid-body identification plus a KBM residual (it holds a Pinocchio
    model) saves and loads, and predicts identically, with its std."""
    from sklearn_kbm import SemiParametricRegressor
    from sklearn_kbm.baselines import RigidBodyRegressor

    arm = load_robot("puma560", n_joints=2, friction=True)
    X, y = make_inverse_dynamics(arm, 200, noise=0.01, random_state=0)
    model = SemiParametricRegressor(RigidBodyRegressor(robot=arm)).fit(X, y)
    dump(model, tmp_path / "semi.skops")
    back = load(tmp_path / "semi.skops")
    for a, b in zip(
        back.predict(X, return_std=True), model.predict(X, return_std=True)
    ):
        assert np.array_equal(a, b)


def test_factored_chain_round_trip(tmp_path):
    from sklearn_kbm import KBMChainDynamics

    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 120, random_state=0)
    model = KBMChainDynamics(friction=True, random_state=0).fit(X, y)
    path = tmp_path / "chain.skops"
    dump(model, path)
    back = load(path)
    Xt, _ = make_inverse_dynamics(robot, 30, random_state=1)
    np.testing.assert_array_equal(back.predict(Xt), model.predict(Xt))
    mean, std = back.predict(Xt, return_std=True)
    np.testing.assert_array_equal(std, model.predict(Xt, return_std=True)[1])


def _public_estimators():
    """Every public estimator of the package, with data it fits in a second:
    (estimator, X, y, method)."""
    from sklearn_kbm import (
        InverseDynamicsFeatures,
        KBMChainDynamics,
        SemiParametricRegressor,
    )
    from sklearn_kbm.baselines import (
        ARDGaussianProcessRegressor,
        LWPRRegressor,
        RigidBodyRegressor,
        make_gpr,
    )
    from sklearn_kbm.datasets import make_forward_kinematics

    robot = load_robot("ur5", n_joints=2)
    X, y = make_inverse_dynamics(robot, 60, random_state=0)
    Q, P = make_forward_kinematics(robot, 40, random_state=0)
    rigid = RigidBodyRegressor(robot=robot)
    return {
        "BezierFeatures": (BezierFeatures(), Q, None, "transform"),
        "InverseDynamicsFeatures": (InverseDynamicsFeatures(), X, None, "transform"),
        "KBMForwardKinematics": (KBMForwardKinematics(), Q, P, "predict"),
        "KBMInverseDynamics": (KBMInverseDynamics(), X, y, "predict"),
        "KBMChainDynamics": (
            KBMChainDynamics(n_starts=2, random_state=0),
            X,
            y,
            "predict",
        ),
        "SemiParametricRegressor": (SemiParametricRegressor(rigid), X, y, "predict"),
        "RigidBodyRegressor": (rigid, X, y, "predict"),
        "ARDGaussianProcessRegressor": (
            ARDGaussianProcessRegressor(),
            X[:30],
            y[:30, 0],
            "predict",
        ),
        "PerOutputRegressor (make_gpr)": (
            make_gpr(6, per_output=True),
            X[:30],
            y[:30],
            "predict",
        ),
        "LWPRRegressor": (LWPRRegressor(n_epochs=1, random_state=0), X, y, "predict"),
        "DeLaNRegressor": (_delan(), X, y, "predict"),
    }


def _delan():
    """DeLaNRegressor, small and short; None (the case skipped) without JAX."""
    import importlib.util

    if importlib.util.find_spec("jax") is None:
        return None
    from sklearn_kbm.baselines import DeLaNRegressor

    return DeLaNRegressor(n_units=4, max_epochs=2, friction=True, random_state=0)


@pytest.mark.parametrize("name", list(_public_estimators()))
def test_every_public_estimator_round_trips(name, tmp_path):
    """Each public estimator, fitted, saved by ``io.dump`` and read back by
    ``io.load`` (only trusted types), gives the same outputs bit for bit."""
    estimator, X, y, method = _public_estimators()[name]
    if estimator is None:
        pytest.skip(f"{name} needs an optional dependency (jax)")
    estimator.fit(X, y)
    path = tmp_path / "model.skops"
    dump(estimator, path)
    again = load(path)
    assert type(again) is type(estimator)
    np.testing.assert_array_equal(
        getattr(again, method)(X[:10]), getattr(estimator, method)(X[:10])
    )
