"""The paper's experiments as functions, and the ``kbm-bench`` command line."""

from .._semiparametric import last_groups
from ._cli import main, summary_table
from ._cli_args import velocity_delay
from ._control import closed_loop
from ._figaroh import FigarohIdentification, figaroh_config, figaroh_quiet
from ._hooks import (
    chain_problem,
    chain_start_cost,
    lagrangian_design,
    lagrangian_layout,
    lagrangian_to_paper,
    wide_candidates_max,
    wide_fit_settings,
)
from ._log_runs import (
    LOG_METHODS,
    log_kbm_params,
    log_method,
    log_table,
    run_log,
    split_log,
)
from ._methods import DEFAULT_METHODS, METHODS, make_method
from ._seven import seven_regions
from ._suite import Config, run_suite

__all__ = [
    "DEFAULT_METHODS",
    "LOG_METHODS",
    "METHODS",
    "Config",
    "FigarohIdentification",
    "chain_problem",
    "chain_start_cost",
    "closed_loop",
    "figaroh_config",
    "figaroh_quiet",
    "lagrangian_design",
    "lagrangian_layout",
    "lagrangian_to_paper",
    "last_groups",
    "log_kbm_params",
    "log_method",
    "log_table",
    "main",
    "make_method",
    "run_log",
    "run_suite",
    "seven_regions",
    "split_log",
    "summary_table",
    "velocity_delay",
    "wide_candidates_max",
    "wide_fit_settings",
]
