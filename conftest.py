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
