"""The embedded default run behind ``qprr demo``: plan by resolved rate, track in MuJoCo.

The Panda (or another shipped robot) follows a task-space path — a straight line with
rotation, then a circle — planned by resolved rate with the damped variant and joint limits,
splined, and tracked by PD control in MuJoCo. :func:`run_demo` returns the numbers the CLI
prints; the same function serves the docs example and the tests.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from qprr.extras import check, installed
from qprr.lie import rotation_exp
from qprr.limits import JointLimits
from qprr.outputs import check_output_path
from qprr.paths import Circle, PiecewisePath, StraightLine
from qprr.resolved_rate import resolved_rate
from qprr.robot import Robot
from qprr.track import track
from qprr.variants import Damped, Variant


@dataclass
class DemoOptions:
    """Settings of :func:`run_demo` (the CLI's options)."""

    robot: str = "panda"
    ee: str | None = None
    joints: list[str] | None = None
    strict: bool = False
    variant: Variant = field(default_factory=lambda: Damped(rho=0.02))
    solver: str | None = None
    integrator: str = "rk4"
    twist: str = "log"
    gain: float = 5.0
    limits: bool = True
    dt: float = 0.01
    duration_scale: float = 1.0
    plot: str | None = "qprr_demo.png"
    video: str | None = None
    progress: bool = False
    cross_check: str = "raise"


#: Planned end-effector error above which the demo warns that Δt may be too coarse, m.
COARSE_DT_ERROR = 1e-3
#: Suffixes of the outputs (checked before any work).
PLOT_SUFFIXES = (".png", ".svg", ".pdf")
VIDEO_SUFFIXES = (".mp4", ".gif")


def check_outputs(opts: DemoOptions) -> None:
    """Check the output paths and the extras they need, before planning (see
    :func:`qprr.outputs.check_output_path`); raise InputError or MissingDependencyError."""
    if opts.plot:
        check_output_path(opts.plot, "--plot", PLOT_SUFFIXES)
    if opts.video:
        check_output_path(opts.video, "--video", VIDEO_SUFFIXES)
        needs = ("imageio", "imageio_ffmpeg") if str(opts.video).lower().endswith(".mp4") \
            else ("imageio",)
        check(needs, f"--video {opts.video}")


def demo_path(robot: Robot, duration_scale: float = 1.0) -> PiecewisePath:
    """A straight line with rotation from the home pose, then a circle, scaled to the robot.

    Spatial arms (n ≥ 6) move 0.1–0.15 m and rotate 0.6 rad about a skew axis, then draw a
    6 cm circle in the horizontal plane with fixed orientation. The planar 3R arm stays in its
    plane: its line moves towards the base and rotates about z.
    """
    g0 = robot.fk(robot.home)
    planar = robot.n < 6
    g1 = g0.copy()
    if planar:
        g1[:3, 3] += [-0.15, -0.12, 0.0]
        g1[:3, :3] = rotation_exp(np.array([0.0, 0.0, 0.3])) @ g0[:3, :3]
    else:
        g1[:3, 3] += [0.10, 0.12, -0.08]
        g1[:3, :3] = g0[:3, :3] @ rotation_exp(0.6 * np.array([0.48, -0.6, 0.64]))
    line = StraightLine(g0, g1, 3.0 * duration_scale, timing="quintic", interpolation="screw")
    center = g1[:3, 3] + np.array([-0.06, 0.0, 0.0])
    circle = Circle.from_start(g1, center, 5.0 * duration_scale, normal=(0.0, 0.0, 1.0),
                               orientation="fixed",
                               timing="quintic", turns=1.0)
    return PiecewisePath([line, circle])


class _Bar:
    """A progress bar fed with fractions (tqdm when installed, else a plain line), or nothing.

    It shows the percentage and the time left, not a rate (fractions fed as percent would make
    tqdm's rate a meaningless "%/s"), and reaches 100 % on :meth:`close`.
    """

    FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}"

    def __init__(self, enabled: bool, desc: str) -> None:
        self.bar: Any = None
        self.desc = desc
        self.enabled = enabled
        self.last = -1
        if enabled and installed("tqdm"):
            from tqdm import tqdm

            self.bar = tqdm(total=100, desc=desc, leave=False, bar_format=self.FORMAT)

    def __call__(self, fraction: float) -> None:
        percent = min(100, max(0, round(100 * fraction)))
        if self.bar is not None:
            self.bar.n = percent
            self.bar.refresh()
        elif self.enabled and percent != self.last:
            print(f"\r{self.desc}: {percent:3d}%", end="", file=sys.stderr, flush=True)
        self.last = percent

    def close(self) -> None:
        self(1.0)
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print("\r" + " " * (len(self.desc) + 6) + "\r", end="", file=sys.stderr, flush=True)


