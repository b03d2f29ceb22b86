"""Waypoint twists from the SE(3) log vs the naive difference of a vectorized pose.

Run from the repository root: ``python docs/examples/log_vs_naive.py``. On a Panda straight
line whose orientation stays about 1.4 rad from the base frame's (far from the half-turn
where rotation vectors wrap), it compares the end task error of twist="log" and
twist="naive" for Euler and RK4, in the body and spatial frames, and shows the wrap on a path
from the home pose. It writes docs/figures/log_vs_naive.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from scipy.spatial.transform import Rotation

import qprr
from qprr.lie import rotation_angles
from qprr.plot import plot_task_error, save_figure

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "log_vs_naive.png"

robot = qprr.Robot.load("panda")
q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])
g0 = robot.fk(q0)
g1 = g0.copy()
g1[:3, 3] += [0.10, 0.08, -0.08]
g1[:3, :3] = qprr.lie.rotation_exp(np.array([0.3, -0.4, 0.5])) @ g0[:3, :3]
path = qprr.StraightLine(g0, g1, duration=1.0)

# How far the rotation vector r(t) is from the origin, and how far B(r) is from I: ω_s = B(r)ṙ,
# B = I + (1 − cos θ)/θ²[r] + (θ − sin θ)/θ³[r]², θ = ‖r‖; "naive" takes ω = ṙ.
ts = np.linspace(0.0, 1.0, 101)
R = path.poses(ts)[:, :3, :3]
angle = rotation_angles(R)
r = Rotation.from_matrix(R).as_rotvec()


def b_minus_identity(v: np.ndarray) -> float:
    th = float(np.linalg.norm(v))
    K = qprr.lie.skew(v)
    return float(np.linalg.norm((1 - np.cos(th)) / th**2 * K + (th - np.sin(th)) / th**3 * K @ K,
                                2))


gap = [b_minus_identity(v) for v in r]
print(f"rotation angle of R(t): {angle.min():.3f} … {angle.max():.3f} rad; "
      f"‖B(r) − I‖ = {min(gap):.3f} … {max(gap):.3f}")

# End errors at t = T, position [m] and rotation [rad].
print()
print(f"{'integrator':<10} {'frame':<8} {'dt [s]':>6} | {'log: |p-p*|':>11} {'angle':>9} | "
      f"{'naive: |p-p*|':>13} {'angle':>9} | {'angle ratio':>11}")
trajs = {}
for integrator in ("euler", "rk4"):
    for frame in ("body", "spatial"):
        for dt in (0.04, 0.02, 0.01):
            row = {}
            for twist in ("log", "naive"):
                traj = qprr.resolved_rate(robot, path, q0, qprr.MoorePenrose(), dt=dt,
                                          integrator=integrator, twist=twist, frame=frame)
                trajs[integrator, frame, dt, twist] = traj
                row[twist] = (traj.position_error[-1], traj.rotation_error[-1])
            print(f"{integrator:<10} {frame:<8} {dt:6.2f} | {row['log'][0]:11.2e} "
                  f"{row['log'][1]:9.2e} | {row['naive'][0]:13.2e} {row['naive'][1]:9.2e} | "
                  f"{row['naive'][1] / row['log'][1]:11.3g}")

# The wrap: from the home pose (a half-turn about an axis in the x–y plane), rotating 0.3 rad
# about the flange x axis carries the angle across π, and the rotation vector jumps.
home = robot.fk(robot.home)
turned = home.copy()
turned[:3, :3] = home[:3, :3] @ qprr.lie.rotation_exp(np.array([0.3, 0.0, 0.0]))
turned[:3, 3] += [0.05, 0.0, 0.0]
wrap_path = qprr.StraightLine(home, turned, duration=1.0)
waypoints = wrap_path.sample(0.02)
w_log = np.linalg.norm(waypoints.twists("log")[:, 3:], axis=1)
w_naive = np.linalg.norm(waypoints.twists("naive")[:, 3:], axis=1)
print()
print(f"wrap (home pose, a half-turn, turned 0.3 rad about flange x): peak |ω| log "
      f"{w_log.max():.2f} rad/s, naive {w_naive.max():.1f} rad/s at step "
      f"{int(np.argmax(w_naive))}")
for twist in ("log", "naive"):
    traj = qprr.resolved_rate(robot, waypoints, robot.home, qprr.Damped(rho=0.01), twist=twist)
    print(f"  {twist:<5}: end error {1e3 * traj.position_error[-1]:7.2f} mm, "
          f"{traj.rotation_error[-1]:.3f} rad, peak |θ̇| {np.abs(traj.qdot).max():6.1f} rad/s")

fig = Figure(figsize=(8, 5.5))
axes = fig.subplots(2, 1, sharex=True)
for key, label in [(("euler", "body", 0.02, "naive"), "naive, Euler"),
                   (("rk4", "body", 0.02, "naive"), "naive, RK4"),
                   (("euler", "body", 0.02, "log"), "log, Euler"),
                   (("rk4", "body", 0.02, "log"), "log, RK4")]:
    plot_task_error(trajs[key], ax=axes)
    for ax in axes:
        line = ax.get_lines()[-1]
        line.set_label(label)
        line.set_linestyle("-" if key[3] == "log" else "--")
for ax in axes:
    ax.set_yscale("log")
    ax.set_ylim(bottom=1e-9)
axes[0].legend(fontsize="small", loc="lower right", ncol=2)
axes[1].get_legend().remove()
axes[0].set_title("Panda, rotating line, body frame, Δt = 0.02 s: log vs naive twists",
                  fontsize="medium")
save_figure(fig, FIGURE)
print("wrote docs/figures/log_vs_naive.png")
