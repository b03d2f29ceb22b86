"""Matplotlib figures of planned trajectories and MuJoCo tracking runs.

Every function draws on the given ``ax`` (an Axes, or a sequence of Axes for multi-panel
plots) or on a new figure (``fig``, or a new pyplot figure), saves it when ``path`` is given
(PNG, SVG or PDF by suffix) and returns the :class:`~matplotlib.figure.Figure`. Nothing calls
``plt.show()``; close figures with ``plt.close(fig)`` when done.

On Linux with no ``DISPLAY``/``WAYLAND_DISPLAY`` and no ``MPLBACKEND`` chosen (Jupyter sets
one), importing this module selects the non-interactive Agg backend.
"""

from qprr.plot.common import save_figure  # first: it picks the Agg backend when headless
from qprr.plot.limits import plot_rate_limits, plot_torques
from qprr.plot.summary import plot_summary
from qprr.plot.trajectory import plot_conditioning, plot_joints, plot_task_error

__all__ = [
    "plot_conditioning",
    "plot_joints",
    "plot_rate_limits",
    "plot_summary",
    "plot_task_error",
    "plot_torques",
    "save_figure",
]
