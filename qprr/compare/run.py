"""Running a sweep: the tasks (one per case, one per solver × variant trajectory), in this
process, in joblib processes, or on a Dask cluster, with the same rows in the same order."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from qprr.compare.cases import build_cases
from qprr.compare.config import CompareConfig
from qprr.compare.deps import optional_import
from qprr.compare.priority import priority_rows
from qprr.compare.priority import wanted as priority_wanted
from qprr.compare.rows import case_rows, trajectory_rows
from qprr.errors import InputError


def run_comparison(config: CompareConfig | None = None) -> list[dict[str, Any]]:
    """Run the sweep; return one dict per QP call (``record == "qp"``), per planned
    trajectory (``record == "trajectory"``) and per task hierarchy (``record == "priority"``),
    in a fixed order whatever ``jobs``/``scheduler``.

    Raises:
        InputError: Before any work: unknown variant/limit/level/robot names; ``jobs`` ≠ 1
            without joblib or ``progress`` without tqdm (``pip install "qprr[compare]"``);
            ``scheduler`` given without dask.distributed installed (``pip install
            "qprr[dask]"``) or unreachable.
    """
    config = (config or CompareConfig()).validate()
    bar_module = (optional_import("tqdm", "progress", "the progress bar",
                                  alternative="or pass --quiet") if config.progress else None)
    parallel = config.scheduler is not None or config.jobs != 1
    joblib = (optional_import("joblib", "scheduler" if config.scheduler else "jobs",
                              "running in parallel") if parallel else None)
    client = None if config.scheduler is None else _dask_client(config.scheduler)
    try:
        tasks: list[tuple[str, Any]] = [("case", c) for c in build_cases(config)]
        if config.trajectory:
            tasks += [("trajectory", (s, v)) for s in config.solver_names()
                      for v in config.variants]
        if priority_wanted(config):
            tasks += [("priority", s) for s in config.solver_names()]
        bar = (None if bar_module is None else
               bar_module.tqdm(total=len(tasks), desc="qprr compare", unit="task"))
        rows: list[dict[str, Any]] = []
        try:
            for chunk in _execute(tasks, config, joblib):
                rows.extend(chunk)
                if bar is not None:
                    bar.update(1)
        finally:
            if bar is not None:
                bar.close()
    finally:
        if client is not None:
            client.close()
    return rows


def _run_task(task: tuple[str, Any], config: CompareConfig) -> list[dict[str, Any]]:
    kind, payload = task
    if kind == "case":
        return case_rows(payload, config)
    if kind == "priority":
        return priority_rows(payload, config)
    return trajectory_rows(payload, config)


def _execute(tasks: list[tuple[str, Any]], config: CompareConfig, joblib: Any
             ) -> Iterable[list[dict[str, Any]]]:
    if joblib is None:
        for task in tasks:
            yield _run_task(task, config)
        return
    calls = (joblib.delayed(_run_task)(task, config) for task in tasks)
    if config.scheduler is None:
        yield from joblib.Parallel(n_jobs=config.jobs, return_as="generator")(calls)
        return
    with joblib.parallel_config(backend="dask"):
        yield from joblib.Parallel(n_jobs=-1, return_as="generator")(calls)


def _dask_client(address: str) -> Any:
    distributed = optional_import("dask.distributed", "scheduler", "running on a Dask cluster",
                                  extra="dask")
    try:
        return distributed.Client(address, timeout=10)
    except Exception as err:  # OSError, TimeoutError, ValueError for a malformed address
        raise InputError("scheduler", f"cannot connect to the Dask scheduler at {address!r} "
                                      f"({type(err).__name__}: {err}).") from err
