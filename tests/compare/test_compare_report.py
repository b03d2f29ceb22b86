"""qprr.compare.report (and metrics.refusals): the refusal rate on well-posed problems, and
the output directory checked before any work."""

from __future__ import annotations

from pathlib import Path

import pytest
from compare_helpers import read_csv

import qprr
from qprr import compare

#: osqp capped at one iteration fails every call; the Panda's wrist singularity makes the
#: weighted problem ill-posed (condition bound cond(J)·cond(W) ≈ 3e6 > 1e6) while the damped
#: one stays well posed (≈ 1e3).
REFUSING = compare.CompareConfig(
    solvers=("daqp", "osqp"), overrides={"osqp": {"max_iter": 1}},
    variants=("damped", "weighted"), limits=("none", "tight_velocity"), levels=("default",),
    robots=("panda",), n_trajectory=0, n_random=1, singular=True,
    only=("panda/random/0", "panda/singular/wrist"), trajectory=False)


@pytest.fixture(scope="module")
def refusing_rows() -> list[dict]:
    return compare.run_comparison(REFUSING)


def test_condition_bound_is_the_variants(refusing_rows: list[dict]) -> None:
    cases = {c.name: c for c in compare.build_cases(REFUSING)}
    for r in refusing_rows:
        case = cases[r["case"]]
        variant = compare.make_variant(r["variant"], case.J.shape[1], REFUSING.rho)
        assert r["condition_bound"] == variant.condition_bound(case.J)
    bounds = {r["variant"]: r["condition_bound"] for r in refusing_rows
              if r["case"] == "panda/singular/wrist"}
    assert bounds["weighted"] > compare.WELL_POSED_CONDITION > bounds["damped"]


def test_refusal_rate_counts_failures_on_well_posed_problems_only(
        refusing_rows: list[dict], tmp_path: Path) -> None:
    def well_posed(r: dict) -> bool:
        return (r["condition_bound"] < 1e6
                and r["expected"] not in ("infeasible", "singular"))

    osqp = [r for r in refusing_rows if r["solver"] == "osqp"]
    assert all(r["status"] in ("failed", "infeasible") for r in osqp)
    ill_posed_failures = [r for r in osqp if r["status"] == "failed" and not well_posed(r)]
    assert ill_posed_failures, "the sweep should contain a failure on an ill-posed problem"
    n_well_posed = sum(well_posed(r) for r in osqp)
    n_refused = sum(well_posed(r) and r["status"] == "failed" for r in osqp)
    assert 0 < n_refused == n_well_posed < len(osqp)
    assert [r["refused"] for r in osqp] == [well_posed(r) and r["status"] == "failed"
                                           for r in osqp]

    stats = {r["solver"]: r for r in compare.refusals(refusing_rows)}
    assert stats["osqp"]["well_posed"] == n_well_posed
    assert stats["osqp"]["refused"] == n_refused
    assert stats["osqp"]["refused_pct"] == pytest.approx(100.0)
    daqp_well_posed = sum(well_posed(r) for r in refusing_rows if r["solver"] == "daqp")
    assert stats["daqp"]["well_posed"] == daqp_well_posed > 0
    assert stats["daqp"]["refused"] == 0 and stats["daqp"]["refused_pct"] == 0.0
    fallbacks = sum(r["fallback"] == "daqp" for r in refusing_rows if r["solver"] == "osqp")
    # qprr's default policy answers every well-posed problem osqp refused, on daqp.
    assert stats["osqp"]["fallbacks"] == fallbacks == n_refused
    assert stats["osqp"]["refused_default"] == 0

    paths = compare.write_report(refusing_rows, tmp_path, REFUSING)
    report = paths["report"].read_text(encoding="utf-8")
    section = report.split("## Refused (well-posed)", 1)[1].split("\n## ", 1)[0]
    assert "| refused (well-posed) |" in section
    assert f"| osqp | default | {n_well_posed} | {n_refused} | 100 | {fallbacks} |" in section
    assert f"| daqp | default | {daqp_well_posed} | 0 | 0 | 0 | — | 0 |" in section
    assert "## Failures on feasible cases" in report
    header, csv_rows = read_csv(paths["results"])
    assert header[-3:] == ["condition_bound", "refused", "fallback"]
    assert sum(r["refused"] == "True" for r in csv_rows) == n_refused


def test_fallbacks_are_counted_per_backend() -> None:
    # qprr.Solution.fallback (which fallback solver answered) comes with the kernel's
    # fallbacks; these rows stand for calls that it answered.
    rows = [{"record": "qp", "solver": "osqp", "level": "default", "condition_bound": 10.0,
             "expected": "feasible", "status": "solved", "cross_check": "pass",
             "fallback": fb} for fb in ("daqp", "daqp", "quadprog", "")]
    (stats,) = compare.refusals(rows)
    assert stats["fallbacks"] == 3
    assert stats["fallback_solvers"] == {"daqp": 2, "quadprog": 1}


def test_output_dir_is_checked_before_any_work(tmp_path: Path) -> None:
    out = compare.check_output_dir(tmp_path / "new")  # a new folder in an existing one: fine
    assert out == tmp_path / "new" and not out.exists()  # nothing is written by the check
    out.mkdir()
    assert compare.check_output_dir(out) == out  # an existing directory is fine
    assert not any(out.iterdir())
    (tmp_path / "file").write_text("x", encoding="utf-8")
    for bad, match in ((tmp_path / "file", "is a file, expected a folder"),
                       (tmp_path / "file" / "out", "is a file, not a folder"),
                       (tmp_path / "missing" / "out", "does not exist")):
        with pytest.raises(qprr.InputError, match=match) as info:
            compare.check_output_dir(bad)
        assert info.value.argument == "--out"
    assert not (tmp_path / "missing").exists()
