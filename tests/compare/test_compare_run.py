"""qprr.compare.rows and qprr.compare.run: failures are rows, parallel runs give the same rows,
optional dependencies are asked for before any work, OSQP's polishing print is avoided."""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np
import pytest
from compare_helpers import SMALL, comparable

import qprr
from qprr import compare
from qprr.backends import QpsolversBackend
from qprr.compare import rows as compare_rows

#: Two solvers on one Panda configuration, osqp capped at one iteration: it fails every call.
FAILING_OSQP = compare.CompareConfig(
    solvers=("daqp", "osqp"), overrides={"osqp": {"max_iter": 1}},
    variants=("damped", "moore_penrose"), limits=("none", "tight_velocity"),
    levels=("default",), robots=("panda",), n_trajectory=0, n_random=1, singular=False,
    trajectory_levels=("default",), trajectory_dt=0.2, trajectory_integrator="euler")


def test_failing_solvers_are_recorded_not_raised(tmp_path) -> None:
    rows = compare.run_comparison(FAILING_OSQP)
    qp = [r for r in rows if r["record"] == "qp"]
    osqp = [r for r in qp if r["solver"] == "osqp" and r["expected"] == "feasible"]
    assert osqp and all(not r["found"] and r["status"] == "failed" for r in osqp)
    assert all(r["found"] for r in qp if r["solver"] == "daqp" and r["expected"] == "feasible")
    traj = {r["solver"]: r for r in rows if r["record"] == "trajectory"
            and r["variant"] == "damped"}
    assert traj["osqp"]["status"] == "failed" and traj["osqp"]["steps_completed"] == 1
    assert traj["daqp"]["status"] == "solved"
    report = compare.write_report(rows, tmp_path)["report"].read_text(encoding="utf-8")
    assert "| osqp | default | failed |" in report  # the failure table
    summary = {(s["solver"], s["variant"]): s for s in compare.summarize(qp)}
    assert summary["osqp", "damped"]["success"] == 0.0
    # a failure counts at the time limit in the shifted geometric mean
    assert summary["osqp", "damped"]["sgm_runtime"] == pytest.approx(compare.TIME_LIMIT)


def test_a_worker_without_a_solver_records_it_as_missing() -> None:
    # validate() refuses such a name up front; a Dask worker may still lack a solver that the
    # client has, and then records its calls as missing instead of failing the sweep.
    config = replace(FAILING_OSQP, solvers=("daqp", "no_such_solver"), trajectory=False)
    case = compare.build_cases(config)[0]
    rows = compare_rows.case_rows(case, config)
    bogus = [r for r in rows if r["solver"] == "no_such_solver"]
    assert bogus and all(r["status"] == "missing" and not r["found"] for r in bogus)
    assert "not installed" in bogus[0]["message"]
    assert not any(r["refused"] for r in bogus)
    spec = compare_rows.trajectory_rows(("no_such_solver", "damped"), config)
    assert {r["status"] for r in spec} == {"missing"}


def test_jobs_2_gives_the_same_rows_as_jobs_1(small_rows: list[dict]) -> None:
    parallel = compare.run_comparison(replace(SMALL, jobs=2))
    assert comparable(parallel) == comparable(small_rows)


def test_dask_cluster_on_loopback_gives_the_same_rows(small_rows: list[dict]) -> None:
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  protocol="tcp", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        rows = compare.run_comparison(replace(SMALL, scheduler=cluster.scheduler_address))
    assert comparable(rows) == comparable(small_rows)


TINY = compare.CompareConfig(
    solvers=("daqp",), levels=("default",), variants=("damped",), limits=("none",),
    robots=("planar3r",), n_trajectory=0, n_random=1, singular=False, trajectory=False)


def test_scheduler_without_dask_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(qprr.InputError, match=r'pip install "qprr\[dask\]"'):
        compare.run_comparison(replace(TINY, scheduler="tcp://127.0.0.1:1"))


@pytest.mark.parametrize(("module", "change", "argument"), [
    ("joblib", {"jobs": 2}, "jobs"), ("tqdm", {"progress": True}, "progress")])
def test_a_missing_optional_dependency_says_how_to_install(
        monkeypatch: pytest.MonkeyPatch, module: str, change: dict, argument: str) -> None:
    monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(qprr.InputError, match=r'pip install "qprr\[compare\]"') as info:
        compare.run_comparison(replace(TINY, **change))
    assert info.value.argument == argument and "\n" not in str(info.value)
    assert compare.run_comparison(TINY)  # not needed in this process, one job, no bar


def _damped_qp() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    J = rng.normal(size=(6, 7))
    return J.T @ J + 0.05**2 * np.eye(7), -J.T @ rng.normal(size=6)


@pytest.mark.skipif("osqp" not in qprr.installed_backends(), reason="needs osqp")
def test_osqp_with_polishing_prints_nothing_without_constraints(
        capfd: pytest.CaptureFixture[str]) -> None:
    P, q = _damped_qp()
    settings = compare.level_settings("osqp", "accurate")
    assert settings["polishing"]
    polished = QpsolversBackend("osqp", settings)
    backend = compare_rows.backend_for("osqp", "accurate", compare.CompareConfig())
    capfd.readouterr()
    x_polished = polished.solve(P, q, None, None, None, None).x
    # QpsolversBackend itself turns polishing off on a problem without constraints, where OSQP
    # would print "Polishing not needed".
    assert capfd.readouterr().out == ""
    x = backend.solve(P, q, None, None, None, None).x
    assert capfd.readouterr().out == ""
    np.testing.assert_allclose(x, x_polished, rtol=0, atol=1e-12)
    # with a box, polishing stays on: the same answer as OSQP's own
    lb, ub = np.full(7, -0.05), np.full(7, 0.05)
    ref = polished.solve(P, q, None, None, lb, ub).x
    np.testing.assert_array_equal(backend.solve(P, q, None, None, lb, ub).x, ref)
