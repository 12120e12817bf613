"""The paper's experiments as functions, and the ``kbm-bench`` command line."""

from ._cli import main, summary_table
from ._control import closed_loop
from ._logs import (
    LOG_METHODS,
    log_kbm_params,
    log_method,
    log_table,
    run_log,
    split_log,
)
from ._methods import DEFAULT_METHODS, METHODS, make_method
from ._suite import Config, run_suite

__all__ = [
    "DEFAULT_METHODS",
    "LOG_METHODS",
    "METHODS",
    "Config",
    "closed_loop",
    "log_kbm_params",
    "log_method",
    "log_table",
    "main",
    "make_method",
    "run_log",
    "run_suite",
    "split_log",
    "summary_table",
]
