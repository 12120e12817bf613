"""The per-joint bases against their closed forms (user guide, the KBM basis)."""

from math import comb

import numpy as np
import pytest

from sklearn_kbm._basis import (
    basis_function_names,
    check_gamma,
    tensor_basis,
    univariate_basis,
)


def _textbook(theta, degree, gamma):
    """phi_i = w_i B_i(t) / sum_k w_k B_k(t) with t = tau_gamma(theta) (the paper's form)."""
    t = 0.5 + np.tan(theta / 2) * np.sqrt((1 + gamma) / (1 - gamma)) / 2
    w = (
        np.array([1, gamma, 1])
        if degree == 2
        else np.array([1, gamma, (1 + 2 * gamma**2) / 3, gamma, 1])
    )
    B = np.stack(
        [comb(degree, i) * t**i * (1 - t) ** (degree - i) for i in range(degree + 1)],
        -1,
    )
    return B * w / (B * w).sum(-1, keepdims=True)


@pytest.mark.parametrize("degree", [2, 4])
@pytest.mark.parametrize("gamma", [0.5, -0.4, 0.9, 0.05])
def test_bezier_equals_rational_bernstein_form(degree, gamma):
    theta = np.linspace(-2.8, 2.8, 57)
    got = univariate_basis(theta, degree=degree, gamma=gamma)
    assert np.abs(got - _textbook(theta, degree, gamma)).max() < 1e-11


@pytest.mark.parametrize("degree", [2, 4])
def test_partition_of_unity_and_finite_at_pi(degree):
    theta = np.array([-np.pi, -3.0, 0.0, 1.0, np.pi, 7.0])
    B = univariate_basis(theta, degree=degree, gamma=0.6)
    assert np.all(np.isfinite(B))
    assert np.abs(B.sum(1) - 1).max() < 1e-14


@pytest.mark.parametrize("degree", [2, 4])
def test_span_equals_fourier(degree):
    """Each basis is an exact linear combination of the other (full rank both ways)."""
    theta = np.linspace(-np.pi, np.pi, 200)
    B = univariate_basis(theta, degree=degree, gamma=0.7)
    F = np.stack(
        [
            np.ones_like(theta),
            np.cos(theta),
            np.sin(theta),
            np.cos(2 * theta),
            np.sin(2 * theta),
        ][: degree + 1],
        -1,
    )
    assert np.linalg.matrix_rank(np.hstack([B, F])) == degree + 1
    for A, C in ((B, F), (F, B)):
        coef, *_ = np.linalg.lstsq(A, C, rcond=None)
        assert np.abs(A @ coef - C).max() < 1e-12
    # and the Fourier basis of this module is that closed form
    assert (
        np.abs(univariate_basis(theta, degree=degree, basis="fourier") - F).max()
        < 1e-14
    )


@pytest.mark.parametrize("basis", ["bezier", "fourier"])
@pytest.mark.parametrize("degree", [2, 4])
def test_derivatives_match_finite_differences(basis, degree, rng):
    Q = rng.uniform(-3, 3, (20, 3))
    Phi, dPhi = tensor_basis(
        Q, degree=degree, gamma=[0.5, 0.3, -0.2], basis=basis, derivative=True
    )
    h = 1e-6
    for j in range(3):
        E = np.zeros(3)
        E[j] = h
        fd = (
            tensor_basis(Q + E, degree=degree, gamma=[0.5, 0.3, -0.2], basis=basis)
            - tensor_basis(Q - E, degree=degree, gamma=[0.5, 0.3, -0.2], basis=basis)
        ) / (2 * h)
        assert np.abs(dPhi[:, :, j] - fd).max() < 1e-7


def test_tensor_product_is_product_of_factors(rng):
    Q = rng.uniform(-2, 2, (5, 2))
    Phi = tensor_basis(Q, degree=2, gamma=0.5)
    a = univariate_basis(Q[:, 0], degree=2, gamma=0.5)
    b = univariate_basis(Q[:, 1], degree=2, gamma=0.5)
    assert Phi.shape == (5, 9)
    # joint 0 is the most significant digit
    assert np.allclose(Phi[:, 1 * 3 + 2], a[:, 1] * b[:, 2], rtol=0, atol=1e-15)
    # multivariate weights: the paper's gamma^count_1(i) on the tensor Bernstein form
    t = 0.5 + np.tan(Q / 2) * np.sqrt(3) / 2
    Bt = [
        np.stack([(1 - t[:, j]) ** 2, 2 * t[:, j] * (1 - t[:, j]), t[:, j] ** 2], -1)
        for j in range(2)
    ]
    num = np.einsum("mi,mk->mik", Bt[0], Bt[1]).reshape(5, 9)
    w = np.array([0.5 ** ((i == 1) + (k == 1)) for i in range(3) for k in range(3)])
    ref = num * w / (num * w).sum(1, keepdims=True)
    assert np.abs(Phi - ref).max() < 1e-13


def test_centre_shifts_the_basis(rng):
    Q = rng.uniform(-1, 1, (7, 2))
    c = np.array([1.2, -0.3])
    assert np.allclose(
        tensor_basis(Q + c, degree=4, gamma=0.5, center=c),
        tensor_basis(Q, degree=4, gamma=0.5),
    )


def test_zero_joints_is_constant():
    assert np.array_equal(
        tensor_basis(np.zeros((3, 0)), degree=4, gamma=0.5), np.ones((3, 1))
    )


@pytest.mark.parametrize("bad", [0.0, 1.0, -1.0, 1.5, np.nan])
def test_gamma_out_of_range(bad):
    with pytest.raises(ValueError, match="gamma"):
        check_gamma(bad, 3)


def test_gamma_per_joint_shape():
    with pytest.raises(ValueError, match="gamma"):
        check_gamma([0.5, 0.5], 3)


def test_names():
    assert basis_function_names(["a", "b"], degree=2, basis="fourier")[:4] == [
        "1",
        "cos(b)",
        "sin(b)",
        "cos(a)",
    ]
    assert basis_function_names(["a"], degree=4)[2] == "B4_2(a)"
