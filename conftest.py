"""Collection of the package's doctests: the DeLaN modules need the optional
JAX (``pip install -e ".[deep]"``), the FIGAROH peer the optional FIGAROH
(``pip install -e ".[figaroh]"``); without them they are not collected."""

import importlib.util

collect_ignore = []
if importlib.util.find_spec("jax") is None:
    collect_ignore += [
        "sklearn_kbm/baselines/_delan.py",
        "sklearn_kbm/baselines/_delan_net.py",
    ]
if importlib.util.find_spec("figaroh") is None:
    collect_ignore += ["sklearn_kbm/experiments/_figaroh.py"]


def pytest_configure(config):
    """Under pytest-xdist (the README's command) each worker process keeps to
    one BLAS thread: two workers with a BLAS pool of every core each would
    oversubscribe the machine (measured on 2 cores: 669 s with the pools,
    against the run in one process). Outside a worker nothing changes."""
    import os

    if os.environ.get("PYTEST_XDIST_WORKER"):
        from threadpoolctl import threadpool_limits

        config._kbm_blas_limit = threadpool_limits(limits=1)


#: Estimator checks of ``tests/test_common.py`` that run with ``-m slow`` only:
#: the ridge instance with ``alpha="auto"`` solves the same 59049-column
#: minimum-norm problems as ``KBMForwardKinematics()`` on these checks' generic
#: data of 10 columns, plus a GCV over alpha (60-80 CPU-s of the default run);
#: the default instance runs them by default, and every other check of this
#: instance runs too.
SLOW_CHECKS = {
    "KBMForwardKinematics(alpha='auto',basis='fourier')": (
        "check_regressor_data_not_an_array",
        "check_regressors_int",
        "check_regressors_train",
    ),
}


def pytest_collection_modifyitems(config, items):
    """Mark :data:`SLOW_CHECKS` slow (before ``-m`` deselects)."""
    import pytest

    for item in items:
        if "test_sklearn_compatible[" not in item.nodeid:
            continue
        case = item.nodeid.split("test_sklearn_compatible[", 1)[1]
        for est, checks in SLOW_CHECKS.items():
            if case.startswith(est + "-") and any(
                case[len(est) + 1 :].startswith(c) for c in checks
            ):
                item.add_marker(pytest.mark.slow)
