"""``qprr compare``: its options, the :class:`~qprr.compare.CompareConfig` they make, and the
command (``qprr.cli`` imports this module when the subcommand is used)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from collections.abc import Sequence
from typing import Any

from qprr.compare.config import LEVELS, LIMIT_MODES, VARIANTS, CompareConfig
from qprr.errors import InputError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``qprr compare``."""
    parser.add_argument("--quick", action="store_true", help="a small sweep (seconds)")
    parser.add_argument("--out", default="qprr_compare", help="output directory")
    parser.add_argument("--levels", nargs="+", choices=LEVELS, default=None,
                        help="tolerance levels (default: all)")
    parser.add_argument("--solvers", nargs="+", default=None,
                        help="backends (default: every installed one)")
    parser.add_argument("--variants", nargs="+", default=None,
                        help=f"variants to compare (default: {' '.join(VARIANTS)}; any name "
                             "registered with qprr.variants.register)")
    parser.add_argument("--limits", nargs="+", default=None,
                        help=f"limit modes (default: {' '.join(LIMIT_MODES)}; any added with "
                             "qprr.compare.register_limits)")
    parser.add_argument("--robots", nargs="+", default=None)
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="SOLVER:KEY=VALUE",
                        help="extra solver setting on every level, e.g. osqp:max_iter=1")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-trajectory", action="store_true",
                        help="skip the whole-trajectory runs")
    parser.add_argument("--no-priority", action="store_true",
                        help="skip the strict task priority problems")
    parser.add_argument("--jobs", type=int, default=1, help="parallel processes (joblib)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on a Dask cluster (e.g. tcp://10.0.0.5:8786); needs "
                             "pip install \"qprr[dask]\"")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _parse_overrides(items: Sequence[str]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = defaultdict(dict)
    for item in items:
        try:
            solver, assignment = item.split(":", 1)
            key, raw = assignment.split("=", 1)
        except ValueError:
            raise InputError("--set", f"expected SOLVER:KEY=VALUE, got {item!r}.") from None
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        out[solver.strip()][key.strip()] = value
    return dict(out)


def config_from_args(args: argparse.Namespace) -> CompareConfig:
    """The :class:`CompareConfig` of parsed ``qprr compare`` arguments."""
    kwargs: dict[str, Any] = {}
    for attr in ("levels", "solvers", "variants", "limits", "robots"):
        value = getattr(args, attr, None)
        if value:
            kwargs[attr] = tuple(value)
    kwargs.update(seed=getattr(args, "seed", 0), jobs=getattr(args, "jobs", 1),
                  scheduler=getattr(args, "scheduler", None),
                  overrides=_parse_overrides(getattr(args, "overrides", []) or []),
                  trajectory=not getattr(args, "no_trajectory", False),
                  priority=not getattr(args, "no_priority", False),
                  progress=not getattr(args, "quiet", False))
    if getattr(args, "quick", False):
        return CompareConfig.quick(**kwargs)
    return CompareConfig(**kwargs)


def main(args: argparse.Namespace) -> int:
    """``qprr compare``: run the sweep, write the report, print the headline tables."""
    # (imported here, not with the module: ``qprr --help`` and ``qprr demo`` build this
    # command's options and need neither qpsolvers nor matplotlib)
    from qprr.compare.metrics import summarize
    from qprr.compare.plot import figure_class
    from qprr.compare.report import check_output_dir, fmt, md_table, write_report
    from qprr.compare.run import run_comparison

    config = config_from_args(args).validate()
    check_output_dir(args.out)
    figure_class()  # matplotlib, needed at the end
    start = time.perf_counter()
    rows = run_comparison(config)
    paths = write_report(rows, args.out, config)
    elapsed = time.perf_counter() - start
    qp_rows = [r for r in rows if r.get("record") == "qp"]
    summary = summarize(qp_rows, by=("solver", "level"))
    print(md_table(["solver", "level", "found %", "success %", "shm", "median µs", "max err"],
                   [[s["solver"], s["level"], fmt(s["found"], "pct"),
                     fmt(s["success"], "pct"), fmt(s["sgm_ratio"], "x"),
                     fmt(s["median_runtime"], "us"), fmt(s["max_error"], "e")]
                    for s in summary]))
    print(f"\n{len(qp_rows)} QP calls, {len(rows) - len(qp_rows)} trajectories in "
          f"{elapsed:.1f} s; report: {paths['report']}", file=sys.stdout)
    return 0
