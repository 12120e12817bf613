"""Scale: bounded-memory predict and a least-squares solve that is sound in every basis."""

import tracemalloc

import numpy as np
import pytest

from sklearn_kbm import KBMForwardKinematics, KBMInverseDynamics
from sklearn_kbm._structures import base as _structures  # PREDICT_CHUNK_BYTES
from sklearn_kbm.datasets import (
    load_robot,
    make_forward_kinematics,
    make_inverse_dynamics,
)


@pytest.fixture(scope="module")
def puma4():
    return load_robot("puma560", n_joints=4)


def _peak_bytes(fn):
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_paper_predict_in_bounded_memory(puma4, monkeypatch):
    X, y = make_inverse_dynamics(puma4, 2500, random_state=0)
    Xt, yt = make_inverse_dynamics(puma4, 3000, random_state=1)
    model = KBMInverseDynamics(structure="paper", basis="fourier").fit(X, y)
    whole = model.predict(Xt)  # 3000 x 1831 features at once: 44 MB
    monkeypatch.setattr(_structures, "PREDICT_CHUNK_BYTES", 2**20)
    peak = _peak_bytes(lambda: model.predict(Xt))
    np.testing.assert_allclose(model.predict(Xt), whole, rtol=1e-12, atol=1e-12)
    # the blocks of 1 MiB and their basis factors, not the 44 MB design
    assert peak < 8 * 2**20, peak / 2**20
    np.testing.assert_allclose(whole, yt, atol=1e-8 * np.abs(yt).max())


def test_fk_predict_and_jacobian_in_bounded_memory(monkeypatch):
    robot = load_robot("ur5", n_joints=4)
    Q, P = make_forward_kinematics(robot, 200, random_state=0)
    Qt, Pt = make_forward_kinematics(robot, 3000, random_state=1)
    model = KBMForwardKinematics(basis="fourier").fit(Q, P)
    whole, J = model.predict(Qt), model.jacobian(Qt[:400])
    monkeypatch.setattr(_structures, "PREDICT_CHUNK_BYTES", 2**16)
    peak = _peak_bytes(lambda: model.predict(Qt))
    np.testing.assert_allclose(model.predict(Qt), whole, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(model.jacobian(Qt[:400]), J, rtol=1e-12, atol=1e-14)
    assert peak < 2**20
    np.testing.assert_allclose(whole, Pt, atol=1e-9)
    # the Jacobian against Pinocchio's
    J_true = robot.frame_jacobian(Qt[:5])[:, :3]
    np.testing.assert_allclose(J[:5], J_true, atol=1e-7)


@pytest.mark.parametrize("structure", ["paper", "lagrangian"])
def test_least_squares_in_the_bezier_basis_is_solved_in_fourier_coordinates(
    puma4, structure
):
    # gamma far from the data's range makes the Bezier design ill-conditioned;
    # the least-squares solution is basis-independent, so it is found in
    # Fourier coordinates and mapped exactly
    m = 2500 if structure == "paper" else 300
    X, y = make_inverse_dynamics(puma4, m, random_state=0)
    Xt, yt = make_inverse_dynamics(puma4, 500, random_state=1)
    kw = dict(structure=structure, solver="normal")
    bez = KBMInverseDynamics(basis="bezier", gamma=0.2, **kw).fit(X, y)
    four = KBMInverseDynamics(basis="fourier", **kw).fit(X, y)
    err = np.abs(bez.predict(Xt) - yt).max() / np.abs(yt).max()
    assert err < 1e-9
    np.testing.assert_allclose(
        bez.predict(Xt), four.predict(Xt), atol=1e-9 * np.abs(yt).max()
    )
    # the Bezier features times the mapped coefficients reproduce the fit
    Phi = bez._design(Xt[:50], basis="bezier")
    pred = Phi @ (bez.coef_.T if structure == "paper" else bez.coef_)
    if structure == "lagrangian":
        pred = pred.reshape(50, -1)
    np.testing.assert_allclose(pred, bez.predict(Xt[:50]), atol=1e-8 * np.abs(yt).max())


@pytest.mark.parametrize("structure", ["paper", "lagrangian"])
def test_predict_of_1e5_samples_under_a_memory_bound(puma4, structure):
    # 1e5 samples: the paper design alone would be 1.5 GB; predict keeps to its
    # 16 MiB feature blocks (plus the output and the basis factors of a block)
    m = 2500 if structure == "paper" else 300
    X, y = make_inverse_dynamics(puma4, m, random_state=0)
    model = KBMInverseDynamics(structure=structure, basis="fourier").fit(X, y)
    Xt, yt = make_inverse_dynamics(
        puma4, 100_000 if structure == "paper" else 20_000, random_state=1
    )
    peak = _peak_bytes(lambda: model.predict(Xt))
    assert peak < 64 * 2**20, peak / 2**20
    np.testing.assert_allclose(
        model.predict(Xt[:500]), yt[:500], atol=1e-8 * np.abs(yt).max()
    )


@pytest.mark.slow  # 28-48 s: the default run stays under 10 minutes
def test_default_5_joint_lagrangian_fit_is_exact():
    # the reduced-size check of the 6-joint default (Bezier, gamma 0.5, full circle)
    robot = load_robot("puma560", n_joints=5)
    X, y = make_inverse_dynamics(robot, 1100, random_state=0)
    Xt, yt = make_inverse_dynamics(robot, 300, random_state=1)
    model = KBMInverseDynamics(structure="lagrangian").fit(X, y)
    assert model.n_params_ == 3953
    assert np.abs(model.predict(Xt) - yt).max() / np.abs(yt).max() < 1e-9
