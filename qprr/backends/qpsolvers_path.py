"""Any backend through ``qpsolvers.solve_problem``: a new solver object on every call.

This is the path of backends without a native one here (quadprog, scs, ...), and the one
``qprr compare`` measures when it compares backends as qpsolvers users call them. qpsolvers is
imported on first use (it imports every installed solver, which takes a while).
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from qprr.backends.base import Backend, BackendResult, checked_result
from qprr.backends.osqp import osqp_residual_check
from qprr.backends.settings import (
    NEEDS_A_BOX,
    NEEDS_A_CONSTRAINT,
    osqp_tolerances,
    qpsolvers_settings,
    settings_for,
)
from qprr.errors import SolverError


def qpsolvers_module() -> Any:
    """The qpsolvers module (imported here, on first use)."""
    import qpsolvers

    return qpsolvers


class QpsolversBackend(Backend):
    """Any backend through ``qpsolvers.solve_problem``, with accurate settings by default.

    Args:
        name: A name in ``qpsolvers.available_solvers``.
        settings: Solver settings (the solver's own names); default
            :data:`~qprr.backends.ACCURATE_SETTINGS` for the backend. Settings you pass are
            used as is.
    """

    checks_results = True  # (solve ends in checked_result)

    def __init__(self, name: str, settings: dict[str, Any] | None = None) -> None:
        available = qpsolvers_module().available_solvers
        if name not in available:
            raise SolverError(name, f"not installed (installed: {sorted(available)}); "
                                    f"pip install {name}, or pick an installed one")
        self.name = name
        self.settings = settings_for(name) if settings is None else dict(settings)
        #: True with qprr's accurate settings: OSQP's tolerances are then set per problem
        #: (:func:`~qprr.backends.osqp_tolerances`). Settings you pass are used as is.
        self.per_problem_tolerances = settings is None

    def __repr__(self) -> str:
        return f"QpsolversBackend({self.name!r})"

    def solve(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
              lb: np.ndarray | None, ub: np.ndarray | None,
              initvals: np.ndarray | None = None) -> BackendResult:
        """Solve through qpsolvers; SolverError unless the solver reports success."""
        qpsolvers = qpsolvers_module()
        if A is None and lb is None and self.name in NEEDS_A_CONSTRAINT | NEEDS_A_BOX:
            # qpsolvers would route an unconstrained problem to SciPy's LSQR instead of this
            # backend, or the backend could mistake it for an unbounded one: give it a box that
            # cannot be active (10× beyond the unconstrained optimum).
            lb, ub = _inactive_box(P, q)
        if lb is not None and ub is not None and np.any(lb > ub):
            bad = np.flatnonzero(lb > ub).tolist()
            raise SolverError(self.name, f"empty box: lb > ub at {bad}")
        problem = qpsolvers.Problem(P, q, A=A, b=b, lb=lb, ub=ub)
        settings = qpsolvers_settings(self.name, self.settings)
        if self.name == "osqp":
            if self.per_problem_tolerances:
                settings.update(osqp_tolerances(P, q, b, settings, self.tolerance))
            if A is None and lb is None:
                settings["polishing"] = False  # nothing to polish (OSQP would print so)
        start = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sol = qpsolvers.solve_problem(problem, solver=self.name, initvals=initvals,
                                              **settings)
        except Exception as err:  # backends raise their own types (ValueError, OSQP errors, ...)
            raise SolverError(self.name, f"raised {type(err).__name__}: {err}") from err
        elapsed = time.perf_counter() - start
        if sol is None or not sol.found:
            raise SolverError(self.name, _status(sol))
        x = checked_result(self.name, sol.x, q.shape[0])
        if self.name == "osqp":
            osqp_residual_check((sol.extras or {}).get("info"), settings, P, q, A, b, x,
                                sol.y, sol.z_box)
        return BackendResult(x=x, status="solved", solve_time=elapsed,
                             extras={"z_box": sol.z_box, "y": sol.y})


def _inactive_box(P: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """−r ≤ x ≤ r with r = 10·(1 + ‖x₀‖∞), x₀ = −P⁻¹q (a least-squares minimizer if P is
    singular): a box that contains a minimizer well inside it, so it is never active."""
    try:
        x0 = np.linalg.solve(P, -q)
    except np.linalg.LinAlgError:
        x0 = np.linalg.lstsq(P, -q, rcond=None)[0]
    if not np.all(np.isfinite(x0)):
        x0 = np.linalg.lstsq(P, -q, rcond=None)[0]
    r = 10.0 * (1.0 + float(np.max(np.abs(x0))))
    return np.full(q.size, -r), np.full(q.size, r)


def _status(sol: Any) -> str:
    if sol is None:
        return "not solved (qpsolvers returned None)"
    info = (sol.extras or {}).get("info")
    status = getattr(info, "status", None) if info is not None else None
    for key in ("status", "status_val"):
        if status is None and sol.extras and key in sol.extras:
            status = sol.extras[key]
    return f"not solved (status: {status})" if status is not None else "not solved"


__all__ = ["QpsolversBackend"]
