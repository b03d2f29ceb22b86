"""qpbenchmark's per-call metrics and the statistics of a sweep."""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np
import qpsolvers

from qprr.compare.config import (
    LEVELS,
    SGM_SHIFT,
    TIME_LIMIT,
    VARIANTS,
    WELL_POSED_CONDITION,
)
from qprr.errors import InputError


def _finite_or_inf(v: np.ndarray | None) -> np.ndarray | None:
    if v is None:
        return None
    v = np.asarray(v, dtype=np.float64)
    return np.where(np.abs(v) >= 1e20, np.copysign(np.inf, v), v)


def qp_metrics(P: np.ndarray, q: np.ndarray, A: np.ndarray | None, b: np.ndarray | None,
               lb: np.ndarray | None, ub: np.ndarray | None, x: np.ndarray,
               y: Any, z_box: Any, active: np.ndarray | None = None
               ) -> tuple[float, float, float, str]:
    """qpbenchmark's primal residual, dual residual and duality gap, and where the
    multipliers came from (``"solver"``, or ``"kkt"``: least squares on the active set when
    the solver gave none)."""
    lb, ub = _finite_or_inf(lb), _finite_or_inf(ub)
    n = x.size
    has_box = lb is not None or ub is not None
    y = None if y is None else np.asarray(y, dtype=np.float64).reshape(-1)
    z_box = None if z_box is None else np.asarray(z_box, dtype=np.float64).reshape(-1)
    need_y = A is not None and (y is None or y.shape != (A.shape[0],))
    need_z = has_box and (z_box is None or z_box.shape != (n,))
    source = "solver"
    if need_y or need_z:
        source = "kkt"
        act = np.zeros(n, dtype=bool) if active is None or not has_box else np.asarray(active)
        cols = ([A.T] if A is not None else []) + [np.eye(n)[:, act]]
        M = np.hstack(cols) if cols else np.zeros((n, 0))
        g = P @ x + q
        lam = np.linalg.lstsq(M, -g, rcond=None)[0] if M.shape[1] else np.zeros(0)
        meq = 0 if A is None else A.shape[0]
        y = lam[:meq] if A is not None else None
        if has_box:
            z_box = np.zeros(n)
            z_box[act] = lam[meq:]
    problem = qpsolvers.Problem(P, q, A=A, b=b, lb=lb, ub=ub)
    sol = qpsolvers.Solution(problem=problem, found=True, x=x, y=y, z_box=z_box)
    return (float(sol.primal_residual()), float(sol.dual_residual()),
            float(sol.duality_gap()), source)


def shifted_geometric_mean(values: Sequence[float], shift: float = SGM_SHIFT) -> float:
    """exp(mean(log(v + shift))) − shift (qpbenchmark's ``shgeom``).

    Raises:
        InputError: A value is negative.
    """
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return float("nan")
    if np.any(v < 0):
        raise InputError("values", "the shifted geometric mean needs nonnegative values.")
    return float(np.exp(np.mean(np.log(v + shift))) - shift)


