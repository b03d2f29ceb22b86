"""Test-suite configuration: optional plugins and the hypothesis profiles.

pytest-benchmark (the ``bench`` extra) is optional: without it the benchmark module is not
collected, instead of ``pytest`` failing on an unknown ``--benchmark-disable``. With it, timing
is off unless ``--benchmark-enable`` is given (the benchmarks then run once, as tests).

Hypothesis profiles:

* ``ci`` (default): modest, derandomized (reproducible in CI), no example database.
* ``thorough``: the property fuzz of tests/test_properties.py at ≥ 10,000 cases in total::

      QPRR_HYPOTHESIS_PROFILE=thorough python -m pytest tests/test_properties.py

Tests that pass ``max_examples`` themselves (tests/helpers.py ``hsettings``) keep their counts;
tests/test_properties.py scales its own counts from the profile's ``max_examples``.
"""

from __future__ import annotations

import importlib.util
import os

import pytest
from hypothesis import HealthCheck, settings

collect_ignore = []
if importlib.util.find_spec("pytest_benchmark") is None:
    collect_ignore.append("test_benchmarks.py")

_SLOW = [HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large]

settings.register_profile(
    "ci",
    max_examples=12,
    deadline=None,
    derandomize=True,
    database=None,
    print_blob=True,
    suppress_health_check=_SLOW,
)
settings.register_profile(
    "thorough",
    max_examples=400,
    deadline=None,
    derandomize=False,
    database=None,
    print_blob=True,
    suppress_health_check=_SLOW,
)
settings.load_profile(os.environ.get("QPRR_HYPOTHESIS_PROFILE", "ci"))



@pytest.hookimpl(tryfirst=True)
def pytest_configure(config: pytest.Config) -> None:
    if config.pluginmanager.hasplugin("benchmark") and not config.getoption(
            "benchmark_enable", default=False):
        config.option.benchmark_disable = True
    config.addinivalue_line(
        "markers",
        "fails_today: failed on the kernel before the rewrite (5783495): the specification it "
        "had to meet (never xfail it)",
    )


def pytest_terminal_summary(terminalreporter) -> None:
    """The solve times tests/test_properties.py recorded (property 5: none over 2 s)."""
    import sys

    tp = sys.modules.get("test_properties")
    if tp is None or not getattr(tp, "TIMES", None):
        return
    times = sorted(tp.TIMES, reverse=True)
    over = [t for t in times if t[0] > tp.TIME_LIMIT]
    terminalreporter.write_line(
        f"test_properties: {len(times)} timed calls, max {times[0][0]:.3f} s, "
        f"{len(over)} over {tp.TIME_LIMIT:g} s"
        + (f" (slowest: {over[0][1]})" if over else ""))
