"""Acceleration limits: a line started at full speed, planned with and without q̈_max.

Run from the repository root: ``python docs/examples/acceleration.py``. The Panda starts at
rest on a straight line timed linearly (constant speed from t = 0: the reference twist jumps
from 0 to its cruise value at the first step, and back to 0 after the end). Without
acceleration limits the first planned rate jumps with it; with ``JointLimits(...,
qddot_max=3)`` every step also bounds |θ̇ − θ̇_prev| ≤ q̈_max·Δt, starting from ``qdot0`` = 0,
so the rates ramp up; the damped variant trades the task error this costs, and the
closed-loop gain brings the hand back onto the path. It writes docs/figures/acceleration.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import save_figure

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "acceleration.png"

robot = qprr.Robot.load("panda")
q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])
g0 = robot.fk(q0)
g1 = g0.copy()
g1[:3, 3] += [0.15, 0.10, -0.10]
path = qprr.StraightLine(g0, g1, duration=1.0, timing="linear")  # 0.21 m/s from t = 0
dt, a = 0.01, 3.0  # step (s), acceleration limit (rad/s², every joint)
variant = qprr.Damped(rho=0.05)
plain = qprr.JointLimits.from_robot(robot)
limited = qprr.JointLimits(robot.q_min, robot.q_max, robot.qdot_max, names=robot.joint_names,
                           qddot_max=a)

runs = {}
for integrator in ("euler", "rk4"):
    for label, limits in (("no q̈ limit", plain), (f"q̈_max = {a:g} rad/s²", limited)):
        traj = qprr.resolved_rate(robot, path, q0, variant, dt=dt, integrator=integrator,
                                  limits=limits, gain=5.0, qdot0=np.zeros(robot.n))
        runs[integrator, label] = traj
        # The stored rates, from qdot0 = 0 to the first and then step to step:
        rates = np.vstack([np.zeros(robot.n), traj.qdot])
        worst = np.abs(np.diff(rates, axis=0)).max() / dt
        # ... and the rates implied by consecutive positions (Euler: the step rates).
        implied = np.vstack([np.zeros(robot.n), np.diff(traj.q, axis=0) / dt])
        worst_implied = np.abs(np.diff(implied, axis=0)).max() / dt
        print(f"{integrator:5s} {label:20s}: max |Δθ̇|/Δt = {worst:7.2f} rad/s² (stored rates), "
              f"{worst_implied:7.2f} rad/s² (from positions); max task error "
              f"{1e3 * traj.position_error.max():.2f} mm, at the end "
              f"{1e3 * traj.position_error[-1]:.3f} mm")

fig = Figure(figsize=(9, 3.4), layout="constrained")
ax1, ax2 = fig.subplots(1, 2)
for (integrator, label), traj in runs.items():
    if integrator != "euler":
        continue
    style = "-" if "no" in label else "--"
    ax1.plot(traj.t, traj.qdot[:, 1], style, label=f"joint 2, {label}")
    ax1.plot(traj.t, traj.qdot[:, 3], style, label=f"joint 4, {label}")
    ax2.semilogy(traj.t, np.maximum(traj.position_error, 1e-12), style, label=label)
ax1.set(xlabel="t (s)", ylabel="θ̇ (rad/s)", title="planned rates (Euler, Δt = 10 ms)")
ax1.legend(fontsize=7)
ax2.set(xlabel="t (s)", ylabel="position error (m)", title="task error (closed loop K = 5/s)")
ax2.legend(fontsize=7)
save_figure(fig, FIGURE)
print(f"wrote {FIGURE.name}")