def summarize(rows: Sequence[dict[str, Any]], by: Sequence[str] = ("solver", "variant", "level")
              ) -> list[dict[str, Any]]:
    """Per group of QP rows on feasible cases: calls, found and success rates (%), shifted
    geometric mean of runtime (failures at :data:`~qprr.compare.TIME_LIMIT`), its ratio to the
    best group of the same level (and variant, when grouped by variant), median and p99 runtime
    over all calls, and median/max error against the closed form."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r.get("record", "qp") == "qp" and r["expected"] == "feasible":
            groups[tuple(r[k] for k in by)].append(r)
    out = []
    for key, rs in groups.items():
        runtimes = np.array([r["runtime"] for r in rs], dtype=float)
        runtimes = runtimes[np.isfinite(runtimes)]
        sgm_values = [r["runtime"] if r["found"] and math.isfinite(r["runtime"]) else TIME_LIMIT
                      for r in rs]
        errors = np.array([r["error_closed_form"] for r in rs if r["found"]], dtype=float)
        errors = errors[np.isfinite(errors)]
        rel = np.array([r["error_closed_form_rel"] for r in rs if r["found"]], dtype=float)
        rel = rel[np.isfinite(rel)]
        out.append({
            **dict(zip(by, key, strict=True)),
            "calls": len(rs),
            "found": 100.0 * np.mean([bool(r["found"]) for r in rs]),
            "success": 100.0 * np.mean([bool(r["success"]) for r in rs]),
            "sgm_runtime": shifted_geometric_mean(sgm_values),
            "median_runtime": float(np.median(runtimes)) if runtimes.size else float("nan"),
            "p99_runtime": float(np.percentile(runtimes, 99)) if runtimes.size else float("nan"),
            "median_error": float(np.median(errors)) if errors.size else float("nan"),
            "max_error": float(np.max(errors)) if errors.size else float("nan"),
            "max_error_rel": float(np.max(rel)) if rel.size else float("nan"),
        })
    peers = [k for k in by if k in ("level", "variant")]
    best: dict[tuple[Any, ...], float] = {}
    for s in out:
        k = tuple(s[p] for p in peers)
        best[k] = min(best.get(k, math.inf), s["sgm_runtime"])
    for s in out:
        s["sgm_ratio"] = s["sgm_runtime"] / best[tuple(s[p] for p in peers)]
    _sort(out, by)
    return out


def is_well_posed(row: dict[str, Any]) -> bool:
    """A QP row whose problem is well posed: condition bound below
    :data:`~qprr.compare.config.WELL_POSED_CONDITION` and not an infeasible or singular case."""
    return (float(row["condition_bound"]) < WELL_POSED_CONDITION
            and row["expected"] not in ("infeasible", "singular"))


def is_refusal(row: dict[str, Any]) -> bool:
    """A backend refused a well-posed problem: SolverError (status ``failed``) or a failed
    cross-check (a CrossCheckError under qprr's default policy; a warning in the sweep)."""
    return is_well_posed(row) and (row["status"] == "failed" or row["cross_check"] == "fail")


def refusals(rows: Sequence[dict[str, Any]], by: Sequence[str] = ("solver", "level")
             ) -> list[dict[str, Any]]:
    """Per group of QP rows: ``calls``, ``well_posed`` calls, ``refused`` among them and
    ``refused_pct`` (nan without a well-posed call) by the backend on its own
    (``fallback=False``); ``fallbacks``, the refused calls that qprr's default failure policy
    answered on an exact backend, with ``fallback_solvers`` counting which one, and
    ``refused_default``, those it could not answer either."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r.get("record", "qp") == "qp":
            groups[tuple(r[k] for k in by)].append(r)
    out = []
    for key, rs in groups.items():
        well_posed = sum(is_well_posed(r) for r in rs)
        refused = sum(is_refusal(r) for r in rs)
        answered_by = Counter(str(r["fallback"]) for r in rs
                              if r.get("fallback") and r["fallback"] != "refused")
        out.append({
            **dict(zip(by, key, strict=True)), "calls": len(rs), "well_posed": well_posed,
            "refused": refused,
            "refused_default": sum(r.get("fallback") == "refused" for r in rs),
            "refused_pct": 100.0 * refused / well_posed if well_posed else float("nan"),
            "fallbacks": sum(answered_by.values()), "fallback_solvers": dict(answered_by),
        })
    _sort(out, by)
    return out


def _sort(out: list[dict[str, Any]], by: Sequence[str]) -> None:
    """Levels and variants in their own order, anything else alphabetically."""
    order = {name: i for i, name in enumerate(LEVELS + VARIANTS)}
    out.sort(key=lambda s: tuple((order.get(s[k], 99), str(s[k])) for k in by))
