"""Test-suite configuration that must not depend on optional plugins.

pytest-benchmark (the ``bench`` extra) is optional: without it the benchmark module is not
collected, instead of ``pytest`` failing on an unknown ``--benchmark-disable``. With it, timing
is off unless ``--benchmark-enable`` is given (the benchmarks then run once, as tests).
"""

from __future__ import annotations

import importlib.util

import pytest

collect_ignore = []
if importlib.util.find_spec("pytest_benchmark") is None:
    collect_ignore.append("test_benchmarks.py")


@pytest.hookimpl(tryfirst=True)
def pytest_configure(config: pytest.Config) -> None:
    if config.pluginmanager.hasplugin("benchmark") and not config.getoption(
            "benchmark_enable", default=False):
        config.option.benchmark_disable = True
