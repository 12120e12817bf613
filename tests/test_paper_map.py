"""The map from Lagrangian parameters to the paper's structure, against the
Lagrangian regressor."""

import numpy as np
import pytest
from _evaluator_checks import assert_evaluator_equals as _assert_equals

from sklearn_kbm import (
    TorqueEvaluator,
)


@pytest.mark.parametrize("n", [2, 4, 6])
def test_lagrangian_to_paper_equals_the_regressor(n):
    """The exact index-arithmetic map of the Lagrangian parameters onto the
    paper's columns, against the Lagrangian regressor itself (random
    parameters with friction, random inputs); and the evaluator, which skips
    the structural zeros, against the dense product."""
    from sklearn_kbm import InverseDynamicsFeatures
    from sklearn_kbm._lagrangian import LagrangianLayout, lagrangian_regressor
    from sklearn_kbm._paper_map import lagrangian_to_paper

    rng = np.random.default_rng(n)
    terms = ("inertia", "coriolis", "gravity", "viscous", "coulomb")
    layout = LagrangianLayout(n, friction=("viscous", "coulomb"))
    theta = rng.standard_normal(layout.n_params)
    X = np.hstack([rng.uniform(-4, 4, (40, n)), rng.uniform(-2, 2, (40, 2 * n))])
    X[:4, n : 2 * n] = 0.0
    q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
    center = rng.uniform(-1, 1, n)
    Y = lagrangian_regressor(
        q, qd, qdd, layout, basis="fourier", gamma=0.5, center=center, terms=terms
    )
    ref = Y @ theta
    W = lagrangian_to_paper(theta, layout, terms)
    B = InverseDynamicsFeatures(basis="fourier", terms=terms, center=center).fit(X)
    scale = np.abs(ref).max()
    np.testing.assert_allclose(B.transform(X) @ W.T, ref, rtol=0, atol=1e-12 * scale)
    ev = TorqueEvaluator._from_arrays(W, n_joints=n, terms=terms, center=center)
    assert (ev._groups is not None) == (n == 6)  # 6 joints: zeros worth skipping
    _assert_equals(ev, X, ref, n)
