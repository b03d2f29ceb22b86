"""What every figure shares: the Agg backend when headless, axes handling, saving."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

if (
    sys.platform.startswith("linux")
    and not os.environ.get("DISPLAY")
    and not os.environ.get("WAYLAND_DISPLAY")
    and not os.environ.get("MPLBACKEND")
    and "matplotlib.pyplot" not in sys.modules
):
    matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from qprr.errors import InputError
from qprr.tracklog import TrackingLog
from qprr.trajectory import JointTrajectory

_SAVE_SUFFIXES = (".png", ".svg", ".pdf")
_AxesArg = Axes | Sequence[Axes] | None


# -- helpers ----------------------------------------------------------------------------------


def _axes(ax: _AxesArg, count: int, fig: Figure | None,
          figsize: tuple[float, float]) -> tuple[Figure, list[Axes]]:
    """The figure and ``count`` axes to draw on: the given ones, or new stacked subplots."""
    if ax is None:
        if fig is None:
            fig = plt.figure(figsize=figsize)
        made = fig.subplots(count, 1, sharex=True, squeeze=False)
        return fig, list(made[:, 0])
    axes = [ax] if isinstance(ax, Axes) else list(ax)
    if len(axes) != count or not all(isinstance(a, Axes) for a in axes):
        raise InputError("ax", f"expected {count} matplotlib Axes, got {ax!r}.")
    owner: Any = axes[0].figure
    while owner is not None and not isinstance(owner, Figure):
        owner = getattr(owner, "figure", None)  # a SubFigure: climb to the root figure
    if owner is None:
        raise InputError("ax", "the Axes do not belong to a figure.")
    return owner, axes


def _which(which: str, options: tuple[str, str], ax: _AxesArg) -> list[str]:
    """Quantities to draw: both options, or one of them."""
    if which == "both":
        if isinstance(ax, Axes):
            raise InputError("ax", f"a single Axes needs which={options[0]!r} or "
                                   f"{options[1]!r}; pass two Axes for both.")
        return list(options)
    if which not in options:
        raise InputError("which", f"expected 'both', {options[0]!r} or {options[1]!r}, "
                                  f"got {which!r}.")
    return [which]


def save_figure(fig: Figure, path: str | os.PathLike[str] | None) -> Figure:
    """Save ``fig`` to ``path`` (PNG, SVG or PDF by suffix; parent folders are created).

    Returns:
        ``fig``, unchanged.
    """
    if path is None:
        return fig
    p = Path(path)
    if p.suffix.lower() not in _SAVE_SUFFIXES:
        raise InputError("path", f"unsupported figure format {p.suffix!r}; use one of "
                                 f"{list(_SAVE_SUFFIXES)}.")
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=120, bbox_inches="tight")
    return fig


def _names(obj: Any, n: int) -> list[str]:
    names = list(getattr(obj, "joint_names", []) or [])
    return names if len(names) == n else [f"θ{i + 1}" for i in range(n)]


def _colors(n: int) -> list[Any]:
    cmap = plt.get_cmap("tab10" if n <= 10 else "tab20")
    return [cmap(i % cmap.N) for i in range(n)]


def _legend(ax: Axes, n: int) -> None:
    ax.legend(fontsize="x-small", ncol=min(n, 4), loc="upper right", framealpha=0.7)


def _unavailable(ax: Axes, what: str) -> None:
    ax.text(0.5, 0.5, f"{what}: not available", transform=ax.transAxes, ha="center",
            va="center", color="0.4")


def _check_kind(obj: Any, name: str = "traj_or_log") -> None:
    if not isinstance(obj, (JointTrajectory, TrackingLog)):
        raise InputError(name, f"expected a JointTrajectory or TrackingLog, got "
                               f"{type(obj).__name__}.")


# -- joints -----------------------------------------------------------------------------------
