"""pytest configuration: the helpers live in ``testdata.py`` (on the path via pyproject)."""

import tiers


def pytest_configure(config):
    # the fast tier (`-m "not slow"`) runs a sample of every fuzz test; the whole suite, all cases
    tiers.FULL = "not slow" not in (config.getoption("markexpr") or "")
