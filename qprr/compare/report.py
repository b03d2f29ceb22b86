"""The report of a sweep: ``results.csv``, ``trajectories.csv`` and ``report.md``.

:func:`write_report` also draws ``runtime_vs_error.png`` (:mod:`qprr.compare.plot`).
"""

from __future__ import annotations

import csv
import datetime
import json
import math
import os
import platform
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import asdict
from importlib import metadata
from pathlib import Path
from typing import Any

from qprr.compare.config import (
    LEVEL_TOLERANCE,
    LEVELS,
    SGM_SHIFT,
    TIME_LIMIT,
    WELL_POSED_CONDITION,
    CompareConfig,
)
from qprr.compare.metrics import refusals, summarize
from qprr.compare.plot import plot_runtime_vs_error
from qprr.outputs import check_output_path

CSV_COLUMNS: tuple[str, ...] = (
    # qpbenchmark's columns, in its order
    "problem", "solver", "settings", "runtime", "found", "primal_residual", "dual_residual",
    "duality_gap",
    # qprr's
    "case", "robot", "kind", "index", "variant", "limits", "level", "m", "n", "sigma_min",
    "expected", "status", "success", "error_closed_form", "error_closed_form_rel", "deviation",
    "cross_check", "n_active", "reference_n_active", "multipliers", "message",
    # the two-stage direction-preserving solve, the damping ρ and the scale α used
    "preserve_direction", "rho", "scale",
    # refusals on well-posed problems, and the fallback that answered
    "condition_bound", "refused", "fallback",
)
#: Columns of ``priority.csv`` (one row per task hierarchy: :mod:`qprr.compare.priority`).
PRIORITY_COLUMNS: tuple[str, ...] = (
    "problem", "solver", "level", "variant", "limits", "levels", "status", "found", "runtime",
    "residuals", "forms", "deviation", "n_active", "error_reference", "error_closed_form",
    "cross_check", "message")

TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "solver", "variant", "level", "robot", "limits", "integrator", "dt", "status", "found",
    "steps",
    "steps_completed", "runtime", "median_solve_time", "max_position_error",
    "max_rotation_error", "max_joint_error", "max_deviation", "max_n_active",
    "cross_check_warnings", "message",
)


def fmt(v: Any, kind: str = "g") -> str:
    if isinstance(v, bool):
        return str(v)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if kind == "us":
        return f"{1e6 * v:.1f}"
    if kind == "pct":
        return f"{v:.0f}"
    if kind == "e":
        return f"{v:.1e}"
    if kind == "x":
        return f"{v:.1f}"
    return str(v)


