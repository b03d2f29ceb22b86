"""Convergence order of the integrators: Euler is first order, RK4 fourth order.

Run from the repository root: ``python docs/examples/convergence.py``. It prints the end task
error of a rotating Panda straight line for Euler, RK4 and RK45 at several steps Δt, with the
ratio between successive halvings, and writes docs/figures/convergence.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no GUI backend, Agg when saving

import qprr

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "convergence.png"

robot = qprr.Robot.load("panda")
q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])  # EE rotation angle ≈ 1.42 rad
g0 = robot.fk(q0)
g1 = g0.copy()
g1[:3, 3] += [0.10, 0.08, -0.08]                                        # 15 cm ...
g1[:3, :3] = qprr.lie.rotation_exp(np.array([0.3, -0.4, 0.5])) @ g0[:3, :3]  # ... and 0.71 rad
path = qprr.StraightLine(g0, g1, duration=1.0)                          # screw, quintic timing

steps = [0.04, 0.02, 0.01, 0.005]
errors = {}  # (integrator, dt) -> (position error at t = T [m], rotation error [rad])
print(f"{'integrator':<10} {'dt [s]':>7} {'|p - p*| [m]':>13} {'ratio':>6} "
      f"{'angle [rad]':>12} {'ratio':>6}")
for integrator in ("euler", "rk4", "rk45"):
    for i, dt in enumerate(steps):
        traj = qprr.resolved_rate(robot, path, q0, qprr.MoorePenrose(), dt=dt,
                                  integrator=integrator)
        errors[integrator, dt] = (traj.position_error[-1], traj.rotation_error[-1])
        ratio = ["", ""]
        if i and integrator != "rk45":  # RK45 is adaptive: its error does not follow Δt
            prev = errors[integrator, steps[i - 1]]
            ratio = [f"{p / c:6.1f}" for p, c in zip(prev, errors[integrator, dt], strict=True)]
        p, r = errors[integrator, dt]
        print(f"{integrator:<10} {dt:7.3f} {p:13.2e} {ratio[0]:>6} {r:12.2e} {ratio[1]:>6}")

fig = Figure(figsize=(6.4, 4.2))
ax = fig.subplots()
dts = np.array(steps)
for integrator, marker in (("euler", "o"), ("rk4", "s"), ("rk45", "^")):
    e = [errors[integrator, dt][0] for dt in steps]
    ax.loglog(dts, e, marker=marker, label=integrator)
for order, integrator in ((1, "euler"), (4, "rk4")):
    ref = 5.0 * errors[integrator, steps[0]][0] * (dts / dts[0]) ** order  # slope guide
    ax.loglog(dts, ref, color="0.4", ls="--", lw=1.0)
    ax.annotate("slope 4" if order == 4 else "slope 1", (dts[1], ref[1]),
                textcoords="offset points", xytext=(-10, 8), fontsize="small", color="0.3")
ax.set_xlabel("Δt [s]")
ax.set_ylabel("end position error ‖p(θ_N) − p*(T)‖ [m]")
ax.set_title("Panda, rotating straight line: position error at the end", fontsize="medium")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
FIGURE.parent.mkdir(parents=True, exist_ok=True)
fig.savefig(FIGURE, dpi=120, bbox_inches="tight")
print("wrote docs/figures/convergence.png")
