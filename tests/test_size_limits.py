"""Fits that cannot run here say so before allocating: the size, the limit,
and what fits instead; never numpy's MemoryError (7 joints: 134,022
Lagrangian parameters, 134 GiB of normal equations)."""

import tracemalloc

import numpy as np
import pytest

from sklearn_kbm import KBMInverseDynamics
from sklearn_kbm._fit import FIT_MAX_BYTES
from sklearn_kbm._lagrangian import LagrangianLayout

P7 = LagrangianLayout(7).n_params  # 134,022


def _data(m, n=7, seed=0):
    rng = np.random.default_rng(seed)
    X = np.hstack([rng.uniform(-1, 1, (m, n)), rng.uniform(-1, 1, (m, 2 * n))])
    return X, rng.normal(size=(m, n))


def _refused(fit, match):
    """``fit()`` raises a ValueError matching ``match``, having allocated
    less than 1 GiB on the way (tracemalloc traces numpy's memory)."""
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=match) as info:
            fit()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 2**30, f"allocated {peak / 2**30:.1f} GiB before refusing"
    return str(info.value)


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(solver="normal"),
        dict(estimation="bayesian", solver="normal"),
        dict(estimation="sparse"),
        dict(estimation="bayesian", solver="lstsq"),
    ],
    ids=lambda kw: "-".join(f"{k}={v}" for k, v in kw.items()) or "default",
)
def test_seven_joint_normal_equations_are_refused_with_the_size(kw):
    X, y = _data(300)
    model = KBMInverseDynamics(structure="lagrangian", **kw)
    message = _refused(lambda: model.fit(X, y), r"133\.8 GiB of normal equations")
    # what fits instead: the design kept whole, for this many samples
    m_max = FIT_MAX_BYTES // (3 * 8 * P7 * 7)
    assert f"at most {m_max} samples" in message
    assert "solver='lstsq'" in message


def test_seven_joint_batches_are_refused_before_the_first_block():
    X, y = _data(100)
    model = KBMInverseDynamics(structure="lagrangian")
    _refused(lambda: model.fit_batches([(X, y), (X, y)]), "GiB of normal equations")


def test_a_design_too_large_for_lstsq_is_refused():
    X, y = _data(1000)
    model = KBMInverseDynamics(structure="lagrangian", solver="lstsq")
    message = _refused(lambda: model.fit(X, y), r"keeps the design of 1000 samples")
    need = 3 * 8 * 1000 * 7 * P7 / 2**30
    assert f"{need:.1f} GiB" in message
    assert f"at most {FIT_MAX_BYTES // (3 * 8 * P7 * 7)} samples" in message


def test_rls_on_seven_joints_is_refused_and_nlms_runs():
    """RLS's P would take 134 GiB: refused, naming NLMS; NLMS itself takes its
    steps, one per torque row (with mu = 1 and no regulariser a step fits its
    row exactly: after the last, the last torque is predicted exactly)."""
    X, y = _data(2)
    rls = KBMInverseDynamics(structure="lagrangian", incremental="rls")
    _refused(lambda: rls.partial_fit(X, y), "incremental='nlms'")
    nlms = KBMInverseDynamics(
        structure="lagrangian", incremental="nlms", learning_rate=1.0, epsilon=0.0
    )
    nlms.partial_fit(X[:1], y[:1])
    assert nlms.coef_.shape == (P7,)
    tau = nlms.predict(X[:1])[0]
    assert abs(tau[-1] - y[0, -1]) <= 1e-9 * abs(y[0, -1])
    assert abs(tau[0] - y[0, 0]) > 1e-3  # the earlier rows were moved on


def test_the_limit_applies_at_any_size(monkeypatch):
    """The same refusal for a 3-joint model once the limit is below its
    normal equations (112 x 112) but above its design."""
    import sklearn_kbm._fit as fit

    monkeypatch.setattr(fit, "FIT_MAX_BYTES", 8 * 112 * 112 - 1)
    X, y = _data(50, n=3)
    with pytest.raises(ValueError, match=r"112 x 112"):
        KBMInverseDynamics(structure="lagrangian", solver="normal").fit(X, y)
    # the Bayesian mode's sample-space form (screening design and its 150 x 150
    # covariance) is larger than this limit too
    with pytest.raises(ValueError, match=r"screens its columns in sample space"):
        KBMInverseDynamics(structure="lagrangian", estimation="bayesian").fit(X, y)
    # ridge on 50 samples keeps the design (3 x 8 x 150 x 112 bytes): too large too
    with pytest.raises(ValueError, match="keeps the design of 50 samples"):
        KBMInverseDynamics(structure="lagrangian").fit(X, y)