def md_table(headers: Sequence[str], body: Iterable[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def _versions(solvers: Iterable[str]) -> dict[str, str]:
    dist = {"proxqp": "proxsuite", "daqp": "daqp", "osqp": "osqp", "piqp": "piqp",
            "clarabel": "clarabel", "quadprog": "quadprog", "scs": "scs", "qpalm": "qpalm",
            "highs": "highspy", "ecos": "ecos", "cvxopt": "cvxopt", "gurobi": "gurobipy"}
    out = {}
    for s in solvers:
        try:
            out[s] = metadata.version(dist.get(s, s))
        except metadata.PackageNotFoundError:
            out[s] = "—"
    return out


def machine_info() -> dict[str, str]:
    """Platform, CPU, Python and library versions (for reports and benchmarks)."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info = {"platform": platform.platform(), "cpu": cpu, "cpu_count": str(os.cpu_count()),
            "python": platform.python_version()}
    for pkg in ("numpy", "scipy", "mujoco", "qpsolvers"):
        try:
            info[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            info[pkg] = "—"
    return info


def check_output_dir(out_dir: str | os.PathLike[str]) -> Path:
    """Make sure :func:`write_report` can write into ``out_dir``, before any work: the one
    output check of qprr (:func:`qprr.outputs.check_output_path`, as a folder: its parent must
    exist, nothing is created).

    Raises:
        InputError: ``out_dir`` is a file, its parent does not exist, or it is not writable.
    """
    return check_output_path(out_dir, "--out", folder=True)


def write_report(rows: Sequence[dict[str, Any]], out_dir: str | os.PathLike[str],
                 config: CompareConfig | None = None) -> dict[str, Path]:
    """Write ``results.csv`` (one row per QP call, qpbenchmark's column names first),
    ``trajectories.csv``, ``report.md`` and ``runtime_vs_error.png`` (and ``priority.csv``
    when the sweep has priority rows) into ``out_dir``.

    Returns:
        The paths written, by kind (``results``, ``trajectories``, ``report``, ``plot``,
        ``priority``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    qp_rows = [r for r in rows if r.get("record", "qp") == "qp"]
    traj_rows = [r for r in rows if r.get("record") == "trajectory"]
    prio_rows = [r for r in rows if r.get("record") == "priority"]
    paths = {"results": out / "results.csv", "trajectories": out / "trajectories.csv",
             "report": out / "report.md", "plot": out / "runtime_vs_error.png"}
    _write_csv(paths["results"], CSV_COLUMNS, qp_rows)
    _write_csv(paths["trajectories"], TRAJECTORY_COLUMNS, traj_rows)
    if prio_rows:
        paths["priority"] = out / "priority.csv"
        _write_csv(paths["priority"], PRIORITY_COLUMNS, prio_rows)
    paths["report"].write_text(format_report(qp_rows, traj_rows, config, prio_rows),
                               encoding="utf-8")
    plot_runtime_vs_error(qp_rows, paths["plot"])
    return paths


def _write_csv(path: Path, columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({k: r.get(k, "") for k in columns})


def format_report(qp_rows: Sequence[dict[str, Any]], traj_rows: Sequence[dict[str, Any]],
                  config: CompareConfig | None = None,
                  priority_rows: Sequence[dict[str, Any]] = ()) -> str:
    """The markdown report of a sweep."""
    levels = [lv for lv in LEVELS if any(r["level"] == lv for r in qp_rows)]
    solvers = list(dict.fromkeys(r["solver"] for r in qp_rows))
    machine = machine_info()
    tolerances = ", ".join(f"{k} {v:g}" for k, v in LEVEL_TOLERANCE.items() if k in levels)
    parts = [
        "# qprr solver comparison",
        "",
        md_table(["", ""], [
            ("date", datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")),
            ("machine", f"{machine['cpu']}, {machine['cpu_count']} CPUs, {machine['platform']}"),
            ("python / numpy / qpsolvers", f"{machine['python']} / {machine['numpy']} / "
                                           f"{machine['qpsolvers']}"),
            ("solvers", ", ".join(f"{s} {v}" for s, v in _versions(solvers).items())),
            ("QP calls", str(len(qp_rows))),
            ("path measured", "qpsolvers (`qprr.backends.QpsolversBackend` → "
                              "`qpsolvers.solve_problem`, a new solver per call); clarabel/scs get "
                              "an inactive box on unconstrained problems instead of qpsolvers' "
                              "LSQR route"),
        ]),
        "",
        "Each call is `qprr.solve` with the backend at the level's settings (cross-check as a "
        "warning). `runtime` is the wall time of the backend call (qpsolvers' build + solve). "
        f"Success (qpbenchmark): found, and primal residual, dual residual and duality gap "
        f"below the level's tolerance ({tolerances}). "
        f"Runtimes are compared by shifted geometric mean (shift {SGM_SHIFT:g} s, a failure "
        f"counted at the time limit {TIME_LIMIT:g} s); `shm` is its ratio to the best solver "
        "(1.0 is the best). Statistics are over the feasible cases; infeasible and singular "
        "ones are reported separately. Errors are max |θ̇ − θ̇_closed| (rad/s) against the "
        "closed form on the active set certified from daqp.",
        "",
    ]
    parts += ["## Cases", "", _cases_table(qp_rows), ""]

    by_solver = summarize(qp_rows, by=("solver", "level"))
    idx = {(s["solver"], s["level"]): s for s in by_solver}
    parts += ["## Success rate (%)", "",
              md_table(["solver", *levels],
                       [[s, *(fmt(idx[s, lv]["success"], "pct") if (s, lv) in idx else "—"
                              for lv in levels)] for s in solvers]), ""]
    parts += ["## Runtime: shifted geometric mean (shm, 1.0 is the best)", "",
              md_table(["solver", *levels],
                       [[s, *(fmt(idx[s, lv]["sgm_ratio"], "x") if (s, lv) in idx else "—"
                              for lv in levels)] for s in solvers]), ""]
    parts += ["## Max error against the closed form", "",
              "max |θ̇ − θ̇_closed| in rad/s, and in brackets relative to max(1, ‖θ̇_closed‖∞) "
              "(near singularities θ̇ reaches 1e4 rad/s).", "",
              md_table(["solver", *levels],
                       [[s, *(f"{fmt(idx[s, lv]['max_error'], 'e')} "
                              f"({fmt(idx[s, lv]['max_error_rel'], 'e')})"
                              if (s, lv) in idx else "—" for lv in levels)]
                        for s in solvers]), ""]

    details = summarize(qp_rows)
    parts += ["## Per solver × variant × level", "",
              "Runtimes in µs; `shm` relative to the best solver for the same variant and level.",
              ""]
    for lv in levels:
        parts += [f"### {lv}", "", md_table(
            ["solver", "variant", "calls", "found %", "success %", "sgm µs", "shm",
             "median µs", "p99 µs", "median err", "max err"],
            [[s["solver"], s["variant"], s["calls"], fmt(s["found"], "pct"),
              fmt(s["success"], "pct"), fmt(s["sgm_runtime"], "us"), fmt(s["sgm_ratio"], "x"),
              fmt(s["median_runtime"], "us"), fmt(s["p99_runtime"], "us"),
              fmt(s["median_error"], "e"), fmt(s["max_error"], "e")]
             for s in details if s["level"] == lv]), ""]

    parts += ["## Infeasible cases", "",
              "Equality-constrained variants (Moore–Penrose, weighted) with bounds that leave "
              "no θ̇ with Jθ̇ = ξ. The right answer is a failure: qprr reports "
              "`InfeasibleError` after the backend fails. `claimed` counts calls where the "
              "backend reported a solution anyway.", "", _infeasible_table(qp_rows, levels), ""]
    parts += ["## Refused (well-posed)", "",
              "A refusal is a `SolverError` (status `failed`) or a failed cross-check (a "
              "`CrossCheckError` under qprr's default policy, a warning here) on a problem "
              "whose condition bound (the variant's `condition_bound(J)`) is below "
              f"{WELL_POSED_CONDITION:.0e}, infeasible and singular cases excepted. "
              "`fallbacks` counts the refused calls that qprr's default failure policy "
              "answered on an exact backend (`qprr.Solution.fallback`); the last column, "
              "those it could not.", "",
              _refusal_table(qp_rows), ""]
    parts += ["## Failures on feasible cases", "", _failure_table(qp_rows), ""]
    if traj_rows:
        parts += ["## Whole trajectories", "",
                  f"`qprr.resolved_rate` ({traj_rows[0]['integrator']}, dt = "
                  f"{traj_rows[0]['dt']:g} s, open loop unless configured) on a short demo path "
                  f"of {traj_rows[0]['robot']} with its position limits and "
                  f"{traj_rows[0]['limits'].split(', ', 1)[-1]} its velocity limits, per solver "
                  "× variant × level. `EE err` is the planned end-effector position error "
                  "against the path (max over the samples); `joint err` is max |θ − θ_daqp| "
                  "against the same plan with daqp; `max active` the most joints at a bound in "
                  "one step.",
                  "", _trajectory_table(traj_rows), ""]
    if priority_rows:
        parts += ["## Strict task priority", "",
                  "`qprr.solve_priority` on the Panda: position > orientation > posture, "
                  "without limits and with every joint limited to 0.15 rad/s. `err ref` is "
                  "max |θ̇ − θ̇_daqp| against the same hierarchy on daqp, `err closed` against "
                  "the recursive closed form (no limits); forms: `eq` least norm, `ls` least "
                  "squares.", "", _priority_table(priority_rows), ""]
    parts += ["## Files", "",
              "- `results.csv`: one row per QP call (qpbenchmark columns `problem, solver, "
              "settings, runtime, found, primal_residual, dual_residual, duality_gap`, then "
              "qprr's; `settings` is the level).",
              "- `trajectories.csv`: one row per planned trajectory.",
              "- `runtime_vs_error.png`: runtime against error per call and per solver × level.",
              ""]
    if config is not None:
        cfg = {k: v for k, v in asdict(config).items() if k not in ("progress",)}
        parts += ["## Configuration", "", "```json", json.dumps(cfg, default=str, indent=1),
                  "```", ""]
    return "\n".join(parts)


def _cases_table(qp_rows: Sequence[dict[str, Any]]) -> str:
    seen: dict[str, dict[str, Any]] = {}
    expected: dict[tuple[str, str], Counter[str]] = defaultdict(Counter)
    active: dict[str, int] = defaultdict(int)
    for r in qp_rows:
        seen.setdefault(r["case"], r)
        key = (r["case"], r["limits"])
        if r["solver"] == qp_rows[0]["solver"] and r["level"] == qp_rows[0]["level"]:
            expected[key][r["expected"]] += 1
            active[r["case"]] = max(active[r["case"]], int(r["reference_n_active"]))
    body = []
    modes = list(dict.fromkeys(r["limits"] for r in qp_rows))
    for name, r in seen.items():
        cells = []
        for mode in modes:
            c = expected.get((name, mode), Counter())
            cells.append(", ".join(f"{k} {v}" for k, v in sorted(c.items())) or "—")
        body.append([name, f"{r['m']}×{r['n']}", fmt(r["sigma_min"], "e"), active[name],
                     *cells])
    return md_table(["case", "J", "σ_min", "max active", *modes], body)


def _infeasible_table(qp_rows: Sequence[dict[str, Any]], levels: Sequence[str]) -> str:
    cnt: dict[tuple[str, str], Counter[str]] = defaultdict(Counter)
    for r in qp_rows:
        if r["expected"] == "infeasible":
            cnt[r["solver"], r["level"]]["calls"] += 1
            cnt[r["solver"], r["level"]]["claimed" if r["found"] else r["status"]] += 1
    if not cnt:
        return "No infeasible case in this sweep."
    body = []
    for (solver, level), c in sorted(cnt.items(), key=lambda kv: (kv[0][0],
                                                                  levels.index(kv[0][1]))):
        body.append([solver, level, c["calls"], c["infeasible"], c["failed"] + c["error"],
                     c["claimed"]])
    return md_table(["solver", "level", "calls", "InfeasibleError", "other failure",
                      "claimed"], body)


def _refusal_table(qp_rows: Sequence[dict[str, Any]]) -> str:
    body = []
    for r in refusals(qp_rows):
        answered = ", ".join(f"{k} {v}" for k, v in sorted(r["fallback_solvers"].items()))
        body.append([r["solver"], r["level"], r["well_posed"], r["refused"],
                     fmt(r["refused_pct"], "pct"), r["fallbacks"], answered or "—",
                     r["refused_default"]])
    return md_table(["solver", "level", "well-posed calls", "refused (well-posed)",
                     "refused %", "fallbacks", "answered by", "refused, default policy"], body)


def _failure_table(qp_rows: Sequence[dict[str, Any]]) -> str:
    cnt: Counter[tuple[Any, ...]] = Counter()
    for r in qp_rows:
        if r["expected"] == "feasible" and not r["found"]:
            msg = r["message"].replace("|", "/")[:100]
            cnt[r["solver"], r["level"], r["status"], msg] += 1
        elif r["expected"] == "feasible" and r["cross_check"] == "fail":
            cnt[r["solver"], r["level"], "cross-check warning", ""] += 1
    if not cnt:
        return "None."
    return md_table(["solver", "level", "status", "message", "calls"],
                     [[*k, v] for k, v in sorted(cnt.items(), key=lambda kv: -kv[1])][:40])


def _priority_table(rows: Sequence[dict[str, Any]]) -> str:
    body = [[r["solver"], r["variant"], r["limits"], r["level"], r["status"],
             fmt(r["runtime"], "us"), r["residuals"] or "—", r["forms"] or "—",
             fmt(r["error_reference"], "e"), fmt(r["error_closed_form"], "e"), r["cross_check"]]
            for r in rows]
    return md_table(["solver", "variant", "limits", "level", "status", "µs", "residuals",
                     "forms", "err ref", "err closed", "check"], body)


def _trajectory_table(traj_rows: Sequence[dict[str, Any]]) -> str:
    body = []
    for r in traj_rows:
        body.append([r["solver"], r["variant"], r["level"], r["status"],
                     f"{r['steps_completed']}/{r['steps']}",
                     fmt(1e3 * r["max_position_error"], "e")
                     if math.isfinite(r["max_position_error"]) else "—",
                     fmt(r["max_joint_error"], "e"), fmt(r["max_deviation"], "e"),
                     r["max_n_active"], r["cross_check_warnings"]])
    return md_table(["solver", "variant", "level", "status", "steps", "EE err mm",
                      "joint err rad", "max deviation", "max active", "cross-check warnings"],
                     body)
