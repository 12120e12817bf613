"""Property-based tests of the public API (hypothesis).

Any finite input of a valid shape gives finite output of the documented shape
(or a documented warning); NaN/inf, wrong widths, empty, 1-D or object arrays
and parameters out of range give a ValueError naming the problem. The number
of inputs tried is reported at the end of the test run.
"""

import warnings
from collections import Counter

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402
from sklearn.utils._param_validation import InvalidParameterError  # noqa: E402

from sklearn_kbm import (  # noqa: E402
    BezierFeatures,
    InverseDynamicsFeatures,
    KBMForwardKinematics,
    KBMInverseDynamics,
)

TRIED = Counter()
SETTINGS = settings(max_examples=25, deadline=None, derandomize=True)
angles = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
bad_values = st.sampled_from([np.nan, np.inf, -np.inf])


def _matrix(rows, cols, elements=angles):
    return hnp.arrays(np.float64, st.tuples(rows, cols), elements=elements)


@SETTINGS
@given(
    X=_matrix(st.integers(1, 30), st.integers(1, 3)),
    degree=st.sampled_from([2, 4]),
    gamma=st.floats(-0.99, 0.99).filter(lambda g: abs(g) > 0.01),
    basis=st.sampled_from(["bezier", "fourier"]),
)
def test_bezier_features_shape_and_finiteness(X, degree, gamma, basis):
    TRIED["BezierFeatures"] += 1
    F = BezierFeatures(degree=degree, gamma=gamma, basis=basis).fit_transform(X)
    assert F.shape == (X.shape[0], (degree + 1) ** X.shape[1])
    assert np.all(np.isfinite(F))
    if basis == "bezier":  # partition of unity
        assert np.allclose(F.sum(axis=1), 1.0, atol=1e-8 * np.abs(F).max())


@SETTINGS
@given(
    n=st.integers(1, 3),
    m=st.integers(1, 20),
    data=st.data(),
    terms=st.sets(
        st.sampled_from(["inertia", "coriolis", "gravity", "viscous", "coulomb"]),
        min_size=1,
    ),
)
def test_inverse_dynamics_features_shape(n, m, data, terms):
    TRIED["InverseDynamicsFeatures"] += 1
    X = data.draw(_matrix(st.just(m), st.just(3 * n)))
    f = InverseDynamicsFeatures(terms=tuple(terms)).fit(X)
    B = f.transform(X)
    assert B.shape == (m, f.n_output_features_)
    assert np.all(np.isfinite(B))
    assert len(f.get_feature_names_out()) == B.shape[1]


@SETTINGS
@given(
    n=st.integers(1, 2),
    m=st.integers(2, 40),
    data=st.data(),
    estimation=st.sampled_from(["ridge", "bayesian", "sparse"]),
    structure=st.sampled_from(["paper", "lagrangian"]),
)
def test_inverse_dynamics_finite_predictions(n, m, data, estimation, structure):
    TRIED["KBMInverseDynamics"] += 1
    X = data.draw(_matrix(st.just(m), st.just(3 * n), st.floats(-3, 3)))
    y = data.draw(_matrix(st.just(m), st.just(n), st.floats(-50, 50)))
    model = KBMInverseDynamics(structure=structure, estimation=estimation)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # documented: few samples
        model.fit(X, y)
    pred = model.predict(X)
    assert pred.shape == (m, n) and np.all(np.isfinite(pred))
    if estimation == "bayesian":
        std = model.predict(X, return_std=True)[1]
        assert std.shape == (m, n) and np.all(np.isfinite(std) & (std > 0))


