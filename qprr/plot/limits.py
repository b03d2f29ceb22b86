"""Joint rates and torques against their limits."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from qprr.errors import InputError
from qprr.plot.common import _axes, _check_kind, _colors, _legend, _names, save_figure
from qprr.tracklog import TrackingLog
from qprr.trajectory import JointTrajectory


def _limit_vector(limit: Any, n: int, name: str) -> np.ndarray | None:
    if limit is None:
        return None
    a = np.asarray(limit, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,) or np.any(np.isnan(a)) or np.any(a <= 0):
        raise InputError(name, f"expected a positive scalar or ({n},) array, got {limit!r}.")
    return a


def _draw_against_limits(a: Axes, t: np.ndarray, y: np.ndarray, lim: np.ndarray | None,
                         names: list[str], normalized: bool, unit: str, symbol: str) -> None:
    n = y.shape[1]
    colors = _colors(n)
    finite = np.isfinite(lim) if lim is not None else np.zeros(n, dtype=bool)
    if normalized and lim is not None and np.any(finite):
        for j in np.flatnonzero(finite):
            a.plot(t, np.abs(y[:, j]) / lim[j], color=colors[j], lw=1.2, label=names[j])
        a.axhline(1.0, color="k", ls="--", lw=1.0, label="limit")
        a.set_ylabel(f"|{symbol}| / {symbol}_max")
    else:
        for i in range(n):
            a.plot(t, np.abs(y[:, i]), color=colors[i], lw=1.2, label=names[i])
        if lim is not None and np.any(finite):
            levels = np.unique(lim[finite])
            for level in levels:
                idx = np.flatnonzero(np.isclose(lim, level))
                color = colors[idx[0]] if levels.size > 1 and idx.size == 1 else "k"
                a.axhline(level, color=color, ls="--", lw=1.0)
            a.plot([], [], color="k", ls="--", lw=1.0, label="limit")
        a.set_ylabel(f"|{symbol}| [{unit}]")
    a.grid(True, alpha=0.3)
    _legend(a, n + 1)


def plot_rate_limits(
    traj: JointTrajectory | TrackingLog,
    qdot_max: float | np.ndarray | None,
    *,
    normalized: bool = False,
    ax: Axes | None = None,
    fig: Figure | None = None,
    path: str | os.PathLike[str] | None = None,
) -> Figure:
    """Joint rates |θ̇_i(t)| against the velocity limits θ̇_max,i (dashed).

    Args:
        traj: A planned trajectory (or a tracking log: its measured θ̇).
        qdot_max: Limits, scalar or (n,) (e.g. ``robot.qdot_max``; inf entries are not drawn),
            or None for no limit lines.
        normalized: Plot |θ̇_i| / θ̇_max,i against 1 instead.
        ax: Axes to draw on; None → a new figure.
        fig: Figure to add the axes to when ``ax`` is None.
        path: Save the figure here.

    Returns:
        The figure.
    """
    _check_kind(traj, "traj")
    n = traj.qdot.shape[1]
    lim = _limit_vector(qdot_max, n, "qdot_max")
    fig, (a,) = _axes(ax, 1, fig, (9, 3.2))
    _draw_against_limits(a, traj.t, traj.qdot, lim, _names(traj, n), normalized, "rad/s", "θ̇")
    a.set_title("joint rates vs limits", fontsize="medium")
    a.set_xlabel("t [s]")
    return save_figure(fig, path)


def plot_torques(
    log: TrackingLog,
    *,
    normalized: bool = True,
    ax: Axes | None = None,
    fig: Figure | None = None,
    path: str | os.PathLike[str] | None = None,
) -> Figure:
    """Actuator torques |τ_i(t)| of a tracking run against the torque limits.

    Args:
        log: A tracking run.
        normalized: Plot |τ_i| / τ_max,i against 1 (joints with a finite limit), else N m.
        ax: Axes to draw on; None → a new figure.
        fig: Figure to add the axes to when ``ax`` is None.
        path: Save the figure here.

    Returns:
        The figure.
    """
    if not isinstance(log, TrackingLog):
        raise InputError("log", f"expected a TrackingLog, got {type(log).__name__}.")
    fig, (a,) = _axes(ax, 1, fig, (9, 3.2))
    lim = log.torque_limit if log.torque_limit.size == log.n else None
    _draw_against_limits(a, log.t, log.torque, lim, _names(log, log.n), normalized, "N m", "τ")
    a.set_title("actuator torques", fontsize="medium")
    a.set_xlabel("t [s]")
    return save_figure(fig, path)


# -- summary ----------------------------------------------------------------------------------
