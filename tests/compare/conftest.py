"""Fixtures of the qprr.compare tests: the quick sweep through the CLI and a small sweep, each
run once per session."""

from __future__ import annotations

from pathlib import Path

import pytest
from compare_helpers import SMALL, read_csv

from qprr import compare
from qprr.cli import main


@pytest.fixture(scope="session")
def quick(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``qprr compare --quick --out DIR`` through the CLI entry point."""
    out = tmp_path_factory.mktemp("compare_quick")
    assert main(["compare", "--quick", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture(scope="session")
def quick_rows(quick: Path) -> list[dict[str, str]]:
    return read_csv(quick / "results.csv")[1]


@pytest.fixture(scope="session")
def small_rows() -> list[dict]:
    return compare.run_comparison(SMALL)
