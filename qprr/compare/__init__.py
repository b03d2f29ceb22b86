"""Solver comparison: every QP backend on every variant, qpbenchmark-style (``qprr compare``).

:func:`run_comparison` poses the resolved-rate QP of every pseudo-inverse variant on Jacobians
of the shipped robots — sampled along a real resolved-rate trajectory, at random
configurations and near singularities — with and without joint limits (bounds inactive, and
several bounds made active on purpose), and solves each with every installed qpsolvers backend
at qpbenchmark's tolerance levels. :func:`write_report` turns the rows into ``results.csv``,
``trajectories.csv``, ``report.md`` and ``runtime_vs_error.png``.

Every QP goes through :func:`qprr.solve` exactly as qprr uses it (cross-check on, as a
warning), with the backend wrapped so that the problem it received, its wall time and its
multipliers are recorded. The backend is :class:`~qprr.backends.QpsolversBackend`: the
**qpsolvers path** (``qpsolvers.solve_problem``, a new solver per call), not the fast path.
qpsolvers would hand a problem without any constraint to SciPy's LSQR instead of clarabel or
scs; QpsolversBackend gives those backends a box that cannot be active, so that the backend
named is the backend measured.

Conventions follow qpbenchmark (github.com/qpsolvers/qpbenchmark):

* levels ``default`` (solver defaults), ``low_accuracy`` (1e-3), ``mid_accuracy`` (1e-6) and
  ``high_accuracy`` (1e-9), with absolute tolerances and zero relative ones; qprr adds
  ``accurate``, its own :data:`~qprr.backends.ACCURATE_SETTINGS`;
* per call: ``runtime`` (s), ``found``, ``primal_residual`` max(‖Ax − b‖∞, [lb − x]⁺,
  [x − ub]⁺), ``dual_residual`` ‖Px + q + Aᵀy + z_box‖∞ and ``duality_gap``
  |xᵀPx + qᵀx + bᵀy + lbᵀz_box⁻ + ubᵀz_box⁺| (qpsolvers' sign convention, the definitions of
  ``qpsolvers.Solution``);
* success: found and all three below the level's tolerance (1 for ``default``);
* runtime compared by shifted geometric mean, shift 10 s, a failure counted at the time limit.

Beyond qpbenchmark, each call records the error against the closed form (the free-joint closed
form on the certified active set when bounds are active), and each solver × variant × level
plans a whole trajectory, whose end-effector error is recorded.

The package: :mod:`~qprr.compare.config` (levels, settings, :class:`CompareConfig`),
:mod:`~qprr.compare.cases` (the problems), :mod:`~qprr.compare.rows` (one QP call or one
trajectory), :mod:`~qprr.compare.run` (the sweep, joblib/Dask), :mod:`~qprr.compare.metrics`
(qpbenchmark's metrics and statistics), :mod:`~qprr.compare.report` and
:mod:`~qprr.compare.plot` (the files), :mod:`~qprr.compare.cli` (``qprr compare``). Everything
public is importable from ``qprr.compare``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the names for type checkers; at run time each is imported on first use
    from qprr.compare.cases import (
        SINGULAR_CONFIGURATIONS,
        Case,
        build_cases,
        make_limits,
        make_variant,
    )
    from qprr.compare.cli import add_arguments, config_from_args, main
    from qprr.compare.config import (
        KINDS,
        LEVEL_EPS,
        LEVEL_TOLERANCE,
        LEVELS,
        LIMIT_FACTORIES,
        LIMIT_MODES,
        RUNTIME_KEYS,
        SGM_SHIFT,
        TIME_LIMIT,
        TOLERANCE_FREE,
        VARIANTS,
        WELL_POSED_CONDITION,
        CompareConfig,
        level_settings,
        register_limits,
    )
    from qprr.compare.metrics import qp_metrics, refusals, shifted_geometric_mean, summarize
    from qprr.compare.plot import plot_runtime_vs_error
    from qprr.compare.report import (
        CSV_COLUMNS,
        PRIORITY_COLUMNS,
        TRAJECTORY_COLUMNS,
        check_output_dir,
        format_report,
        machine_info,
        write_report,
    )
    from qprr.compare.run import run_comparison

#: Where each public name lives: ``import qprr.compare`` (as ``qprr`` does for its CLI) imports
#: none of the sweep's modules, so neither qpsolvers nor matplotlib, until a name is used.
_HOME = {
    "SINGULAR_CONFIGURATIONS": "qprr.compare.cases",
    "Case": "qprr.compare.cases",
    "build_cases": "qprr.compare.cases",
    "make_limits": "qprr.compare.cases",
    "make_variant": "qprr.compare.cases",
    "add_arguments": "qprr.compare.cli",
    "config_from_args": "qprr.compare.cli",
    "main": "qprr.compare.cli",
    "KINDS": "qprr.compare.config",
    "LEVEL_EPS": "qprr.compare.config",
    "LEVEL_TOLERANCE": "qprr.compare.config",
    "LEVELS": "qprr.compare.config",
    "LIMIT_FACTORIES": "qprr.compare.config",
    "LIMIT_MODES": "qprr.compare.config",
    "RUNTIME_KEYS": "qprr.compare.config",
    "SGM_SHIFT": "qprr.compare.config",
    "TIME_LIMIT": "qprr.compare.config",
    "TOLERANCE_FREE": "qprr.compare.config",
    "VARIANTS": "qprr.compare.config",
    "WELL_POSED_CONDITION": "qprr.compare.config",
    "CompareConfig": "qprr.compare.config",
    "level_settings": "qprr.compare.config",
    "register_limits": "qprr.compare.config",
    "qp_metrics": "qprr.compare.metrics",
    "refusals": "qprr.compare.metrics",
    "shifted_geometric_mean": "qprr.compare.metrics",
    "summarize": "qprr.compare.metrics",
    "plot_runtime_vs_error": "qprr.compare.plot",
    "CSV_COLUMNS": "qprr.compare.report",
    "PRIORITY_COLUMNS": "qprr.compare.report",
    "TRAJECTORY_COLUMNS": "qprr.compare.report",
    "check_output_dir": "qprr.compare.report",
    "format_report": "qprr.compare.report",
    "machine_info": "qprr.compare.report",
    "write_report": "qprr.compare.report",
    "run_comparison": "qprr.compare.run",
}


def __getattr__(name: str) -> Any:
    """Import the module of a public name on first use (PEP 562)."""
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'qprr.compare' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    "CSV_COLUMNS",
    "KINDS",
    "LEVELS",
    "LEVEL_EPS",
    "LEVEL_TOLERANCE",
    "LIMIT_FACTORIES",
    "LIMIT_MODES",
    "PRIORITY_COLUMNS",
    "RUNTIME_KEYS",
    "SGM_SHIFT",
    "SINGULAR_CONFIGURATIONS",
    "TIME_LIMIT",
    "TOLERANCE_FREE",
    "TRAJECTORY_COLUMNS",
    "VARIANTS",
    "WELL_POSED_CONDITION",
    "Case",
    "CompareConfig",
    "add_arguments",
    "build_cases",
    "check_output_dir",
    "config_from_args",
    "format_report",
    "level_settings",
    "machine_info",
    "main",
    "make_limits",
    "make_variant",
    "plot_runtime_vs_error",
    "qp_metrics",
    "refusals",
    "register_limits",
    "run_comparison",
    "shifted_geometric_mean",
    "summarize",
    "write_report",
]
