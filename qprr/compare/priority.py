"""Strict task priority in the sweep: a three-level hierarchy on the Panda (record
``"priority"``, one row per solver × variant × limit mode × level).

The hierarchy is the one of the priority guide page: end-effector position > orientation >
posture (:func:`qprr.solve_priority`), at a fixed configuration, without limits (where the
answer must be the recursive closed form) and with tight velocity limits (where levels 2 and 3
give way). Each row says whether the backend solved every level, the time it took (wall time
of the whole hierarchy), each level's residual, the check's deviation, and the error against
the same hierarchy solved by daqp (``error_reference``) and, without limits, against the
recursive closed form (``error_closed_form``). A hierarchy is several QPs, so qpbenchmark's
per-QP metrics do not apply to these rows.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from qprr import JointLimits, Robot, solve_priority
from qprr.backends import QpsolversBackend
from qprr.compare.cases import make_variant
from qprr.compare.config import CompareConfig
from qprr.compare.rows import backend_for
from qprr.errors import CrossCheckWarning, QprrError, SolverError
from qprr.priority import recursive_closed_form

#: Variants of the priority rows (the others add a weight, not a new kind of hierarchy).
PRIORITY_VARIANTS: tuple[str, ...] = ("moore_penrose", "damped")

#: Limit modes of the priority rows: none, and velocity limits of 0.15 rad/s on every joint.
PRIORITY_LIMITS: dict[str, float] = {"none": np.inf, "tight_velocity": 0.15}

#: The robot of the priority rows.
PRIORITY_ROBOT = "panda"


def priority_tasks(robot: Robot) -> list[tuple[np.ndarray, np.ndarray]]:
    """Position (R J^b_v), orientation (R J^b_ω) and posture (I) levels at home + 0.1 rad."""
    q = robot.home + 0.1
    g, J = robot.fk_jacobian(q, "body")
    R = g[:3, :3]
    return [(R @ J[:3], np.array([0.1, 0.0, -0.05])), (R @ J[3:], np.array([0.0, 0.0, 0.8])),
            (np.eye(robot.n), robot.home - q)]


def wanted(config: CompareConfig) -> bool:
    """Does the sweep include the priority rows (``priority`` on, the robot swept, and no
    ``only`` filter that excludes ``panda/priority/``)?"""
    if not config.priority or PRIORITY_ROBOT not in config.robots:
        return False
    prefix = f"{PRIORITY_ROBOT}/priority/"
    return config.only is None or any(o.startswith(prefix) or prefix.startswith(o)
                                      for o in config.only)


def priority_rows(solver: str, config: CompareConfig) -> list[dict[str, Any]]:
    """The priority rows of one solver (module docstring)."""
    robot = Robot.load(PRIORITY_ROBOT)
    tasks = priority_tasks(robot)
    n = robot.n
    rows: list[dict[str, Any]] = []
    for variant_name in PRIORITY_VARIANTS:
        variant = make_variant(variant_name, n, config.rho)
        for mode, qd in PRIORITY_LIMITS.items():
            limits = None if not np.isfinite(qd) else JointLimits(
                np.full(n, -np.inf), np.full(n, np.inf), np.full(n, qd))
            reference = solve_priority(tasks, variant, limits=limits,
                                       solver=QpsolversBackend("daqp", {}), cross_check="warn")
            closed = recursive_closed_form(tasks, variant, 1e-6 if variant_name ==
                                           "moore_penrose" else 1e-9) if limits is None else None
            for level in config.levels:
                rows.append(_row(tasks, variant, variant_name, mode, limits, solver, level,
                                 config, reference.qdot, closed))
    return rows


def _row(tasks: list[tuple[np.ndarray, np.ndarray]], variant: Any, variant_name: str,
         mode: str, limits: JointLimits | None, solver: str, level: str,
         config: CompareConfig, reference: np.ndarray, closed: np.ndarray | None
         ) -> dict[str, Any]:
    nan = float("nan")
    row: dict[str, Any] = {
        "record": "priority", "problem": f"{PRIORITY_ROBOT}/priority/{mode}/{variant_name}",
        "solver": solver, "variant": variant_name, "limits": mode, "level": level,
        "levels": len(tasks), "status": "", "found": False, "runtime": nan,
        "residuals": "", "forms": "", "deviation": nan, "n_active": 0,
        "error_reference": nan, "error_closed_form": nan, "cross_check": "", "message": "",
    }
    try:
        backend = backend_for(solver, level, config)
    except SolverError as err:
        row.update(status="missing", message=str(err))
        return row
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CrossCheckWarning)
        try:
            sol = solve_priority(tasks, variant, limits=limits, solver=backend,
                                 cross_check="warn", fallback=False)
        except QprrError as err:
            row.update(status="failed", message=f"{type(err).__name__}: {err}",
                       runtime=time.perf_counter() - start)
            return row
    warned = [str(w.message) for w in caught if issubclass(w.category, CrossCheckWarning)]
    row.update(
        status="solved", found=True, runtime=time.perf_counter() - start,
        residuals=" ".join(f"{r:.3e}" for r in sol.residuals), forms=" ".join(sol.forms),
        deviation=sol.deviation, n_active=sol.n_active,
        error_reference=float(np.abs(sol.qdot - reference).max()),
        cross_check="fail" if warned else "pass", message="; ".join(warned))
    if closed is not None:
        row["error_closed_form"] = float(np.abs(sol.qdot - closed).max())
    return row


__all__ = ["PRIORITY_LIMITS", "PRIORITY_ROBOT", "PRIORITY_VARIANTS", "priority_rows",
           "priority_tasks", "wanted"]
