"""The evaluators' frequency basis against its definition."""

import numpy as np
import pytest


@pytest.mark.parametrize("method", ["cos", "complex"])
@pytest.mark.parametrize(
    "n, max_freq, first", [(1, 2, 1), (3, 1, 0), (4, 2, 1), (5, 1, 0), (4, 1, 1)]
)
def test_frequency_basis_by_definition(monkeypatch, method, n, max_freq, first):
    """The evaluators' basis against its definition, ``cos(k . theta)`` and
    ``sin(k . theta)`` of the listed frequencies, by both ways of computing it;
    the map from tensor-product coefficients against the tensor product; and
    the prefix property (the functions of the last t joints come first)."""
    import sklearn_kbm.evaluators._frequency as frequency
    from sklearn_kbm._basis import joint_factors, tensor_from_factors

    monkeypatch.setattr(frequency, "_COMPLEX_FROM", 0 if method == "complex" else 10**9)
    rng = np.random.default_rng(n + 10 * max_freq + first)
    center = rng.uniform(-1, 1, n)
    fb = frequency.FrequencyBasis(center, max_freq=max_freq, first=first)
    assert fb._complex == (method == "complex" and n - first > 0)
    m = n - first
    assert fb.size == (2 * max_freq + 1) ** m + 1
    C = rng.standard_normal((2, (2 * max_freq + 1) ** m))
    Cf = fb.from_product(C)
    for q in rng.uniform(-4, 4, (6, n)):
        th = (q - center)[first:]
        pairs = [[np.cos(k @ th), np.sin(k @ th)] for k in fb.reps]
        np.testing.assert_allclose(fb(q), np.ravel(pairs), rtol=0, atol=1e-14)
        if first:
            t0 = q[0] - center[0]
            np.testing.assert_allclose(fb.head, [np.cos(t0), np.sin(t0)], atol=1e-15)
        V, _ = joint_factors(th[None], degree=2 * max_freq, gamma=0.5, basis="fourier")
        b = tensor_from_factors(V)[0] if m else np.ones(1)
        np.testing.assert_allclose(Cf @ fb(q), C @ b, rtol=0, atol=1e-12)
    for t in range(m + 1):  # the prefix of the last t joints
        reps = fb.reps[: fb.prefix(t) // 2]
        assert np.all(reps[:, : m - t] == 0)
        assert len(reps) == ((2 * max_freq + 1) ** t + 1) // 2
