"""Model files written by sklearn_kbm 0.1.0 (``tests/data/make_models_0_1_0.py``,
run on main 76e144a) still load, and predict what 0.1.0 predicted."""

import pickle
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data" / "models_0_1_0"


def _check(models):
    expected = np.load(DATA / "expected.npz")
    assert len(models) == 6
    for i, model in enumerate(models):
        X = expected[f"X{i}"]
        # the same coefficients to rounding (not bit for bit: another numpy
        # or BLAS build may sum in another order, 2.5e-15 relative measured)
        y = expected[f"y{i}"]
        np.testing.assert_allclose(
            model.predict(X), y, rtol=1e-12, atol=1e-12 * np.abs(y).max()
        )
        if f"std{i}" in expected:
            std = model.predict(X, return_std=True)[1]
            np.testing.assert_allclose(std, expected[f"std{i}"], rtol=1e-12)


def test_pickle_of_0_1_0_loads_and_predicts_the_same():
    with open(DATA / "models.pkl", "rb") as f:
        _check(pickle.load(f))


def test_skops_file_of_0_1_0_loads_and_predicts_the_same():
    pytest.importorskip("skops.io")
    from sklearn_kbm.io import load

    _check(load(DATA / "models.skops"))


def test_evaluator_pickles_of_0_1_0_load_and_compute_the_same():
    """Evaluators of 0.1.0 (built by its fast_predictor / adaptive_predictor,
    the RLS one after three steps) load from their old module paths and
    compute what they computed; the RLS one keeps adapting."""
    expected = np.load(DATA / "evaluators.npz")
    with open(DATA / "evaluators.pkl", "rb") as f:
        evaluators = pickle.load(f)
    X = expected["X"]
    for name in ("torque", "lagrangian", "rls"):
        np.testing.assert_allclose(
            evaluators[name].predict_rows(X), expected[name], rtol=0, atol=1e-12
        )
    np.testing.assert_allclose(
        evaluators["position"].predict_rows(expected["Q"]),
        expected["position"],
        rtol=0,
        atol=1e-12,
    )
    rls = evaluators["rls"]
    x = X[5]
    before = rls(x[:3], x[3:6], x[6:]).copy()
    rls.rls_step(x[:3], x[3:6], x[6:], before + 1.0)
    assert np.abs(rls(x[:3], x[3:6], x[6:]) - before).max() > 1e-3
