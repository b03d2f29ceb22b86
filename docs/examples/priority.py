"""Strict task priority on the Panda: the end-effector position (level 1) is kept while the
orientation (level 2) and a posture (level 3) give way to the velocity limits.

Run from the repository root: ``python docs/examples/priority.py``. The path translates the
end-effector by 25 cm and turns it by 2 rad about the vertical in 1.5 s, with the joint
velocity limits at 40 % of the model's, too slow for the whole pose. The same motion is
planned (a) as the hierarchy position > orientation > posture (qprr.resolved_rate_priority)
and (b) as one pose task (qprr.resolved_rate, Damped). It prints the errors and the
per-level residuals, and writes docs/figures/priority.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import save_figure
from qprr.priority import task_residuals

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "priority.png"
DT = 0.01
GAIN = 10.0

robot = qprr.Robot.load("panda")
q0 = robot.home
g0 = robot.fk(q0)
g1 = g0.copy()
g1[:3, 3] += [0.0, 0.25, 0.0]
g1[:3, :3] = qprr.lie.rotation_exp(np.array([0.0, 0.0, 2.0])) @ g0[:3, :3]
path = qprr.StraightLine(g0, g1, duration=1.5)
model = qprr.JointLimits.from_robot(robot)
limits = qprr.JointLimits(model.q_min, model.q_max, 0.4 * model.qdot_max)

# (a) the hierarchy: position > orientation > posture
tasks = [qprr.PositionTask(path, gain=GAIN), qprr.OrientationTask(path, gain=GAIN),
         qprr.PostureTask(q0, gain=2.0)]
prio = qprr.resolved_rate_priority(robot, tasks, q0, qprr.MoorePenrose(), dt=DT, limits=limits)
res = task_residuals(robot, tasks, prio)

# (b) one pose task, the same limits and gain
single = qprr.resolved_rate(robot, path, q0, qprr.Damped(rho=0.05), dt=DT, limits=limits,
                            gain=GAIN)

print(f"{'plan':<28} {'max position error':>19} {'max rotation error':>19} {'active':>7}")
for name, traj in (("priority (Moore–Penrose)", prio), ("single pose task (Damped)", single)):
    print(f"{name:<28} {1e3 * traj.position_error.max():>16.3f} mm "
          f"{np.degrees(traj.rotation_error.max()):>15.2f} deg {int(traj.n_active.max()):>7}")


def rounded(x: float) -> str:
    """Values at round-off level vary from run to run: printed as such."""
    return "< 1e-12" if abs(x) < 1e-12 else f"{x:.1e}"


print(f"priority, level residuals ‖J_kθ̇ − ξ_k‖ (max over the samples): position "
      f"{rounded(res[:, 0].max())} m/s, orientation {res[:, 1].max():.2f} rad/s, posture "
      f"{res[:, 2].max():.2f} rad/s")
print(f"largest check deviation along the plan: {rounded(np.nanmax(prio.deviation))}")

# One hierarchy on its own, where nothing binds: the recursive closed form (Siciliano & Slotine)
g, J = robot.fk_jacobian(q0 + 0.1)
R = g[:3, :3]
levels = [(R @ J[:3], np.array([0.1, 0.0, -0.05])), (R @ J[3:], np.array([0.0, 0.0, 0.8])),
          (np.eye(7), q0 - (q0 + 0.1))]
sol = qprr.solve_priority(levels, qprr.Damped(rho=0.05))
print(f"residuals {np.round(sol.residuals, 4)}, forms {sol.forms}, "
      f"|θ̇ − recursive closed form| = {rounded(np.abs(sol.qdot - sol.closed_form).max())}")

# Figure: position and rotation errors of both plans, and the posture's distance to q_rest
fig = Figure(figsize=(10, 7.5))
ax = fig.subplots(3, 1, sharex=True)
ax[0].semilogy(prio.t, np.maximum(prio.position_error, 1e-9) * 1e3, label="priority")
ax[0].semilogy(single.t, np.maximum(single.position_error, 1e-9) * 1e3, label="single pose task")
ax[0].set_ylabel("position error [mm]")
ax[0].set_title("Panda: position (level 1) kept, orientation (level 2) gives way")
ax[1].plot(prio.t, np.degrees(prio.rotation_error), label="priority")
ax[1].plot(single.t, np.degrees(single.rotation_error), label="single pose task")
ax[1].set_ylabel("rotation error [deg]")
ax[2].plot(prio.t, np.linalg.norm(prio.q - q0, axis=1), label="‖θ − θ_rest‖ (priority)")
ax[2].plot(prio.t, prio.n_active, "--", label="joints at a velocity limit")
ax[2].set_xlabel("t [s]")
for a in ax:
    a.grid(True, alpha=0.3)
    a.legend(loc="best")
fig.tight_layout()
save_figure(fig, FIGURE)
print(f"wrote {FIGURE}")
