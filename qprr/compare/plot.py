"""The runtime-vs-error figure of a sweep (matplotlib, imported when first needed)."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from qprr.compare.config import LEVELS
from qprr.compare.deps import optional_import
from qprr.compare.metrics import summarize


def figure_class() -> Any:
    """matplotlib's Figure.

    Raises:
        InputError: matplotlib is not installed (``pip install "qprr[compare]"``).
    """
    return optional_import("matplotlib.figure", "out", "the runtime-vs-error plot").Figure


def plot_runtime_vs_error(qp_rows: Sequence[dict[str, Any]], path: str | os.PathLike[str]
                          ) -> Path:
    """Runtime against the error from the closed form: every found call (left), and the
    median runtime against the max error per solver × level (right)."""
    fig = figure_class()(figsize=(12, 5), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    solvers = list(dict.fromkeys(r["solver"] for r in qp_rows))
    colors = {s: f"C{i % 10}" for i, s in enumerate(solvers)}
    markers = dict(zip(LEVELS, "o^sDv", strict=True))
    floor = 1e-17
    for s in solvers:
        rs = [r for r in qp_rows if r["solver"] == s and r["found"]
              and math.isfinite(r["error_closed_form"]) and math.isfinite(r["runtime"])]
        if rs:
            ax1.scatter([1e6 * r["runtime"] for r in rs],
                        [max(r["error_closed_form"], floor) for r in rs], s=4, alpha=0.35,
                        color=colors[s], label=s)
    for st in summarize(qp_rows, by=("solver", "level")):
        if math.isfinite(st["median_runtime"]) and math.isfinite(st["max_error"]):
            ax2.scatter(1e6 * st["median_runtime"], max(st["max_error"], floor), s=45,
                        color=colors[st["solver"]], marker=markers.get(st["level"], "o"))
    for ax in (ax1, ax2):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("runtime (µs)")
        ax.grid(True, which="major", alpha=0.3)
    ax1.set_ylabel("max |θ̇ − θ̇_closed| (rad/s)")
    ax1.set_title("every found call")
    ax2.set_title("median runtime vs max error, per solver × level")
    if solvers:
        ax1.legend(loc="best", fontsize=8, markerscale=3)
    handles = [ax2.scatter([], [], color="gray", marker=m, label=lv)
               for lv, m in markers.items() if any(r["level"] == lv for r in qp_rows)]
    if handles:
        ax2.legend(handles=handles, loc="best", fontsize=8)
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path

