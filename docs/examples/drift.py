"""Problem 1, open-loop drift, and its remedy: the closed-loop gain K.

Run from the repository root: ``python docs/examples/drift.py``. Euler resolved rate on a Panda
circle, open loop (K = 0) at two steps and closed loop ξ + K·log(g(θ)⁻¹g*(t)) for several
gains. It prints the task errors and writes docs/figures/drift.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import plot_task_error, save_figure

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "drift.png"

robot = qprr.Robot.load("panda")
q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])
g0 = robot.fk(q0)
# One turn of a 10 cm circle in 2 s, the orientation turning with the radius about z.
circle = qprr.Circle.from_start(g0, g0[:3, 3] + [0.0, 0.1, 0.0], 2.0, normal=(0, 0, 1),
                                orientation="following")

runs = [(0.02, 0.0), (0.01, 0.0), (0.02, 1.0), (0.02, 10.0), (0.02, 30.0), (0.02, 120.0)]
trajs = {}
print(f"{'dt [s]':>7} {'K [1/s]':>8} {'K·dt':>5} {'max |p-p*| [mm]':>16} "
      f"{'final [mm]':>11} {'final angle [mrad]':>19}")
for dt, gain in runs:
    traj = qprr.resolved_rate(robot, circle, q0, qprr.MoorePenrose(), dt=dt, gain=gain)
    trajs[dt, gain] = traj
    print(f"{dt:7.2f} {gain:8.0f} {gain * dt:5.2f} {1e3 * traj.position_error.max():16.3f} "
          f"{1e3 * traj.position_error[-1]:11.3f} {1e3 * traj.rotation_error[-1]:19.3f}")

# The open-loop error grows along the path: mean error over each third of the circle.
e = trajs[0.02, 0.0].position_error
thirds = [1e3 * part.mean() for part in np.array_split(e, 3)]
print("open loop, dt = 0.02 s: mean error per third of the path "
      + " / ".join(f"{x:.2f}" for x in thirds) + " mm")

fig = Figure(figsize=(8, 5.5))
axes = fig.subplots(2, 1, sharex=True)
for dt, gain in [(0.02, 0.0), (0.02, 1.0), (0.02, 10.0), (0.02, 30.0)]:
    plot_task_error(trajs[dt, gain], ax=axes)  # draws "planned vs desired" on both panels
    for ax in axes:
        ax.get_lines()[-1].set_label("open loop (K = 0)" if gain == 0 else f"K = {gain:.0f} /s")
        ax.get_lines()[-1].set_linestyle("-")
for ax, floor in zip(axes, (1e-2, 1e-2), strict=True):  # mm, deg (the error is 0 at t = 0)
    ax.set_yscale("log")
    ax.set_ylim(bottom=floor)
axes[0].legend(fontsize="small", loc="lower right", ncol=2)
axes[1].get_legend().remove()
axes[0].set_title("Panda circle, Euler, Δt = 0.02 s: drift and the closed-loop gain",
                  fontsize="medium")
save_figure(fig, FIGURE)
print("wrote docs/figures/drift.png")
