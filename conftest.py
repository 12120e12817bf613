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
