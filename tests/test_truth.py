"""The exact Lagrangian parameters of rigid-body arms (``lagrangian_parameters``)
against Pinocchio: the Lagrangian regressor times them gives RNEA's torques to
rounding, on several robots and at 7 joints; the noise-free least-squares fit
recovers them."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm._lagrangian import LagrangianLayout
from sklearn_kbm._structures import LagrangianStructure
from sklearn_kbm.datasets import (
    lagrangian_parameters,
    load_robot,
    make_inverse_dynamics,
)


def _structure(n):
    return LagrangianStructure(
        LagrangianLayout(n),
        terms=("inertia", "coriolis", "gravity"),
        basis="fourier",
        gamma=np.full(n, 0.5),
        center=np.zeros(n),
        output_weights=np.ones(n),
    )


@pytest.mark.parametrize(
    "name, n_joints", [("puma560", 4), ("ur5", 6), ("panda", 4), ("panda", None)]
)
def test_the_regressor_times_the_parameters_is_rnea(name, n_joints):
    """Torques on the full circle (Pinocchio's RNEA, no friction) to 1e-13 of
    their largest value; the inertia matrix of the parameters to CRBA's."""
    robot = load_robot(name, n_joints=n_joints)
    n = robot.n_joints
    theta = lagrangian_parameters(robot)
    X, y = make_inverse_dynamics(robot, 12, random_state=3)
    st = _structure(n)
    assert theta.shape == (st.n_params,)
    assert_allclose(st.predict(X, theta), y, rtol=0, atol=1e-13 * np.abs(y).max())
    M = robot.inertia_matrix(X[:, :n])
    assert_allclose(
        st.inertia_matrix(X[:, :n], theta), M, rtol=0, atol=1e-13 * np.abs(M).max()
    )


def test_a_noise_free_fit_recovers_the_parameters():
    """The parameters are identifiable: least squares on 300 noise-free PUMA
    samples (3 joints, full circle) returns them to 1e-12 of their size."""
    robot = load_robot("puma560", n_joints=3)
    theta = lagrangian_parameters(robot)
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    model = KBMInverseDynamics(structure="lagrangian", basis="fourier").fit(X, y)
    assert_allclose(model.coef_, theta, rtol=0, atol=1e-12 * np.abs(theta).max())
