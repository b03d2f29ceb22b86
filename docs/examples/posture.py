"""A null-space posture preference on the Panda: the same task path, a different arm posture.

Run from the repository root: ``python docs/examples/posture.py``. The Panda (7 joints, a
6-D task: one redundant degree of freedom) follows a straight line with rotation (2 s, 10 ms
steps) by Moore–Penrose and RK4, once plainly and once with ``secondary=qprr.Posture(q_rest,
gain=2)``, which solves every step (RK stages too) with the preferred rate
z = k(q_rest − θ): θ̇ = J^†ξ + (I − J^†J)z. The preference moves only the null space, so the
planned end-effector poses agree to round-off while the joint-space distance to q_rest shrinks.
It writes docs/figures/posture.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import save_figure

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "posture.png"

robot = qprr.Robot.load("panda")
q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])
g0 = robot.fk(q0)
g1 = g0.copy()
g1[:3, 3] += [0.10, 0.08, -0.08]
g1[:3, :3] = qprr.lie.rotation_exp(np.array([0.3, -0.4, 0.5])) @ g0[:3, :3]
path = qprr.StraightLine(g0, g1, duration=2.0)
# A rest posture the arm could reach without moving its hand at t = 0: 1 rad along its
# self-motion there (the null space of J(θ_0)), the redundancy a posture task would use.
_, J0 = robot.fk_jacobian(q0, "body")
q_rest = q0 + np.linalg.svd(J0)[2][-1]

plain = qprr.resolved_rate(robot, path, q0, qprr.MoorePenrose(), dt=0.01, integrator="rk4")
posture = qprr.resolved_rate(robot, path, q0, qprr.MoorePenrose(), dt=0.01, integrator="rk4",
                             secondary=qprr.Posture(q_rest, gain=2.0))

# The task: the planned poses of both runs, and each run's error against the path.
dp = np.linalg.norm(plain.pose[:, :3, 3] - posture.pose[:, :3, 3], axis=1).max()
print(f"planned end-effector positions differ by at most {dp:.1e} m (the preference moves only "
      "the null space)")
print(f"task error against the path: plain {plain.position_error.max():.1e} m, with posture "
      f"{posture.position_error.max():.1e} m")
# The posture: the joint-space distance to q_rest along the path.
d_plain = np.linalg.norm(plain.q - q_rest, axis=1)
d_posture = np.linalg.norm(posture.q - q_rest, axis=1)
print(f"‖θ − q_rest‖ at the end: plain {d_plain[-1]:.3f} rad, with posture {d_posture[-1]:.3f} "
      f"rad (from {d_plain[0]:.3f} rad at t = 0)")
# Every rate of the posture run is z + J^†(ξ − Jz), checked against that closed form per step.
print(f"max cross-check deviation {np.nanmax(posture.deviation):.1e} rad/s")

fig = Figure(figsize=(9, 3.4), layout="constrained")
ax1, ax2 = fig.subplots(1, 2)
ax1.plot(plain.t, d_plain, label="plain Moore–Penrose")
ax1.plot(posture.t, d_posture, label="with Posture(q_rest, gain=2)")
ax1.set(xlabel="t (s)", ylabel="‖θ − q_rest‖ (rad)", title="joint-space distance to q_rest")
ax1.legend()
ax2.semilogy(plain.t, np.maximum(plain.position_error, 1e-16), label="plain")
ax2.semilogy(posture.t, np.maximum(posture.position_error, 1e-16), "--", label="with posture")
ax2.semilogy(plain.t, np.maximum(np.linalg.norm(plain.pose[:, :3, 3] - posture.pose[:, :3, 3],
                                                axis=1), 1e-16), ":", label="between the two")
ax2.set(xlabel="t (s)", ylabel="position error (m)", title="task error (RK4)")
ax2.legend()
save_figure(fig, FIGURE)
print(f"wrote {FIGURE.name}")