def run_demo(opts: DemoOptions | None = None) -> dict[str, Any]:
    """Plan, track, plot (and render) the demo path; return the measured numbers.

    Returns:
        A dict with the planning and tracking summaries, the paths written, and ``table``, the
        text the CLI prints.
    """
    opts = opts or DemoOptions()
    check_outputs(opts)
    robot = Robot.load(opts.robot, opts.ee, joints=opts.joints)
    path = demo_path(robot, opts.duration_scale)
    limits = JointLimits.from_robot(robot) if opts.limits else None

    bar = _Bar(opts.progress, "planning")
    start = time.perf_counter()
    traj = resolved_rate(robot, path, robot.home, opts.variant, dt=opts.dt,
                         integrator=opts.integrator, twist=opts.twist, limits=limits,
                         gain=opts.gain, solver=opts.solver, cross_check=opts.cross_check,
                         progress=bar)
    planning_time = time.perf_counter() - start
    bar.close()

    bar = _Bar(opts.progress, "tracking")
    log = track(robot, traj.spline(), desired=path.pose, progress=bar, strict=opts.strict)
    bar.close()

    plan = traj.summary()
    tracking = log.summary()
    written: dict[str, str] = {}
    if opts.plot:
        from qprr.plot import plot_summary

        plot_summary(traj, log, opts.plot, qdot_max=robot.qdot_max,
                     title=f"qprr demo: {robot.name}, {opts.variant.name}")
        written["plot"] = str(opts.plot)
    if opts.video:
        from qprr.render import render_video

        trace = np.array([path.pose(t)[:3, 3] for t in np.linspace(0, path.duration, 200)])
        bar = _Bar(opts.progress, "rendering")
        render_video(robot, log, opts.video, trace=trace, progress=bar)
        bar.close()
        written["video"] = str(opts.video)
    within = bool(limits is None or np.all(
        (traj.q >= robot.q_min - 1e-12) & (traj.q <= robot.q_max + 1e-12)))
    warnings: list[str] = []
    if plan["max_position_error"] > COARSE_DT_ERROR:
        warnings.append(
            f"the planned end-effector error reaches {1e3 * plan['max_position_error']:.1f} mm "
            f"(> {1e3 * COARSE_DT_ERROR:g} mm): Δt = {opts.dt:g} s is likely too coarse for "
            f"this {path.duration:g} s path; try --dt {min(0.01, opts.dt / 10):g}"
            + ("" if opts.gain > 0 else " or a closed-loop --gain"))
    result = {
        "robot": robot.name,
        "variant": repr(opts.variant),
        "solver": opts.solver or "daqp",
        "integrator": opts.integrator,
        "twist": opts.twist,
        "gain": opts.gain,
        "samples": len(traj),
        "planning_time_s": planning_time,
        "planning_time_per_step_us": 1e6 * planning_time / max(1, len(traj) - 1),
        "plan": plan,
        "tracking": tracking,
        "within_limits": within,
        "files": written,
        "warnings": warnings,
    }
    result["table"] = format_table(result)
    return result


def format_table(result: dict[str, Any]) -> str:
    """The summary table the CLI prints."""
    plan, trk = result["plan"], result["tracking"]

    def get(d: dict[str, Any], key: str) -> float:
        return float(d.get(key, float("nan")))

    rows = [
        ("robot / variant", f"{result['robot']} / {result['variant']}"),
        ("solver / integrator / twist",
         f"{result['solver']} / {result['integrator']} / {result['twist']} "
         f"(gain {result['gain']})"),
        ("planning", f"{result['samples']} samples in {result['planning_time_s']:.2f} s "
                     f"({result['planning_time_per_step_us']:.0f} µs/step)"),
        ("max cross-check deviation", f"{get(plan, 'max_deviation'):.2e} rad/s"),
        ("planned EE error (max)", f"{1e3 * get(plan, 'max_position_error'):.3f} mm, "
                                   f"{np.degrees(get(plan, 'max_rotation_error')):.3f} deg"),
        ("peak joint rate", f"{get(plan, 'peak_joint_rate'):.3f} rad/s"),
        ("min σ(J)", f"{get(plan, 'min_sigma'):.4f}"),
        ("joint limits held", str(result["within_limits"])),
        ("tracking joint error (rms/max)",
         f"{get(trk, 'rms_joint_error'):.2e} / {get(trk, 'max_joint_error'):.2e} rad"),
        ("tracking EE error vs desired (rms/max)",
         f"{1e3 * get(trk, 'rms_position_error_desired'):.3f} / "
         f"{1e3 * get(trk, 'max_position_error_desired'):.3f} mm"
         if "rms_position_error_desired" in trk else "n/a (no desired motion)"),
        ("peak torque", f"{get(trk, 'peak_torque'):.1f} N·m"),
    ]
    for kind, name in result["files"].items():
        rows.append((kind, name))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)
