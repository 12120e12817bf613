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

for _old, _new in ALIASES.items():
    sys.modules.setdefault(_old, importlib.import_module(_new))
