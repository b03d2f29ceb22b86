"""Tally of qprr.solve's misbehaviour over random problems, by category.

The problems and the independent references are those of tests/test_properties.py (drawn here
with numpy instead of hypothesis, so that each case counts once, without shrinking). Each case
is one ``qprr.solve`` (cross_check="raise", default tolerance) with the solver drawn from the
installed backends (or the default policy, ``--default-only``); every case is also put to every
installed backend when it is well posed (condition bound < 1e6, feasible) to count refusals.

Categories:
    wrong       returned, but qdot is off the reference by > 1e-6 relative (property 1)
    bounds      returned qdot outside sol.lb/ub or the JointLimits formula's box (property 2)
    untyped     raised something that is not a qprr.QprrError (property 3)
    nonfinite   a returned Solution with NaN/inf fields (property 4)
    slow        a solve over 2 s (property 5)
    refused     a backend refused a well-posed problem (property 6), per backend

Command (from the repository root)::

    PYTHONPATH=. python tests/fuzz_report.py --cases 12000 --seed 0 [--out report.json]

12,000 cases take about 15 min on the shared 2-core machine under load (docs/solvers.md,
"How the policy is tested", has the tally).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys
import time
import warnings
from dataclasses import asdict, replace

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("QPRR_HYPOTHESIS_PROFILE", "ci")

import test_properties as tp

import qprr


def one_solve(prob: tp.Problem):
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            out = qprr.solve(prob.J, prob.xi, prob.variant, **prob.kwargs())
        except Exception as err:
            out = err
    return out, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--default-only", action="store_true", help="default solver policy only")
    ap.add_argument("--no-well-posed", action="store_true", help="skip the refusal sweep")
    ap.add_argument("--out", help="write counts and the first examples of each category (JSON)")
    args = ap.parse_args(argv)

    rng = np.random.default_rng(args.seed)
    solvers = (None,) if args.default_only else (None, *tp.BACKENDS)
    counts: collections.Counter = collections.Counter()
    by_solver: collections.Counter = collections.Counter()
    examples: dict[str, list] = collections.defaultdict(list)
    solves = raised = 0
    fallbacks = 0
    t_start = time.perf_counter()
    for i in range(args.cases):
        p = tp.random_params(rng, solvers)
        try:
            prob = tp.build(p)
        except qprr.QprrError:
            counts["skipped (construction refused)"] += 1
            continue
        out, dt = one_solve(prob)
        solves += 1
        raised += isinstance(out, BaseException)
        ref = tp.reference(prob)
        counts[f"reference: {ref.kind}"] += 1
        bad = tp.classify(prob, out, ref)
        if dt > tp.TIME_LIMIT:
            _, dt2 = one_solve(prob)
            if dt2 > tp.TIME_LIMIT:
                bad["slow"] = f"{dt:.2f} s, {dt2:.2f} s re-timed"
        for cat, msg in bad.items():
            counts[cat] += 1
            by_solver[(cat, str(p.solver))] += 1
            if len(examples[cat]) < 5:
                examples[cat].append({"params": asdict(p), "detail": msg})
        if not args.no_well_posed and tp.well_posed(prob):
            counts["well-posed cases"] += 1
            for name in tp.BACKENDS:
                res, dt = one_solve(replace(prob, params=replace(p, solver=name)))
                solves += 1
                counts["well-posed solves"] += 1
                if dt > tp.TIME_LIMIT:
                    counts["slow"] += 1
                if isinstance(res, BaseException):
                    counts["refused"] += 1
                    by_solver[("refused", name)] += 1
                    if len(examples["refused"]) < 5:
                        examples["refused"].append({"params": asdict(replace(p, solver=name)),
                                                    "detail": f"{type(res).__name__}: {res}"})
                elif getattr(res, "fallback", None) is not None:
                    fallbacks += 1
        if (i + 1) % 200 == 0:
            interim = {k: counts.get(k, 0) for k in ("wrong", "bounds", "untyped", "nonfinite",
                                                      "slow", "refused", "well-posed solves")}
            print(f"... {i + 1} cases, {time.perf_counter() - t_start:.0f} s: {interim}",
                  flush=True)
    elapsed = time.perf_counter() - t_start
    print(f"\n{args.cases} cases, {solves} solves ({raised} of the first solves raised a "
          f"QprrError), {elapsed:.0f} s, fallbacks used {fallbacks}")
    print(f"{'category':<34}{'count':>8}")
    for cat in ("wrong", "bounds", "untyped", "nonfinite", "slow", "refused",
                "well-posed cases", "well-posed solves", "skipped (construction refused)",
                "reference: x", "reference: task", "reference: infeasible",
                "reference: unreliable"):
        print(f"{cat:<34}{counts.get(cat, 0):>8}")
    print("\nby solver (None = default policy):")
    for (cat, name), c in sorted(by_solver.items()):
        print(f"  {cat:<12}{name:<10}{c:>6}")
    for cat, exs in examples.items():
        print(f"\nfirst {cat}: {exs[0]}")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"counts": counts, "by_solver": {f"{c}/{s}": n for (c, s), n
                                                       in by_solver.items()},
                       "examples": examples, "elapsed_s": elapsed, "cases": args.cases}, fh,
                      indent=1, default=str)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
