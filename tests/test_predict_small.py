"""``predict`` of a few samples: the cached control-rate evaluator, with the
validation of every other ``predict``.

The truth is the design itself (the structure's ``predict``, which builds the
features), and scikit-learn's ``validate_data`` for the errors."""

import copy
import pickle
import threading

import numpy as np
import pytest
import sklearn
from sklearn.utils.validation import validate_data

from sklearn_kbm import KBMForwardKinematics, KBMInverseDynamics
from sklearn_kbm._base import SMALL_BATCH_ROWS
from sklearn_kbm.datasets import load_robot, make_inverse_dynamics


def _by_design(model, X):
    out = model._structure.predict(np.asarray(X, dtype=float), model.coef_)
    return out[:, 0] if model._y_1d else out


def _dynamics(n, structure, estimation="ridge", friction=True):
    robot = load_robot("puma560", n_joints=n, friction=friction)
    # 5 joints: 200 samples, an under-determined fit (its minimum-norm
    # coefficients are as generic as any for this check of the evaluator
    # against the design, and LAPACK's SVD of 1000 rows is quick)
    X, y = make_inverse_dynamics(robot, 400 if n < 5 else 200, random_state=0)
    model = KBMInverseDynamics(
        structure=structure, friction=friction, estimation=estimation
    ).fit(X, y)
    Xt, _ = make_inverse_dynamics(robot, 40, random_state=1)
    return model, Xt


CASES = [
    (1, "paper", "ridge"),
    (3, "paper", "bayesian"),
    (3, "lagrangian", "ridge"),
    (4, "lagrangian", "sparse"),
    pytest.param(5, "lagrangian", "ridge", marks=pytest.mark.slow),  # 25 s
]


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("n, structure, estimation", CASES)
def test_small_batches_equal_the_design(n, structure, estimation):
    model, Xt = _dynamics(n, structure, estimation)
    ref = _by_design(model, Xt)
    scale = np.abs(ref).max()
    for k in (1, 5, SMALL_BATCH_ROWS):
        np.testing.assert_allclose(
            model.predict(Xt[:k]), ref[:k], rtol=0, atol=1e-11 * scale
        )
    # every row alone, as a control loop calls it
    one = np.array([model.predict(x[None])[0] for x in Xt])
    np.testing.assert_allclose(one, ref, rtol=0, atol=1e-11 * scale)
    if estimation == "bayesian":  # the std of a small batch: the design's
        # (to rounding: BLAS blocks a 3-row and a 40-row product differently)
        std = model.predict(Xt[:3], return_std=True)[1]
        full = model.predict(Xt, return_std=True)[1][:3]
        np.testing.assert_allclose(std, full, rtol=1e-13, atol=0)


