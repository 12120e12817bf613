"""Checks shared by the evaluator tests (not a test module)."""

import numpy as np


def assert_evaluator_equals(ev, X, ref, n):
    """The evaluator, one sample at a time and by predict_rows, equals ``ref``
    to 1e-12 of its largest torque."""
    atol = 1e-12 * np.abs(ref).max()
    one = np.array([ev(x[:n], x[n : 2 * n], x[2 * n :]) for x in X])
    np.testing.assert_allclose(one, ref, rtol=0, atol=atol)
    np.testing.assert_allclose(ev.predict_rows(X), ref, rtol=0, atol=atol)
