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
        # bit for bit: the same arithmetic on the same coefficients
        np.testing.assert_array_equal(model.predict(X), expected[f"y{i}"])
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
