"""LagrangianTorqueEvaluator against the Lagrangian regressor; the forms of
fast_predictor."""

import numpy as np
import pytest
from _evaluator_checks import assert_evaluator_equals as _assert_equals

from sklearn_kbm import (
    KBMInverseDynamics,
    TorqueEvaluator,
)
from sklearn_kbm.datasets import (
    load_robot,
    make_inverse_dynamics,
)

LAGRANGIAN_TERMS = [
    ("inertia", "coriolis", "gravity", "viscous", "coulomb"),
    ("inertia", "gravity"),
    ("coriolis",),
    ("gravity", "viscous"),
]


@pytest.mark.parametrize("n", [3, 4, 5, 6])
@pytest.mark.parametrize("terms", LAGRANGIAN_TERMS, ids=lambda t: "+".join(t))
def test_lagrangian_evaluator_equals_the_regressor(n, terms):
    """The direct evaluator (M and its gradient from the two halves of the
    basis) against the Lagrangian regressor, the definition: random
    parameters with friction, random inputs (qd = 0 included)."""
    from sklearn_kbm import LagrangianTorqueEvaluator
    from sklearn_kbm._lagrangian import LagrangianLayout, lagrangian_regressor

    rng = np.random.default_rng(20 + n)
    layout = LagrangianLayout(n, friction=("viscous", "coulomb"))
    theta = rng.standard_normal(layout.n_params)
    X = np.hstack([rng.uniform(-4, 4, (25, n)), rng.uniform(-2, 2, (25, 2 * n))])
    X[:3, n : 2 * n] = 0.0
    center = rng.uniform(-1, 1, n)
    q, qd, qdd = X[:, :n], X[:, n : 2 * n], X[:, 2 * n :]
    Y = lagrangian_regressor(
        q, qd, qdd, layout, basis="fourier", gamma=0.5, center=center, terms=terms
    )
    ref = Y @ theta
    ev = LagrangianTorqueEvaluator._from_arrays(
        theta, layout=layout, terms=terms, center=center
    )
    _assert_equals(ev, X, ref, n)


def test_fast_predictor_forms():
    """5 joints: "auto" gives the direct Lagrangian evaluator, equal to
    predict and to the folded paper-structure evaluator; the forms that do
    not apply are refused."""
    from sklearn_kbm import LagrangianTorqueEvaluator

    robot = load_robot("ur5", n_joints=5)
    X, y = make_inverse_dynamics(robot, 800, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian", basis="fourier", center=0.2)
    model.fit(X, y)
    rng = np.random.default_rng(1)
    Xt = np.hstack([rng.uniform(-4, 4, (30, 5)), rng.uniform(-3, 3, (30, 10))])
    ev, folded = model.fast_predictor(), model.fast_predictor(form="paper")
    assert isinstance(ev, LagrangianTorqueEvaluator)
    assert isinstance(folded, TorqueEvaluator)
    for e in (ev, folded):
        _assert_equals(e, Xt, model.predict(Xt), 5)
    with pytest.raises(ValueError, match="form must be"):
        model.fast_predictor(form="dense")
    paper = KBMInverseDynamics().fit(X[:, [0, 1, 5, 6, 10, 11]][:200], y[:200, :2])
    with pytest.raises(ValueError, match="structure='lagrangian'"):
        paper.fast_predictor(form="lagrangian")
