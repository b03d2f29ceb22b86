"""From waypoints to MuJoCo: every step of the method on the Panda, with its figures.

Run from the repository root: ``python docs/examples/pipeline.py``. It writes
docs/figures/pipeline_*.png and docs/figures/pipeline.gif and prints the numbers quoted on the
"From waypoints to MuJoCo" page.
"""

import os
import time
from pathlib import Path

import numpy as np

import qprr
from qprr.demo import demo_path
from qprr.plot import plot_joints, plot_summary, plot_task_error
from qprr.render import render_video

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")

# 1. Desired motion: the demo's line-then-circle, as closely spaced waypoints g*(t_k).
robot = qprr.Robot.load("panda")
path = demo_path(robot)
waypoints = path.sample(0.01)
xi = waypoints.twists(method="log", frame="body")  # ξ^b_k = log(g_k⁻¹ g_{k+1}) / Δt_k
print(f"{waypoints.n} waypoints over {waypoints.duration:.1f} s; "
      f"peak body twist |v| = {np.abs(xi[:, :3]).max():.3f} m/s, "
      f"|ω| = {np.abs(xi[:, 3:]).max():.3f} rad/s")

# 2.-3. One checked QP per step (Damped + joint limits), integrated by RK4.
limits = qprr.JointLimits.from_robot(robot)
start = time.perf_counter()
traj = qprr.resolved_rate(robot, waypoints, robot.home, qprr.Damped(rho=0.02),
                          integrator="rk4", limits=limits, gain=5.0)
print(f"resolved rate: {len(traj)} samples in {time.perf_counter() - start:.2f} s, "
      f"max cross-check deviation {np.nanmax(traj.deviation):.1e} rad/s, "
      f"max planned error {1e3 * traj.position_error.max():.3f} mm")

# 4. Cubic Hermite spline through (t_k, θ_k, θ̇_k).
spline = traj.spline()
t_mid = 0.5 * (traj.t[100] + traj.t[101])
print(f"spline between samples: θ*(t) at t = {t_mid:.3f} s is {np.round(spline.q(t_mid), 4)}")

# 5. PD tracking in MuJoCo with gravity compensation, at the model's 1 kHz.
log = qprr.track(robot, spline, desired=path.pose)
s = log.summary()
print(f"tracking: joint error rms {s['rms_joint_error']:.2e} rad, EE error vs desired "
      f"rms {1e3 * s['rms_position_error_desired']:.3f} mm / max "
      f"{1e3 * s['max_position_error_desired']:.3f} mm, peak torque {s['peak_torque']:.1f} N·m")

plot_joints(log, path=FIGURES / "pipeline_joints.png")
plot_task_error(log, path=FIGURES / "pipeline_errors.png")
plot_summary(traj, log, FIGURES / "pipeline_summary.png", qdot_max=robot.qdot_max)
trace = np.array([path.pose(t)[:3, 3] for t in np.linspace(0.0, path.duration, 200)])
render_video(robot, log, FIGURES / "pipeline.gif", fps=8, width=640, height=480,
             trace=trace, shadows=False)
print("wrote docs/figures/pipeline_{joints,errors,summary}.png and pipeline.gif")
