import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


collect_ignore = ["data"]


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    report = getattr(config, "_kbm_property_report", None)
    if report:
        terminalreporter.write_line(report)
