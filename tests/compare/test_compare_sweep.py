"""qprr compare, the quick sweep through the CLI: results, report and plot.

The sweep runs once per session (conftest.py); the other test modules use small
configurations. Nothing here is timed.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from compare_helpers import EXACT, QPBENCHMARK_COLUMNS, read_csv

import qprr
from qprr import compare


def test_quick_sweep_writes_results_report_and_plot(quick: Path) -> None:
    for name in ("results.csv", "trajectories.csv", "report.md", "runtime_vs_error.png"):
        assert (quick / name).stat().st_size > 0, name
    assert (quick / "runtime_vs_error.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (quick / "report.md").read_text(encoding="utf-8")
    for section in ("## Success rate", "## Runtime: shifted geometric mean", "## Infeasible cases",
                    "## Refused (well-posed)", "## Failures on feasible cases",
                    "## Whole trajectories", "qpsolvers"):
        assert section in report, section


def test_results_csv_has_qpbenchmark_columns_first(quick: Path) -> None:
    header, rows = read_csv(quick / "results.csv")
    assert header[:len(QPBENCHMARK_COLUMNS)] == QPBENCHMARK_COLUMNS
    assert header == list(compare.CSV_COLUMNS)
    for col in ("variant", "limits", "case", "level", "error_closed_form", "expected", "status",
                "condition_bound", "refused", "fallback"):
        assert col in header, col
    assert rows, "no QP call recorded"
    assert {r["settings"] for r in rows} == set(compare.LEVELS)
    assert {r["variant"] for r in rows} == set(compare.VARIANTS)
    assert {r["limits"] for r in rows} == set(compare.LIMIT_MODES)
    assert {r["kind"] for r in rows} == set(compare.KINDS)


def test_success_is_recorded_per_backend(quick_rows: list[dict[str, str]]) -> None:
    solvers = {r["solver"] for r in quick_rows}
    assert solvers == set(qprr.installed_backends())
    for solver in solvers:
        mine = [r for r in quick_rows if r["solver"] == solver]
        assert {r["success"] for r in mine} <= {"True", "False"}
        assert any(r["success"] == "True" for r in mine), f"{solver} never succeeded"
        for r in mine:
            if r["found"] == "True":
                assert float(r["runtime"]) > 0.0
                assert math.isfinite(float(r["primal_residual"]))


@pytest.mark.parametrize("solver", EXACT)
def test_exact_backends_match_the_closed_form(quick_rows: list[dict[str, str]],
                                              solver: str) -> None:
    feasible = [r for r in quick_rows if r["solver"] == solver and r["expected"] == "feasible"]
    assert feasible and all(r["found"] == "True" for r in feasible)
    for r in feasible:
        assert float(r["error_closed_form_rel"]) <= 1e-8, r["problem"]
        if r["kind"] != "singular":  # near singularities the rates reach 1e4 rad/s
            assert float(r["error_closed_form"]) <= 1e-8, r["problem"]
        assert r["refused"] == "False", r["problem"]


def test_infeasible_combinations_are_recorded_as_infeasible(
        quick_rows: list[dict[str, str]]) -> None:
    infeasible = [r for r in quick_rows if r["expected"] == "infeasible"]
    assert infeasible, "the quick sweep should contain Moore-Penrose with tight limits"
    # (adaptive_damped is Moore–Penrose where σ_min ≥ its threshold, infeasibility included)
    assert {r["variant"] for r in infeasible} <= {"moore_penrose", "weighted", "adaptive_damped"}
    assert {r["limits"] for r in infeasible} & {"tight_velocity", "near_position"}
    for r in infeasible:
        if r["solver"] in EXACT:
            assert r["found"] == "False" and r["status"] == "infeasible", r["problem"]
        assert r["refused"] == "False", "an infeasible problem is not well posed"
    # active bounds were built on purpose
    assert max(int(r["reference_n_active"]) for r in quick_rows) >= 2


def test_trajectory_rows(quick: Path) -> None:
    _, rows = read_csv(quick / "trajectories.csv")
    cfg = compare.CompareConfig.quick()
    assert len(rows) == (len(qprr.installed_backends()) * len(cfg.variants)
                         * len(cfg.trajectory_levels or ()))
    for r in rows:
        assert r["status"] in {"solved", "infeasible", "singular", "failed", "error"}
        if r["status"] == "solved":
            assert r["steps_completed"] == r["steps"]
            assert math.isfinite(float(r["max_position_error"]))
        if r["solver"] in EXACT:
            assert float(r["max_joint_error"]) <= 1e-9
