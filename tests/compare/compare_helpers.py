"""Shared pieces of the qprr.compare tests (tests/compare is on sys.path under pytest)."""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import qprr
from qprr import compare

QPBENCHMARK_COLUMNS = ["problem", "solver", "settings", "runtime", "found", "primal_residual",
                       "dual_residual", "duality_gap"]
EXACT = [s for s in ("daqp", "quadprog") if s in qprr.installed_backends()]

#: A small sweep: two cases, four solvers, two levels, short trajectories.
SMALL = compare.CompareConfig(
    solvers=tuple(s for s in ("daqp", "quadprog", "osqp", "clarabel")
                  if s in qprr.installed_backends()),
    variants=("moore_penrose", "damped"), levels=("default", "high_accuracy"),
    robots=("panda", "ur5e"), n_trajectory=1, n_random=1, singular=False,
    only=("panda/trajectory/0", "ur5e/random/0"), trajectory_levels=("default",),
    trajectory_dt=0.1, trajectory_integrator="euler")


def read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        return list(reader.fieldnames or []), list(reader)


def comparable(rows: list[dict]) -> list[dict]:
    """Rows without their timings, NaN made comparable."""
    return [{k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
             for k, v in r.items() if k not in compare.RUNTIME_KEYS} for r in rows]


def run_qprr(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``python -m qprr.cli ARGS`` in a subprocess that imports this qprr."""
    root = str(Path(qprr.__file__).resolve().parent.parent)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [root, *filter(None, [os.environ.get("PYTHONPATH")])]))
    return subprocess.run([sys.executable, "-m", "qprr.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, check=False)
