"""The qprr command: qprr demo, qprr models, qprr compare.

Every option is checked before any work: output paths (the folder must exist and be
writable), options the chosen variant would ignore, the QP backend. An error is one line on
stderr and exit code 2; a finished run whose results are doubtful (Δt too coarse) prints a
warning line on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

#: The variants the demo offers and which options each one uses.
VARIANTS = ("damped", "moore_penrose", "weighted", "damped_weighted", "adaptive_damped")
_USES_RHO = {"damped", "damped_weighted", "adaptive_damped"}
_USES_WEIGHTS = {"weighted", "damped_weighted"}
DEFAULT_RHO = 0.02
CROSS_CHECK = ("raise", "warn", "off")

#: Backends that are qprr extras (``pip install 'qprr[solvers]'``), the rest via qpsolvers.
_SOLVERS_EXTRA = {"osqp", "proxqp", "piqp", "clarabel", "quadprog"}
DESCRIPTION = ("Resolved-rate trajectory generation for robot manipulators: every Jacobian "
               "pseudo-inverse solved as a QP, tracked in MuJoCo.")


class UsageError(Exception):
    """A command-line mistake found before any work (printed as one line, exit code 2)."""


class _HelpFormatter(argparse.HelpFormatter):
    """Append ``(default: …)`` to every option with a meaningful default."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if ("%(default)" in text or default is None or default is False
                or default is argparse.SUPPRESS or action.option_strings == []
                or default == []):
            return text
        return text + (" (default: '')" if default == "" else " (default: %(default)s)")


def _variant(args: argparse.Namespace) -> Any:
    """The variant of ``--variant``; refuse --rho/--weights when the variant ignores them."""
    import qprr

    name = args.variant
    if args.rho is not None and name not in _USES_RHO:
        raise UsageError(f"--rho does nothing for --variant {name} (only the damped "
                         "variants use ρ); drop it or choose a damped variant")
    if args.weights is not None and name not in _USES_WEIGHTS:
        raise UsageError(f"--weights does nothing for --variant {name} (only weighted and "
                         "damped_weighted use W); drop it or choose a weighted variant")
    if args.threshold is not None and name != "adaptive_damped":
        raise UsageError(f"--threshold does nothing for --variant {name} (only "
                         "adaptive_damped uses it); drop it or choose adaptive_damped")
    rho = DEFAULT_RHO if args.rho is None else args.rho
    W = None if args.weights is None else np.asarray(args.weights, dtype=float)
    if name == "moore_penrose":
        return qprr.MoorePenrose()
    if name == "damped":
        return qprr.Damped(rho=rho)
    if name == "weighted":
        return qprr.Weighted(W=W)
    if name == "adaptive_damped":
        threshold = 2.0 * rho if args.threshold is None else args.threshold
        return qprr.AdaptiveDamped(rho, threshold)
    return qprr.DampedWeighted(W=W, rho=rho)


def _check_solver(name: str | None) -> None:
    """Refuse a backend that is unknown or not installed, with the right install advice."""
    if name is None:
        return
    import qpsolvers

    from qprr.fastpath import FAST_BACKENDS

    if name in qpsolvers.available_solvers or name in FAST_BACKENDS:
        return
    # Every backend qpsolvers can drive has a ``<name>_solve_qp`` function in qpsolvers.solvers.
    known = {a[: -len("_solve_qp")] for a in dir(qpsolvers.solvers) if a.endswith("_solve_qp")}
    installed = ", ".join(sorted(qpsolvers.available_solvers))
    if name in _SOLVERS_EXTRA:
        advice = "pip install 'qprr[solvers]'"
    elif name in known:
        advice = f"pip install 'qpsolvers[{name}]'"
    else:
        raise UsageError(f"--solver: unknown QP backend {name!r}; installed: {installed}")
    raise UsageError(f"--solver: backend {name!r} is not installed ({advice}); "
                     f"installed: {installed}")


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
        "qddot_max": None if r.qddot_max is None else r.qddot_max.tolist(),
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
        ("acceleration limits", "none (no qprr_qddot_max numeric)" if r.qddot_max is None
         else fmt(row["qddot_max"])),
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
    names = qprr.available_models()
    if not names:
        raise UsageError(f"no robot models found in {qprr.robot.MODELS_DIR}; the installation "
                         "is incomplete: reinstall qprr (pip install --force-reinstall qprr)")
    rows: list[dict[str, Any]] = []
    for name in names:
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
    from qprr.demo import DemoOptions, check_outputs, run_demo

    if not args.dt > 0 or not np.isfinite(args.dt):
        raise UsageError(f"--dt must be a positive number of seconds, got {args.dt}")
    opts = DemoOptions(
        robot=args.robot, ee=args.ee, joints=_joint_list(args.joints), strict=args.strict,
        variant=_variant(args),
        solver=args.solver, integrator=args.integrator, twist=args.twist, gain=args.gain,
        limits=not args.no_limits, dt=args.dt, duration_scale=0.25 if args.short else 1.0,
        plot=args.plot or None, video=args.video or None,
        progress=not args.json and not args.quiet, cross_check=args.cross_check,
    )
    check_outputs(opts)
    _check_solver(args.solver)
    start = time.perf_counter()
    result = run_demo(opts)
    result["wall_time_s"] = time.perf_counter() - start
    if args.json:
        print(json.dumps(result, indent=2, default=float))
    else:
        print(result["table"])
    for warning in result.get("warnings", []):
        print(f"qprr: warning: {warning}", file=sys.stderr)
    return 0 if result.get("ok", True) else 1