@pytest.mark.parametrize("degree", [2, 4])
def test_small_batches_of_forward_kinematics(degree):
    rng = np.random.default_rng(0)
    Q = rng.uniform(-2, 2, size=(200, 3))
    P = np.c_[np.cos(Q[:, 0]) + np.cos(Q.sum(1)), np.sin(Q[:, 1] - Q[:, 2])]
    model = KBMForwardKinematics(degree=degree).fit(Q, P)
    Qt = rng.uniform(-3, 3, size=(20, 3))
    ref = _by_design(model, Qt)
    np.testing.assert_allclose(model.predict(Qt[:1]), ref[:1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(model.predict(Qt[:7]), ref[:7], rtol=0, atol=1e-12)
    one_d = KBMForwardKinematics().fit(Q, P[:, 0])  # 1-D targets stay 1-D
    assert one_d.predict(Qt[:1]).shape == (1,)
    np.testing.assert_allclose(
        one_d.predict(Qt[:3]), _by_design(one_d, Qt[:3]), rtol=0, atol=1e-12
    )


def test_the_cached_evaluator_follows_the_coefficients():
    """partial_fit, a refit and an in-place change of coef_ all change what a
    small batch predicts, as they change the design's predictions."""
    model, Xt = _dynamics(3, "lagrangian", friction=False)
    robot = load_robot("puma560", n_joints=3, payload=dict(mass=1.0, com=[0, 0, 0.1]))
    X2, y2 = make_inverse_dynamics(robot, 50, random_state=2)
    before = model.predict(Xt[:2])
    model.partial_fit(X2, y2)
    after = model.predict(Xt[:2])
    assert np.abs(after - before).max() > 1e-3
    np.testing.assert_allclose(after, _by_design(model, Xt[:2]), atol=1e-10)
    model.coef_ *= 2.0  # in place: the same array object
    np.testing.assert_allclose(model.predict(Xt[:2]), 2.0 * after, atol=1e-10)
    model.fit(
        X2[:40].repeat(10, axis=0) + 0.01 * np.arange(400)[:, None],
        y2[:40].repeat(10, axis=0),
    )
    np.testing.assert_allclose(
        model.predict(Xt[:2]), _by_design(model, Xt[:2]), atol=1e-8
    )


def test_cache_is_not_saved_and_copies_predict_the_same():
    model, Xt = _dynamics(3, "paper", friction=False)
    ref = model.predict(Xt[:1])
    assert "_small_batch" in model.__dict__
    back = pickle.loads(pickle.dumps(model))
    assert "_small_batch" not in back.__dict__
    np.testing.assert_array_equal(back.predict(Xt[:1]), ref)
    np.testing.assert_array_equal(copy.deepcopy(model).predict(Xt[:1]), ref)


def test_threads_share_the_cached_evaluator_safely():
    model, Xt = _dynamics(3, "lagrangian")
    Xt = np.repeat(Xt, 10, axis=0)
    ref = _by_design(model, Xt)
    out = np.zeros_like(ref)

    def work(rows):
        for i in rows:
            out[i] = model.predict(Xt[i : i + 1])[0]

    threads = [
        threading.Thread(target=work, args=(range(k, len(Xt), 4),)) for k in range(4)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-10 * np.abs(ref).max())


def _error(fn, *args, **kwargs):
    with pytest.raises(Exception) as info:
        fn(*args, **kwargs)
    return type(info.value), str(info.value)


@pytest.mark.parametrize(
    "bad",
    ["nan", "inf", "columns", "empty", "3d", "object"],
)
def test_small_inputs_are_validated_as_by_validate_data(bad):
    """The fast path accepts only what validate_data would pass through; any
    other small input raises exactly validate_data's error."""
    model, Xt = _dynamics(2, "lagrangian", friction=False)
    X = Xt[:2].copy()
    if bad == "nan":
        X[1, 0] = np.nan
    elif bad == "inf":
        X[0, 3] = np.inf
    elif bad == "columns":
        X = X[:, :5]
    elif bad == "empty":
        X = X[:0]
    elif bad == "3d":
        X = X[None]
    else:
        X = X.astype(object)
        X[0, 0] = "a"
    expected = _error(validate_data, model, X, reset=False, dtype=np.float64)
    assert _error(model.predict, X) == expected


def test_small_inputs_that_validate_data_converts():
    model, Xt = _dynamics(2, "paper", friction=False)
    ref = _by_design(model, Xt[:3])
    for X in (
        Xt[:3].tolist(),
        np.asfortranarray(Xt[:3]),
        np.hstack([Xt[:3], Xt[:3]])[:, : Xt.shape[1]],  # a strided view
    ):
        np.testing.assert_allclose(model.predict(X), ref, rtol=0, atol=1e-10)
    X32 = Xt[:3].astype(np.float32)
    np.testing.assert_allclose(
        model.predict(X32), _by_design(model, X32.astype(float)), atol=1e-10
    )
    with sklearn.config_context(assume_finite=True):  # no finiteness check
        X = Xt[:2].copy()
        X[0, 0] = np.nan
        assert np.isnan(model.predict(X)[0]).all()


def test_feature_names_take_the_full_path():
    pd = pytest.importorskip("pandas")
    model, Xt = _dynamics(2, "lagrangian", friction=False)
    cols = [f"c{i}" for i in range(Xt.shape[1])]
    X, y = make_inverse_dynamics(load_robot("puma560", n_joints=2), 200, random_state=0)
    named = KBMInverseDynamics(structure="lagrangian").fit(
        pd.DataFrame(X, columns=cols), y
    )
    with pytest.warns(UserWarning, match="feature names"):
        named.predict(Xt[:1])
    np.testing.assert_allclose(
        named.predict(pd.DataFrame(Xt[:1], columns=cols)),
        _by_design(named, Xt[:1]),
        atol=1e-10,
    )
