"""Stepping by hand with qprr.Stepper: one step, a run checked in batch, and a run that fails.

Run from the repository root: ``python docs/examples/stepper.py``. The Panda follows a straight
line with rotation (1 s, waypoints every 10 ms) by Euler steps θ_{k+1} = θ_k + Δt J^†(θ_k) ξ_k
with Damped(ρ = 0.01) under velocity limits tight enough to bind. It writes
docs/figures/stepper.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import save_figure

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "stepper.png"

robot = qprr.Robot.load("panda")
q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])
g0 = robot.fk(q0)
g1 = g0.copy()
g1[:3, 3] += [0.10, 0.08, -0.08]
g1[:3, :3] = qprr.lie.rotation_exp(np.array([0.3, -0.4, 0.5])) @ g0[:3, :3]
waypoints = qprr.StraightLine(g0, g1, duration=1.0).sample(0.01)
xi = waypoints.twists("log", "body")  # ξ^b_k = log(g_k⁻¹ g_{k+1})/Δt, (K, 6)
dt = 0.01

# Velocity limits at 60 % of the peak rates of the unconstrained run, so that some bind.
free_run = qprr.Stepper(robot, qprr.Damped(rho=0.01), dt).run(q0, xi)[1]
qdot_max = 0.6 * np.abs(free_run.qdot).max(axis=0)
limits = qprr.JointLimits(robot.q_min, robot.q_max, qdot_max, names=robot.joint_names)
stepper = qprr.Stepper(robot, qprr.Damped(rho=0.01), dt, limits=limits)

# 1. One step: the Jacobian, the checked QP, the Euler update.
q1, sol = stepper.step(q0, xi[0])
print(f"one step: |θ̇|∞ = {np.abs(sol.qdot).max():.3f} rad/s, deviation from the closed form "
      f"{sol.deviation:.1e}, {sol.n_active} joints at a bound")

# 2. A run of K steps, every step cross-checked, the checks done together after the loop.
q, sols = stepper.run(q0, xi)
steps = np.flatnonzero(sols.n_active)
position_error, rotation_error = qprr.lie.pose_error(robot.fk(q[-1]), g1)
print(f"run: {len(sols)} steps, a bound active in {len(steps)} (steps {steps[0]}–{steps[-1]}); "
      f"max deviation {sols.deviation.max():.1e} rad/s; end error {1e3 * position_error:.2f} mm, "
      f"{np.degrees(rotation_error):.3f} deg (the limits slow the arm below the path's speed)")
one_by_one = [q0]
for k in range(len(xi)):
    one_by_one.append(stepper.step(one_by_one[-1], xi[k])[0])
print(f"the same steps one by one: max |Δθ| = {np.abs(np.array(one_by_one) - q).max():.1e} rad")

# 3. Rates at given configurations (here the run's own), checked together.
rates = stepper.rates_at(q[:-1], xi)
print(f"rates_at the run's configurations: max |Δθ̇| = {np.abs(rates.qdot - sols.qdot).max():.1e}"
      " rad/s")

# 4. A run that fails part-way keeps what it computed: Moore–Penrose (Jθ̇ = ξ exactly) is
#    infeasible once the limits cannot provide the task's rates.
strict = qprr.Stepper(robot, qprr.MoorePenrose(), dt, limits=limits)
try:
    strict.run(q0, xi)
except qprr.InfeasibleError as err:
    q_partial, sols_partial = err.partial
    print(f"Moore–Penrose: {type(err).__name__} at step {err.step}; err.partial holds "
          f"{len(q_partial)} configurations and {len(sols_partial)} checked solutions")

fig = Figure(figsize=(7.5, 3.4), layout="constrained")
ax = fig.subplots()
t = waypoints.t[:-1]
for j in range(robot.n):
    ax.plot(t, sols.qdot[:, j] / qdot_max[j], lw=1.2, label=robot.joint_names[j])
ax.axhline(1.0, color="k", lw=0.8, ls="--")
ax.axhline(-1.0, color="k", lw=0.8, ls="--")
ax.fill_between(t, -1.1, 1.1, where=sols.n_active > 0, color="0.85", step="post",
                label="a bound active")
ax.set_xlabel("t [s]")
ax.set_ylabel("θ̇ / q̇_max")
ax.set_title("Stepper.run: Damped(ρ = 0.01) under velocity limits, Panda", fontsize="medium")
ax.legend(fontsize="x-small", ncol=4, loc="lower left")
save_figure(fig, FIGURE)
print("wrote docs/figures/stepper.png")
