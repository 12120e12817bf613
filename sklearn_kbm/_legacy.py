"""The module paths of sklearn_kbm 0.1.0, for the model files it wrote.

A pickle or skops file names the module of every object it holds. 0.1.0
kept the Bayesian posteriors in ``sklearn_kbm._bayes`` and the evaluators in
``_fast``, ``_adaptive`` and ``_lagrangian_fast``; those modules now live in
``_estimation`` and ``evaluators``. Registering the old names as aliases of
the new modules lets such files load (``tests/test_legacy_files.py``).
"""

from __future__ import annotations

import importlib
import sys

#: old module -> the module that holds its classes now
ALIASES = {
    "sklearn_kbm._bayes": "sklearn_kbm._estimation.evidence",
    "sklearn_kbm._sparse": "sklearn_kbm._estimation.matching_pursuit",
    "sklearn_kbm._fast": "sklearn_kbm.evaluators",
    "sklearn_kbm._adaptive": "sklearn_kbm.evaluators",
    "sklearn_kbm._lagrangian_fast": "sklearn_kbm.evaluators",
}


def upgrade_dynamics_state(state: dict) -> dict:
    """The pickled state of a ``KBMInverseDynamics`` of an earlier version
    with the parameters and fitted attributes added since, at the values
    that reproduce its model.

    Parameters
    ----------
    state : dict
        ``__getstate__`` of the saved model (changed in place).

    Returns
    -------
    state : dict
        The same dict.
    """
    state.setdefault("coulomb_velocity", 0.0)  # files of 0.1.0
    state.setdefault("positive_inertia", "off")
    state.setdefault("transmission", None)
    state.setdefault("stribeck_velocity", None)
    # files before 0.3 name the column selection serial_chain
    old = state.get("serial_chain", False)
    if old != "deprecated":
        state.setdefault("serial_chain_columns", bool(old))
        state["serial_chain"] = "deprecated"
    if "coef_" in state:
        state.setdefault("coulomb_velocity_", 0.0)
        state.setdefault("transmission_", None)
        state.setdefault("stribeck_velocity_", None)
        state.setdefault("inertia_certificate_", None)
    return state


for _old, _new in ALIASES.items():
    sys.modules.setdefault(_old, importlib.import_module(_new))
