"""The ``qprr`` command: ``qprr demo``, ``qprr models``, ``qprr compare``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np


def _variant(name: str, rho: float, weights: Sequence[float] | None) -> Any:
    import qprr

    W = None if weights is None else np.asarray(weights, dtype=float)
    if name == "moore_penrose":
        return qprr.MoorePenrose()
    if name == "damped":
        return qprr.Damped(rho=rho)
    if name == "weighted":
        return qprr.Weighted(W=W)
    if name == "damped_weighted":
        return qprr.DampedWeighted(W=W, rho=rho)
    raise SystemExit(f"unknown variant {name!r}")


VARIANTS = ("damped", "moore_penrose", "weighted", "damped_weighted")


def _joint_list(text: str | None) -> list[str] | None:
    return None if not text else [j.strip() for j in text.split(",") if j.strip()]


def _describe(args: argparse.Namespace) -> int:
    """``qprr models FILE``: the chain, end-effector, home and actuation qprr would use."""
    import qprr
    from qprr.actuation import motor_map

    r = qprr.Robot.load(args.file, args.ee, joints=_joint_list(args.joints))
    m = r.model
    held = [m.joint(j).name for j in range(m.njnt) if m.joint(j).name not in r.joint_names]
    motors = motor_map(m, r._joint_ids, r.joint_names, required=False) is not None
    row = {
        "name": r.name, "path": str(r.path), "ee": r.ee, "ee_kind": r.ee_kind, "joints": r.n,
        "joint_names": r.joint_names, "held_joints": held, "home": r.home.tolist(),
        "home_source": r.home_source, "actuation": "motors" if motors else "applied",
        "torque_max": r.torque_max.tolist(), "qdot_max": r.qdot_max.tolist(),
        "kp": r.kp.tolist(), "kd": r.kd.tolist(),
        "sites": [m.site(i).name for i in range(m.nsite)],
        "bodies": [m.body(i).name for i in range(1, m.nbody)],
        "keyframes": [m.key(i).name for i in range(m.nkey)],
    }
    if args.json:
        print(json.dumps(row, indent=2, default=float))
        return 0

    def fmt(a: list[float]) -> str:
        return " ".join(f"{x:.4g}" for x in a)

    for key, value in (
        ("model", f"{row['name']} ({row['path']})"),
        ("end-effector", f"{r.ee_kind} {r.ee!r}"),
        ("planned joints", f"{r.n}: {' '.join(r.joint_names)}"),
        ("held joints", " ".join(held) or "none"),
        ("home", f"{fmt(row['home'])} ({r.home_source})"),
        ("tracking actuation", row["actuation"] + ("" if motors else " (qfrc_applied)")),
        ("torque limits", fmt(row["torque_max"])),
        ("velocity limits", fmt(row["qdot_max"])),
        ("default kp / kd", f"{fmt(row['kp'])} / {fmt(row['kd'])}"),
        ("sites", " ".join(row["sites"]) or "none"),
        ("bodies", " ".join(row["bodies"])),
        ("keyframes", " ".join(row["keyframes"]) or "none"),
    ):
        print(f"{key:20s} {value}")
    return 0


def _cmd_models(args: argparse.Namespace) -> int:
    import qprr

    if args.file:
        return _describe(args)
    rows = []
    for name in qprr.available_models():
        r = qprr.Robot.load(name)
        rows.append({"name": name, "joints": r.n, "ee_site": r.ee_site,
                     "joint_names": r.joint_names, "path": str(r.path)})
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for row in rows:
            print(f"{row['name']:10s} {row['joints']} joints  {' '.join(row['joint_names'])}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from qprr.demo import DemoOptions, run_demo

    opts = DemoOptions(
        robot=args.robot, ee=args.ee, joints=_joint_list(args.joints), strict=args.strict,
        variant=_variant(args.variant, args.rho, args.weights),
        solver=args.solver, integrator=args.integrator, twist=args.twist, gain=args.gain,
        limits=not args.no_limits, dt=args.dt, duration_scale=0.25 if args.short else 1.0,
        plot=args.plot, video=args.video, progress=not args.json and not args.quiet,
    )
    start = time.perf_counter()
    result = run_demo(opts)
    result["wall_time_s"] = time.perf_counter() - start
    if args.json:
        print(json.dumps(result, indent=2, default=float))
    else:
        print(result["table"])
    return 0 if result.get("ok", True) else 1


def _cmd_compare(args: argparse.Namespace) -> int:
    from qprr.compare import main as compare_main

    return compare_main(args)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``qprr`` command."""
    p = argparse.ArgumentParser(prog="qprr", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    m = sub.add_parser("models", help="list the shipped robot models, or describe a model file")
    m.add_argument("file", nargs="?", default=None,
                   help="an MJCF/URDF file: show its chain, end-effector, home and actuation")
    m.add_argument("--ee", default=None, help="end-effector site or body (with FILE)")
    m.add_argument("--joints", default=None, help="comma-separated joints to plan (with FILE)")
    m.add_argument("--json", action="store_true", help="machine-readable output")
    m.set_defaults(func=_cmd_models)

    d = sub.add_parser("demo", help="plan a path by resolved rate and track it in MuJoCo")
    d.add_argument("--robot", default="panda", help="shipped model name, MJCF or URDF path")
    d.add_argument("--ee", default=None, help="end-effector site or body (default: site 'ee')")
    d.add_argument("--joints", default=None,
                   help="comma-separated joints to plan (default: the chain to the end-effector)")
    d.add_argument("--strict", action="store_true",
                   help="fail when tracking sits at the torque limits most of the time")
    d.add_argument("--variant", default="damped", choices=VARIANTS)
    d.add_argument("--rho", type=float, default=0.02, help="damping ρ of the damped variants")
    d.add_argument("--weights", type=float, nargs="+", default=None,
                   help="diagonal joint weights W of the weighted variants")
    d.add_argument("--solver", default=None, help="QP backend (default: daqp)")
    d.add_argument("--integrator", default="rk4", choices=("euler", "rk4", "rk45"))
    d.add_argument("--twist", default="log", choices=("log", "naive", "exact"))
    d.add_argument("--gain", type=float, default=5.0,
                   help="closed-loop gain K (1/s), 0 = open loop")
    d.add_argument("--dt", type=float, default=0.01, help="planning step (s)")
    d.add_argument("--no-limits", action="store_true", help="plan without joint limits")
    d.add_argument("--short", action="store_true", help="a quarter-length path (CI, smoke tests)")
    d.add_argument("--plot", default="qprr_demo.png", help="figure path (.png/.svg); '' for none")
    d.add_argument("--video", default=None, help="video path (.mp4/.gif)")
    d.add_argument("--json", action="store_true", help="print results as JSON")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.set_defaults(func=_cmd_demo)

    c = sub.add_parser("compare", help="compare QP backends on every variant")
    try:
        from qprr.compare import add_arguments
    except ImportError:  # pragma: no cover - compare is optional until installed
        add_arguments = None
    if add_arguments is not None:
        add_arguments(c)
    c.set_defaults(func=_cmd_compare)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qprr`` console script."""
    import qprr

    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except qprr.QprrError as err:
        print(f"qprr: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