@SETTINGS
@given(
    n=st.integers(1, 3),
    m=st.integers(2, 40),
    k=st.integers(1, 3),
    data=st.data(),
    estimation=st.sampled_from(["ridge", "bayesian", "sparse"]),
)
def test_forward_kinematics_finite_predictions(n, m, k, data, estimation):
    TRIED["KBMForwardKinematics"] += 1
    Q = data.draw(_matrix(st.just(m), st.just(n)))
    y = data.draw(_matrix(st.just(m), st.just(k), st.floats(-5, 5)))
    model = KBMForwardKinematics(estimation=estimation)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        model.fit(Q, y)
    pred = model.predict(Q)
    assert pred.shape == (m, k) and np.all(np.isfinite(pred))
    assert model.jacobian(Q).shape == (m, k, n)


@SETTINGS
@given(
    bad=bad_values,
    where=st.integers(0, 11),
    estimator=st.sampled_from(
        [
            BezierFeatures(),
            InverseDynamicsFeatures(),
            KBMForwardKinematics(),
            KBMInverseDynamics(estimation="bayesian"),
            KBMInverseDynamics(structure="lagrangian", estimation="sparse"),
        ]
    ),
)
def test_non_finite_input_is_refused(bad, where, estimator):
    TRIED["non-finite input"] += 1
    X = np.random.default_rng(where).uniform(-1, 1, size=(10, 6))
    X.flat[where] = bad
    y = np.zeros((10, 2))
    with pytest.raises(ValueError, match="NaN|infinity"):
        estimator.fit(X, y)


@SETTINGS
@given(
    case=st.sampled_from(["empty", "1-D", "object", "width"]),
    estimator=st.sampled_from(
        [
            InverseDynamicsFeatures(),
            KBMInverseDynamics(),
            KBMInverseDynamics(structure="lagrangian"),
        ]
    ),
)
def test_malformed_input_is_refused(case, estimator):
    TRIED["malformed input"] += 1
    if case == "empty":
        X, match = np.zeros((0, 6)), "0 sample"
    elif case == "1-D":
        X, match = np.zeros(6), "2D array"
    elif case == "object":
        X, match = np.array([["a"] * 6] * 3, dtype=object), "could not convert|dtype"
    else:
        X, match = np.zeros((3, 7)), "7 columns"
    with pytest.raises(ValueError, match=match):
        estimator.fit(X, np.zeros((len(X), 2)))


@SETTINGS
@given(
    param=st.sampled_from(
        [
            ("gamma", 1.5),
            ("gamma", 0.0),
            ("estimation", "lasso"),
            ("max_iter", 0),
            ("tol", -1.0),
            ("max_terms", 0),
            ("criterion", "hqic"),
            ("prior_groups", "colour"),
            ("alpha", -1.0),
        ]
    ),
    cls=st.sampled_from([KBMForwardKinematics, KBMInverseDynamics]),
)
def test_parameters_out_of_range_are_refused(param, cls):
    TRIED["parameters out of range"] += 1
    name, value = param
    X = np.random.default_rng(0).uniform(-1, 1, size=(30, 3))
    y = np.zeros((30, 1))
    with pytest.raises((ValueError, InvalidParameterError), match=name):
        cls(**{name: value}).fit(X, y)


@pytest.mark.parametrize("degree", [3, 1, 6])
def test_degree_other_than_2_or_4_is_refused(degree):
    """The bases exist for degree 2 and 4 only: any other degree is refused
    by the parameter check (naming it), before any basis is built."""
    from sklearn_kbm import BezierFeatures

    X = np.random.default_rng(0).uniform(-1, 1, size=(30, 3))
    for est in (KBMForwardKinematics(degree=degree), BezierFeatures(degree=degree)):
        with pytest.raises(InvalidParameterError, match="degree"):
            est.fit(X, np.zeros((30, 1)))


def test_report_inputs_tried(request):
    """Runs last in this module: prints (and checks) how many inputs were tried."""
    total = sum(TRIED.values())
    report = ", ".join(f"{k}: {v}" for k, v in sorted(TRIED.items()))
    request.config._kbm_property_report = (
        f"property-based inputs tried: {total} ({report})"
    )
    print(request.config._kbm_property_report)
    assert total >= 100
