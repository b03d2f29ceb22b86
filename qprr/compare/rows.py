"""One row of results: a QP call through :func:`qprr.solve`, or a planned trajectory.

Every QP goes through :func:`qprr.solve` exactly as qprr uses it (cross-check on, as a
warning), with the backend wrapped so that the problem it received, its wall time and its
multipliers are recorded. A backend that raises or reports failure is a row with
``found = False`` and a ``status``, never a crash of the sweep.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from qprr import (
    JointLimits,
    Robot,
    Solution,
    Variant,
    installed_backends,
    resolved_rate,
    solve,
)
from qprr.backends import Backend, BackendResult, QpsolversBackend
from qprr.compare.cases import Case, make_limits, make_variant
from qprr.compare.config import LEVEL_TOLERANCE, CompareConfig, level_settings
from qprr.compare.metrics import is_refusal, qp_metrics
from qprr.demo import demo_path
from qprr.errors import (
    CrossCheckWarning,
    InfeasibleError,
    QprrError,
    SingularJacobianError,
    SolverError,
)


class _Recorder(Backend):
    """A backend that passes through to another and keeps the problem, answer and wall time."""

    def __init__(self, inner: Backend) -> None:
        self.inner = inner
        self.name = inner.name
        self.settings = inner.settings
        self.problem: tuple[Any, ...] | None = None
        self.result: BackendResult | None = None
        self.elapsed = float("nan")

    @property
    def tolerance(self) -> float:
        return self.inner.tolerance

    def solve(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
              lb: np.ndarray | None, ub: np.ndarray | None,
              initvals: np.ndarray | None = None) -> BackendResult:
        self.problem = (P, q, A, b, lb, ub)
        start = time.perf_counter()
        try:
            self.result = self.inner.solve(P, q, A, b, lb, ub, initvals)
        finally:
            self.elapsed = time.perf_counter() - start
        return self.result

    def __getattr__(self, attr: str) -> Any:  # anything else the caller may want
        if attr == "inner":
            raise AttributeError(attr)
        return getattr(self.inner, attr)


@dataclass
class _Reference:
    expected: str  # "feasible", "infeasible", "singular" or "unknown"
    closed_form: np.ndarray | None = None
    n_active: int = 0
    note: str = ""


def _reference(case: Case, variant: Variant, limits: JointLimits | None, dt: float,
               preserve_direction: bool = False) -> _Reference:
    """The closed form on the active set certified from an exact backend (daqp, else
    quadprog), or why there is none."""
    exact = [s for s in ("daqp", "quadprog") if s in installed_backends()]
    if not exact:
        return _Reference("unknown", note="no exact backend (daqp, quadprog) installed")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CrossCheckWarning)
        try:
            sol = solve(case.J, case.xi, variant, limits=limits, q=case.q, dt=dt,
                        solver=QpsolversBackend(exact[0], {}), cross_check="warn",
                        preserve_direction=preserve_direction,
                        qdot_pref=case.qdot_pref, qdot_prev=case.qdot_prev)
        except SingularJacobianError as err:
            return _Reference("singular", note=str(err))
        except InfeasibleError as err:
            return _Reference("infeasible", note=str(err))
        except QprrError as err:
            return _Reference("unknown", note=f"{type(err).__name__}: {err}")
    note = "; ".join(str(w.message) for w in caught if issubclass(w.category, CrossCheckWarning))
    return _Reference("feasible", closed_form=sol.closed_form, n_active=sol.n_active, note=note)


class _PolishIfConstrained(Backend):
    """OSQP through qpsolvers with polishing on, except on problems without any constraint.

    OSQP prints "Polishing not needed" from C, verbose off or not, when it is asked to polish
    and finds no active constraint. Without any constraint there is nothing to polish and the
    answer is the ADMM point either way, so polishing is switched off there (as
    :class:`qprr.backends.OsqpBackend` does) and nothing is printed. A box that turns out
    inactive still prints: that cannot be known before the solve.
    """

    def __init__(self, settings: dict[str, Any]) -> None:
        self.polished = QpsolversBackend("osqp", settings)
        unpolished = {k: v for k, v in settings.items() if k != "polish"}
        self.unpolished = QpsolversBackend("osqp", {**unpolished, "polishing": False})
        self.name = self.polished.name
        self.settings = self.polished.settings

    def solve(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
              lb: np.ndarray | None, ub: np.ndarray | None,
              initvals: np.ndarray | None = None) -> BackendResult:
        constrained = A is not None or lb is not None or ub is not None
        inner = self.polished if constrained else self.unpolished
        return inner.solve(P, q, A, b, lb, ub, initvals)


def backend_for(solver: str, level: str, config: CompareConfig) -> Backend:
    """The backend of ``solver`` at ``level`` (qpsolvers path, the level's settings); OSQP
    with polishing polishes only problems with a constraint (:class:`_PolishIfConstrained`).

    Raises:
        SolverError: The solver is not installed where this runs (a Dask worker may lack one).
    """
    settings = level_settings(solver, level, config.overrides)
    if solver == "osqp" and (settings.get("polishing") or settings.get("polish")):
        return _PolishIfConstrained(settings)
    return QpsolversBackend(solver, settings)


def qp_row(case: Case, variant: Variant, variant_name: str, mode: str,
           limits: JointLimits | None, ref: _Reference, solver: str, level: str,
           backend: Backend | SolverError, config: CompareConfig,
           preserve_direction: bool = False) -> dict[str, Any]:
    """Solve one QP with ``backend`` through :func:`qprr.solve` and describe the call
    (``preserve_direction``: the two-stage solve, problem name ``…/preserve_direction``)."""
    nan = float("nan")
    problem = f"{case.name}/{variant_name}/{mode}" + ("/preserve_direction"
                                                      if preserve_direction else "")
    row: dict[str, Any] = {
        "record": "qp", "problem": problem, "solver": solver,
        "settings": level, "runtime": nan, "found": False, "primal_residual": math.inf,
        "dual_residual": math.inf, "duality_gap": math.inf, "case": case.name,
        "robot": case.robot, "kind": case.kind, "index": case.index, "variant": variant_name,
        "limits": mode, "level": level, "m": case.J.shape[0], "n": case.J.shape[1],
        "sigma_min": case.sigma_min, "expected": ref.expected, "status": "", "success": False,
        "error_closed_form": nan, "error_closed_form_rel": nan, "deviation": nan,
        "cross_check": "", "n_active": 0, "reference_n_active": ref.n_active,
        "multipliers": "", "message": "", "condition_bound": variant.condition_bound(case.J),
        "refused": False, "fallback": "", "preserve_direction": preserve_direction,
        "rho": nan, "scale": nan,
    }
    if isinstance(backend, SolverError):
        row.update(status="missing", message=str(backend))
        return row
    rec = _Recorder(backend)
    sol = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CrossCheckWarning)
        try:
            sol = solve(case.J, case.xi, variant, limits=limits, q=case.q, dt=config.dt,
                        solver=rec, cross_check="warn", fallback=False,
                        preserve_direction=preserve_direction,
                        qdot_pref=case.qdot_pref, qdot_prev=case.qdot_prev)
            status, message = "solved", ""
        except SingularJacobianError as err:
            status, message = "singular", str(err)
        except InfeasibleError as err:
            status, message = "infeasible", str(err)
        except SolverError as err:
            status, message = "failed", str(err)
        except QprrError as err:
            status, message = "error", f"{type(err).__name__}: {err}"
        except Exception as err:  # a backend's own exception type: still a recorded failure
            status, message = "error", f"{type(err).__name__}: {err}"
    row.update(runtime=rec.elapsed, status=status, message=message)
    if sol is not None:
        row.update(rho=sol.rho, scale=sol.scale)
    if sol is not None and rec.problem is not None and rec.result is not None:
        _describe(row, sol, rec, ref, caught, case.qdot_pref)
    row["refused"] = is_refusal(row)
    if row["refused"]:
        row["fallback"] = _default_policy(case, variant, limits, backend, config,
                                          preserve_direction)
    return row


def _default_policy(case: Case, variant: Variant, limits: JointLimits | None,
                    backend: Backend, config: CompareConfig,
                    preserve_direction: bool = False) -> str:
    """What qprr's default failure policy makes of a problem the backend refused: the exact
    backend whose answer passed (``qprr.Solution.solver``), or ``"refused"``."""
    try:
        sol = solve(case.J, case.xi, variant, limits=limits, q=case.q, dt=config.dt,
                    solver=backend, preserve_direction=preserve_direction,
                    qdot_pref=case.qdot_pref, qdot_prev=case.qdot_prev)
    except QprrError:
        return "refused"
    return sol.solver if sol.fallback is not None else ""


def _describe(row: dict[str, Any], sol: Solution, rec: _Recorder, ref: _Reference,
              caught: list[warnings.WarningMessage], z: np.ndarray | None = None) -> None:
    """Fill in what a solved call tells: qpbenchmark's metrics, the cross-check, the error
    against the reference and the fallback that answered, if any. With a preferred rate z the
    backend saw the problem in u = θ̇ − z: its metrics are of u."""
    assert rec.problem is not None and rec.result is not None
    warned = [str(w.message) for w in caught if issubclass(w.category, CrossCheckWarning)]
    x = sol.qdot
    P, q, A, b, lb, ub = rec.problem
    extras = rec.result.extras or {}
    try:
        primal, dual, gap, source = qp_metrics(P, q, A, b, lb, ub,
                                               x if z is None else x - z, extras.get("y"),
                                               extras.get("z_box"), sol.active)
    except Exception as err:  # never let a metric crash the sweep
        primal = dual = gap = math.inf
        source = f"error: {type(err).__name__}: {err}"
    tol = LEVEL_TOLERANCE[row["level"]]
    row.update(
        found=True, primal_residual=primal, dual_residual=dual, duality_gap=gap,
        success=bool(primal < tol and dual < tol and gap < tol), deviation=sol.deviation,
        cross_check="fail" if warned else "pass", n_active=sol.n_active, multipliers=source,
        message="; ".join(warned),
    )
    if ref.closed_form is not None:
        error = float(np.max(np.abs(x - ref.closed_form)))
        row["error_closed_form"] = error
        row["error_closed_form_rel"] = error / max(1.0, float(np.max(np.abs(ref.closed_form))))


def case_rows(case: Case, config: CompareConfig) -> list[dict[str, Any]]:
    """Every variant × limit mode × solver × level on one case."""
    rows: list[dict[str, Any]] = []
    backends: dict[tuple[str, str], Backend | SolverError] = {}
    for solver in config.solver_names():
        for level in config.levels:
            try:
                backends[solver, level] = backend_for(solver, level, config)
            except SolverError as err:
                backends[solver, level] = err
    n = case.J.shape[1]
    for variant_name in config.variants:
        variant = make_variant(variant_name, n, config.rho)
        for mode in config.limits:
            limits = make_limits(case, mode, config)
            # preserve_direction: the equality-constrained variants, with a box, on m ≤ n,
            # off the near-singular cases (see CompareConfig.preserve_direction) and off the
            # preference cases (a preferred rate with preserve_direction is not defined)
            directions = [False] + [True] * (config.preserve_direction and limits is not None
                                             and variant.equality_constrained
                                             and case.kind not in ("singular", "preference")
                                             and case.J.shape[0] <= case.J.shape[1])
            for pd in directions:
                ref = _reference(case, variant, limits, config.dt, pd)
                for solver in config.solver_names():
                    for level in config.levels:
                        rows.append(qp_row(case, variant, variant_name, mode, limits, ref,
                                           solver, level, backends[solver, level], config, pd))
    return rows


def _plan(robot: Any, path: Any, variant: Variant, limits: JointLimits, backend: Backend,
          config: CompareConfig) -> tuple[Any, str, str, int, float]:
    """resolved_rate with a backend: (trajectory or partial, status, message, warnings, s)."""
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CrossCheckWarning)
        try:
            traj = resolved_rate(robot, path, robot.home, variant, dt=config.trajectory_dt,
                                 integrator=config.trajectory_integrator, limits=limits,
                                 gain=config.trajectory_gain, solver=backend,
                                 cross_check="warn", fallback=False)
            status, message = "solved", ""
        except QprrError as err:
            traj = err.partial
            status = ("singular" if isinstance(err, SingularJacobianError)
                      else "infeasible" if isinstance(err, InfeasibleError)
                      else "failed" if isinstance(err, SolverError) else "error")
            message = f"step {err.step}: {type(err).__name__}: {err}"
        except Exception as err:
            traj, status, message = None, "error", f"{type(err).__name__}: {err}"
    elapsed = time.perf_counter() - start
    n_warn = sum(issubclass(w.category, CrossCheckWarning) for w in caught)
    return traj, status, message, n_warn, elapsed


def trajectory_rows(spec: tuple[str, str], config: CompareConfig) -> list[dict[str, Any]]:
    """One solver × one variant, every level: plan the short demo path, compare with daqp."""
    solver, variant_name = spec
    robot = Robot.load(config.trajectory_robot)
    path = demo_path(robot, config.trajectory_scale)
    qd = robot.qdot_max * config.trajectory_velocity_scale
    limits = JointLimits(robot.q_min, robot.q_max, qd if np.all(np.isfinite(qd)) else None,
                         names=list(robot.joint_names))
    variant = make_variant(variant_name, robot.n, config.rho)
    steps = len(np.arange(path.t_start, path.t_end, config.trajectory_dt)) + 1
    ref, *_ = _plan(robot, path, variant, limits, QpsolversBackend("daqp", {}), config)
    rows = []
    levels = config.levels if config.trajectory_levels is None else config.trajectory_levels
    for level in levels:
        row: dict[str, Any] = {
            "record": "trajectory", "solver": solver, "variant": variant_name, "level": level,
            "robot": robot.name,
            "limits": f"robot, velocity × {config.trajectory_velocity_scale:g}",
            "integrator": config.trajectory_integrator, "dt": config.trajectory_dt,
            "status": "", "found": False,
            "steps": steps, "steps_completed": 0, "runtime": float("nan"),
            "median_solve_time": float("nan"), "max_position_error": float("nan"),
            "max_rotation_error": float("nan"), "max_joint_error": float("nan"),
            "max_deviation": float("nan"), "max_n_active": 0, "cross_check_warnings": 0,
            "message": "",
        }
        try:
            backend = backend_for(solver, level, config)
        except SolverError as err:
            row.update(status="missing", message=str(err))
            rows.append(row)
            continue
        traj, status, message, n_warn, elapsed = _plan(robot, path, variant, limits, backend,
                                                       config)
        row.update(status=status, found=status == "solved", runtime=elapsed, message=message,
                   cross_check_warnings=n_warn)
        if traj is not None and len(traj):
            k = len(traj)
            row.update(
                steps_completed=k,
                median_solve_time=float(np.nanmedian(traj.solve_time))
                if np.any(np.isfinite(traj.solve_time)) else float("nan"),
                max_position_error=float(np.max(traj.position_error)),
                max_rotation_error=float(np.max(traj.rotation_error)),
                max_deviation=float(np.nanmax(traj.deviation))
                if np.any(np.isfinite(traj.deviation)) else float("nan"),
                max_n_active=int(np.max(traj.n_active)),
            )
            if ref is not None and len(ref):
                kk = min(k, len(ref))
                row["max_joint_error"] = float(np.max(np.abs(traj.q[:kk] - ref.q[:kk])))
        rows.append(row)
    return rows