def _cmd_compare(args: argparse.Namespace) -> int:
    from qprr.extras import check

    check(("joblib", "tqdm"), "qprr compare")
    from qprr.compare import main as compare_main  # checks --out before any work

    return int(compare_main(args))


def _version() -> str:
    import qprr

    return f"qprr {qprr.__version__}"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``qprr`` command."""
    p = argparse.ArgumentParser(prog="qprr", description=DESCRIPTION,
                                formatter_class=_HelpFormatter)
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True)

    m = sub.add_parser("models", help="list the shipped robot models, or describe a model file",
                       formatter_class=_HelpFormatter)
    m.add_argument("file", nargs="?", default=None,
                   help="an MJCF/URDF file: show its chain, end-effector, home and actuation")
    m.add_argument("--ee", default=None, help="end-effector site or body (with FILE)")
    m.add_argument("--joints", default=None, help="comma-separated joints to plan (with FILE)")
    m.add_argument("--json", action="store_true", help="machine-readable output")
    m.set_defaults(func=_cmd_models)

    d = sub.add_parser("demo", help="plan a path by resolved rate and track it in MuJoCo",
                       description="Plan a line-then-circle path by resolved rate, track it in "
                                   "MuJoCo, print a summary and save a figure.",
                       formatter_class=_HelpFormatter)
    d.add_argument("--robot", default="panda", help="shipped model name, MJCF or URDF path")
    d.add_argument("--ee", default=None, help="end-effector site or body (default: site 'ee')")
    d.add_argument("--joints", default=None,
                   help="comma-separated joints to plan (default: the chain to the end-effector)")
    d.add_argument("--strict", action="store_true",
                   help="fail when tracking sits at the torque limits most of the time")
    d.add_argument("--variant", default="damped", choices=VARIANTS, help="pseudo-inverse")
    d.add_argument("--rho", type=float, default=None,
                   help=f"damping ρ of the damped variants (default: {DEFAULT_RHO})")
    d.add_argument("--threshold", type=float, default=None,
                   help="σ_min below which adaptive_damped damps, up to ρ at σ_min = 0 "
                        "(default: 2ρ)")
    d.add_argument("--weights", type=float, nargs="+", default=None,
                   help="diagonal joint weights W of the weighted variants (default: identity)")
    d.add_argument("--solver", default=None, help="QP backend (default: daqp)")
    d.add_argument("--integrator", default="rk4", choices=("euler", "rk4", "rk45"),
                   help="integrator of θ̇")
    d.add_argument("--twist", default="log", choices=("log", "naive", "exact"),
                   help="how the desired twist is computed")
    d.add_argument("--gain", type=float, default=5.0,
                   help="closed-loop gain K (1/s), 0 = open loop")
    d.add_argument("--dt", type=float, default=0.01, help="planning step (s)")
    d.add_argument("--cross-check", default="raise", choices=CROSS_CHECK,
                   help="when a QP answer disagrees with the closed form: fail, warn or accept")
    d.add_argument("--no-limits", action="store_true", help="plan without joint limits")
    d.add_argument("--short", action="store_true", help="a quarter-length path (CI, smoke tests)")
    d.add_argument("--plot", default="qprr_demo.png",
                   help="figure path (.png/.svg/.pdf); '' for none")
    d.add_argument("--video", default=None, help="video path (.mp4/.gif; needs qprr[video])")
    d.add_argument("--json", action="store_true", help="print results as JSON")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.set_defaults(func=_cmd_demo)

    c = sub.add_parser("compare", help="compare QP backends on every variant",
                       formatter_class=_HelpFormatter)
    try:
        from qprr.compare import add_arguments
    except ImportError:  # pragma: no cover - compare is optional until installed
        pass
    else:
        add_arguments(c)
    c.set_defaults(func=_cmd_compare)
    return p


def _advice(err: Exception, args: argparse.Namespace) -> str:
    """The error's message, with advice that fits the command line it came from."""
    from qprr.errors import CrossCheckError

    text = str(err)
    if isinstance(err, CrossCheckError):
        rho = getattr(args, "rho", None)
        ill_posed = getattr(args, "variant", "") in _USES_RHO and rho is not None and rho <= 0
        cause = ("ρ = 0 leaves the damped problem as ill-conditioned as Moore–Penrose: use "
                 "--rho > 0" if ill_posed else "the problem is ill-conditioned here")
        exact = err.solver in ("daqp", "quadprog")
        switch = "" if exact else ", use --solver daqp"
        if "cannot be verified" in text:  # no backend can help: only the problem can change
            text = (f"QP answer from {err.solver!r} cannot be verified: the problem is "
                    "numerically rank-deficient here; use a damped --variant with --rho > 0, "
                    "or pass --cross-check warn (or off) to accept it unverified")
        else:
            text = (f"QP answer from {err.solver!r} deviates from the closed form by "
                    f"{err.deviation:.3e} > {err.tolerance:.1e}; {cause}{switch}, or pass "
                    "--cross-check warn (or off) to accept it")
    return " ".join(text.split())


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qprr`` console script.

    Returns:
        0 on success, 1 when a run finished without meeting its checks, 2 on an error
        (printed as one line on stderr, no traceback).
    """
    import qprr

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (UsageError, qprr.QprrError) as err:
        print(f"qprr: error: {_advice(err, args)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("qprr: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
