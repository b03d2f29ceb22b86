"""Joint trajectories, task errors and conditioning over time."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from qprr.errors import InputError
from qprr.plot.common import (
    _axes,
    _AxesArg,
    _check_kind,
    _colors,
    _legend,
    _names,
    _unavailable,
    _which,
    save_figure,
)
from qprr.tracklog import TrackingLog
from qprr.trajectory import JointTrajectory


def plot_joints(
    traj_or_log: JointTrajectory | TrackingLog,
    *,
    which: str = "both",
    ax: _AxesArg = None,
    fig: Figure | None = None,
    path: str | os.PathLike[str] | None = None,
) -> Figure:
    """Joint angles θ_i(t) and rates θ̇_i(t), against their references for a tracking log.

    For a :class:`TrackingLog`: actual θ (solid) vs θ*(t) (dashed), and θ̇ vs θ̇*(t). For a
    :class:`JointTrajectory`: its samples θ_k, θ̇_k.

    Args:
        traj_or_log: A planned trajectory or a tracking run.
        which: ``"both"`` (two panels), ``"q"`` or ``"qdot"`` (one panel).
        ax: Axes to draw on: two for ``"both"``, one otherwise; None → a new figure.
        fig: Figure to add the subplots to when ``ax`` is None.
        path: Save the figure here (``.png``/``.svg``/``.pdf``).

    Returns:
        The figure.
    """
    _check_kind(traj_or_log)
    panels = _which(which, ("q", "qdot"), ax)
    fig, axes = _axes(ax, len(panels), fig, (9, 3.2 * len(panels)))
    obj = traj_or_log
    n = obj.q.shape[1]
    names, colors = _names(obj, n), _colors(n)
    is_log = isinstance(obj, TrackingLog)
    marker = "." if not is_log and len(obj.t) <= 80 else None
    for a, panel in zip(axes, panels, strict=True):
        actual = obj.q if panel == "q" else obj.qdot
        for i in range(n):
            a.plot(obj.t, actual[:, i], color=colors[i], marker=marker, ms=3, lw=1.3,
                   label=names[i])
        if isinstance(obj, TrackingLog):
            ref = obj.q_ref if panel == "q" else obj.qdot_ref
            for i in range(n):
                a.plot(obj.t, ref[:, i], color=colors[i], ls="--", lw=1.0, alpha=0.8)
            a.plot([], [], color="0.3", ls="--", lw=1.0, label="reference")
        a.set_ylabel("θ [rad]" if panel == "q" else "θ̇ [rad/s]")
        a.grid(True, alpha=0.3)
        _legend(a, n + is_log)
    axes[0].set_title("joint angles" + (" (solid: MuJoCo, dashed: reference)" if is_log
                                        else " (planned)"), fontsize="medium")
    axes[-1].set_xlabel("t [s]")
    return save_figure(fig, path)


# -- task-space error -------------------------------------------------------------------------


def _task_series(obj: JointTrajectory | TrackingLog) -> list[tuple[str, Any, Any, Any, str]]:
    """(label, t, position error, rotation error, line style) series of an object."""
    if isinstance(obj, TrackingLog):
        out = [("tracked vs planned", obj.t, obj.position_error_planned,
                obj.rotation_error_planned, "-")]
        if np.any(np.isfinite(obj.position_error_desired)):
            out.append(("tracked vs desired", obj.t, obj.position_error_desired,
                        obj.rotation_error_desired, "-"))
        return out
    return [("planned vs desired", obj.t, obj.position_error, obj.rotation_error, "--")]


def _draw_task_error(axes: list[Axes], panels: list[str], series: list[Any],
                     rotation_unit: str) -> None:
    scale = np.degrees(1.0) if rotation_unit == "deg" else 1.0
    for a, panel in zip(axes, panels, strict=True):
        drawn = 0
        for label, t, pe, re, ls in series:
            y = pe if panel == "position" else re
            if y is None or not np.any(np.isfinite(y)):
                continue
            y = np.asarray(y) * (1e3 if panel == "position" else scale)
            a.plot(t, y, ls=ls, lw=1.3, label=label)
            drawn += 1
        if drawn == 0:
            _unavailable(a, f"{panel} error")
        else:
            a.legend(fontsize="x-small", loc="upper right", framealpha=0.7)
        a.set_ylabel("‖p − p*‖ [mm]" if panel == "position"
                     else f"rotation error [{rotation_unit}]")
        a.grid(True, alpha=0.3)
    axes[0].set_title("end-effector error", fontsize="medium")
    axes[-1].set_xlabel("t [s]")


def plot_task_error(
    traj_or_log: JointTrajectory | TrackingLog,
    *,
    rotation_unit: str = "deg",
    which: str = "both",
    ax: _AxesArg = None,
    fig: Figure | None = None,
    path: str | os.PathLike[str] | None = None,
) -> Figure:
    """End-effector position error (mm) and rotation error over time.

    Position error ‖p − p*‖ and rotation angle ‖log(RᵀR*)‖ (Lynch & Park eq. 3.58). For a
    :class:`JointTrajectory`: the planned pose vs the desired one. For a :class:`TrackingLog`:
    the MuJoCo pose vs the FK of the planned joints, and vs the desired motion when known.

    Args:
        traj_or_log: A planned trajectory or a tracking run.
        rotation_unit: ``"deg"`` or ``"rad"``.
        which: ``"both"``, ``"position"`` or ``"rotation"``.
        ax: Axes to draw on (two for ``"both"``); None → a new figure.
        fig: Figure to add the subplots to when ``ax`` is None.
        path: Save the figure here.

    Returns:
        The figure.
    """
    _check_kind(traj_or_log)
    if rotation_unit not in ("deg", "rad"):
        raise InputError("rotation_unit", f"expected 'deg' or 'rad', got {rotation_unit!r}.")
    panels = _which(which, ("position", "rotation"), ax)
    fig, axes = _axes(ax, len(panels), fig, (9, 3.0 * len(panels)))
    _draw_task_error(axes, panels, _task_series(traj_or_log), rotation_unit)
    return save_figure(fig, path)


# -- conditioning -----------------------------------------------------------------------------


def plot_conditioning(
    traj: JointTrajectory,
    *,
    which: str = "both",
    log_scale: bool = False,
    ax: _AxesArg = None,
    fig: Figure | None = None,
    path: str | os.PathLike[str] | None = None,
) -> Figure:
    """σ_min(J(θ_k)) and Yoshikawa manipulability √det(JJᵀ) along the trajectory.

    Args:
        traj: A planned trajectory (fields ``sigma_min``/``manipulability`` may be None, then
            the panel says "not available").
        which: ``"both"``, ``"sigma_min"`` or ``"manipulability"``.
        log_scale: Logarithmic y axes.
        ax: Axes to draw on (two for ``"both"``); None → a new figure.
        fig: Figure to add the subplots to when ``ax`` is None.
        path: Save the figure here.

    Returns:
        The figure.
    """
    if not isinstance(traj, JointTrajectory):
        raise InputError("traj", f"expected a JointTrajectory, got {type(traj).__name__}.")
    panels = _which(which, ("sigma_min", "manipulability"), ax)
    fig, axes = _axes(ax, len(panels), fig, (9, 3.0 * len(panels)))
    labels = {"sigma_min": "σ_min(J)", "manipulability": "√det(JJᵀ)"}
    for a, panel in zip(axes, panels, strict=True):
        y = getattr(traj, panel)
        if y is None or not np.any(np.isfinite(y)):
            _unavailable(a, labels[panel])
        else:
            a.plot(traj.t, y, color="C2" if panel == "sigma_min" else "C4", lw=1.3)
            if log_scale and np.all(np.asarray(y)[np.isfinite(y)] > 0):
                a.set_yscale("log")
        a.set_ylabel(labels[panel])
        a.grid(True, alpha=0.3)
    axes[0].set_title("Jacobian conditioning", fontsize="medium")
    axes[-1].set_xlabel("t [s]")
    return save_figure(fig, path)


# -- rate and torque limits -------------------------------------------------------------------
