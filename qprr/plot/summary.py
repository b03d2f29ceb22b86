"""The one-page summary of a plan and its tracking run."""

from __future__ import annotations

import os

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from qprr.errors import InputError
from qprr.plot.common import _unavailable, save_figure
from qprr.plot.limits import plot_rate_limits, plot_torques
from qprr.plot.trajectory import _draw_task_error, _task_series, plot_conditioning, plot_joints
from qprr.tracklog import TrackingLog
from qprr.trajectory import JointTrajectory


def plot_summary(
    traj: JointTrajectory,
    log: TrackingLog | None = None,
    path: str | os.PathLike[str] | None = None,
    *,
    qdot_max: float | np.ndarray | None = None,
    rotation_unit: str = "deg",
    title: str | None = None,
    fig: Figure | None = None,
) -> Figure:
    """A 4×2 overview of a planned trajectory and (optionally) its MuJoCo tracking run.

    Rows: joint angles and rates (tracked vs reference when ``log`` is given); end-effector
    position and rotation error (planned vs desired, and tracked vs planned/desired);
    σ_min and manipulability; joint rates vs ``qdot_max`` and torques vs limits (or, with no
    log, the number of active joint bounds and the QP cross-check deviation).

    Args:
        traj: The planned trajectory.
        log: Its tracking run, or None.
        path: Save the figure here.
        qdot_max: Velocity limits for the rate panel (e.g. ``robot.qdot_max``), or None.
        rotation_unit: ``"deg"`` or ``"rad"``.
        title: Figure title; default from ``traj.method`` and the log's robot name.
        fig: Figure to draw into (it should be empty); None → a new 13×14 in figure.

    Returns:
        The figure.
    """
    if not isinstance(traj, JointTrajectory):
        raise InputError("traj", f"expected a JointTrajectory, got {type(traj).__name__}.")
    if log is not None and not isinstance(log, TrackingLog):
        raise InputError("log", f"expected a TrackingLog or None, got {type(log).__name__}.")
    if rotation_unit not in ("deg", "rad"):
        raise InputError("rotation_unit", f"expected 'deg' or 'rad', got {rotation_unit!r}.")
    if fig is None:
        fig = plt.figure(figsize=(13, 14))
    grid = fig.subplots(4, 2, sharex=True)
    joints_src = log if log is not None else traj
    plot_joints(joints_src, ax=(grid[0, 0], grid[1, 0]))
    series = _task_series(traj) + (_task_series(log) if log is not None else [])
    _draw_task_error([grid[0, 1], grid[1, 1]], ["position", "rotation"], series, rotation_unit)
    plot_conditioning(traj, ax=(grid[2, 0], grid[2, 1]))
    plot_rate_limits(traj, qdot_max, ax=grid[3, 0])
    if log is not None:
        plot_torques(log, ax=grid[3, 1])
    else:
        a = grid[3, 1]
        drawn = False
        if traj.n_active is not None:
            a.step(traj.t, traj.n_active, where="post", color="C3", label="active bounds")
            drawn = True
        if traj.deviation is not None and np.any(np.isfinite(traj.deviation)):
            b = a.twinx()
            b.semilogy(traj.t, np.maximum(traj.deviation, 1e-18), color="C5", lw=1.0)
            b.set_ylabel("|θ̇_QP − θ̇_closed|∞", color="C5")
            drawn = True
        if not drawn:
            _unavailable(a, "solver diagnostics")
        a.set_ylabel("joints at a bound")
        a.set_title("QP diagnostics", fontsize="medium")
        a.grid(True, alpha=0.3)
    for a in grid[-1]:
        a.set_xlabel("t [s]")
    for a in grid[:-1].ravel():
        a.set_xlabel("")
    if title is None:
        parts = [p for p in (log.robot_name if log is not None else "", traj.method) if p]
        title = " — ".join(parts) if parts else "qprr trajectory"
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, path)
