"""The paper's experiments as functions, and the ``kbm-bench`` command line."""

from ._cli import main, summary_table
from ._control import closed_loop
from ._methods import DEFAULT_METHODS, METHODS, make_method
from ._suite import Config, run_suite

__all__ = [
    "DEFAULT_METHODS",
    "METHODS",
    "Config",
    "closed_loop",
    "main",
    "make_method",
    "run_suite",
    "summary_table",
]
