"""Benchmark: time per resolved-rate step, qprr's QP steps against numpy's closed form.

Run from the repository root: ``python docs/examples/bench_step.py``. 100 Euler steps
θ_{k+1} = θ_k + Δt θ̇_k on the Panda with Damped(ρ) and JointLimits.from_robot (position and
velocity limits), every loop from the same start with the same waypoint twists:

* ``Stepper.run``: the Jacobian (``robot.jacobian_into``), the QP with the limits as bounds
  (daqp, its model kept between steps), the Euler update; the 100 cross-checks against the
  closed form done together at the end;
* ``Stepper.step``: the same, each step checked at once;
* ``qprr.solve``: a loop over the one-shot API (which validates all its inputs every call);
* numpy: the same Jacobian, θ̇ = Jᵀ solve(JJᵀ + ρ²I, ξ), optionally ``np.clip`` to the same
  bounds max(−q̇_max, γ(q_min − θ)/Δt) ≤ θ̇ ≤ min(q̇_max, γ(q_max − θ)/Δt), and the update.

Loops alternate; each run of 100 steps is timed whole, and the median over the runs of the time
per step is printed with its ratio to numpy's. It writes docs/figures/bench_step.png. Timings
depend on the machine.
"""

import os
import platform
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import save_figure

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "bench_step.png"
REPEATS = 60
RHO = 0.01

robot = qprr.Robot.load("panda")
q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])
g0 = robot.fk(q0)
g1 = g0.copy()
g1[:3, 3] += [0.10, 0.08, -0.08]
g1[:3, :3] = qprr.lie.rotation_exp(np.array([0.3, -0.4, 0.5])) @ g0[:3, :3]
waypoints = qprr.StraightLine(g0, g1, duration=1.0).sample(0.01)
xi = np.array(waypoints.twists("log", "body"))  # the same twists for every loop
dt = float(waypoints.dt[0])
variant = qprr.Damped(rho=RHO)
limits = qprr.JointLimits.from_robot(robot)
assert limits.qdot_max is not None
q_min, q_max, qd_max, gamma = limits.q_min, limits.q_max, limits.qdot_max, limits.gain
damping = RHO**2 * np.eye(6)
stepper = qprr.Stepper(robot, variant, dt, limits=limits)  # daqp, its model kept
backend = qprr.fast_backend("daqp")
J = np.empty((6, robot.n))


def stepper_run() -> np.ndarray:
    return stepper.run(q0, xi)[0][-1]


def stepper_step() -> np.ndarray:
    q = q0
    for k in range(len(xi)):
        q, _ = stepper.step(q, xi[k])
    return q


def solve_loop() -> np.ndarray:
    q = q0
    for k in range(len(xi)):
        robot.jacobian_into(q, J)
        sol = qprr.solve(J, xi[k], variant, limits=limits, q=q, dt=dt, solver=backend)
        q = q + dt * sol.qdot
    return q


def numpy_loop(clip: bool) -> np.ndarray:
    q = q0
    for k in range(len(xi)):
        robot.jacobian_into(q, J)
        qdot = J.T @ np.linalg.solve(J @ J.T + damping, xi[k])
        if clip:
            lb = np.maximum(-qd_max, gamma * (q_min - q) / dt)
            ub = np.minimum(qd_max, gamma * (q_max - q) / dt)
            qdot = np.clip(qdot, lb, ub)
        q = q + dt * qdot
    return q


def jacobian_loop() -> np.ndarray:
    for _ in range(len(xi)):
        robot.jacobian_into(q0, J)
    return q0


loops = {
    "Stepper.run": stepper_run,
    "Stepper.step": stepper_step,
    "qprr.solve": solve_loop,
    "numpy closed form + clip": lambda: numpy_loop(True),
    "numpy closed form": lambda: numpy_loop(False),
    "Jacobian only": jacobian_loop,
}
per_step: dict[str, list[float]] = {name: [] for name in loops}
finals: dict[str, np.ndarray] = {}
for loop in loops.values():  # warm-up (imports, first solver calls)
    loop()
for _ in range(REPEATS):  # alternate the loops so that drifts of the machine hit all alike
    for name, loop in loops.items():
        start = time.perf_counter()
        finals[name] = loop()
        per_step[name].append((time.perf_counter() - start) / len(xi))

medians = {name: 1e6 * float(np.median(t)) for name, t in per_step.items()}
print(f"Panda, Euler, Damped(ρ = {RHO}) + JointLimits.from_robot, {len(xi)} steps per run, "
      f"{REPEATS} runs per loop (Python {platform.python_version()}, {platform.machine()})")
print(f"{'loop':<26} {'median [µs/step]':>16} {'p90':>8}")
for name, t in per_step.items():
    p90 = 1e6 * float(np.percentile(t, 90))
    print(f"{name:<26} {medians[name]:16.1f} {p90:8.1f}")
base = medians["numpy closed form"]
for name in ("Stepper.run", "Stepper.step", "qprr.solve"):
    print(f"ratio {name} / numpy closed form: {medians[name] / base:.1f}×")
_, sols = stepper.run(q0, xi)
gap = np.abs(finals["Stepper.run"] - finals["numpy closed form"]).max()
print(f"steps with an active bound: {int(np.count_nonzero(sols.n_active))} of {len(xi)}; "
      f"max deviation from the closed form {sols.deviation.max():.1e} rad/s; "
      f"max |θ_qprr − θ_numpy| at the end = {gap:.1e} rad")

fig = Figure(figsize=(7.5, 3.2))
ax = fig.subplots()
names = list(medians)[::-1]
bars = ax.barh(names, [medians[n] for n in names],
               color=["0.6" if n == "Jacobian only" else "C1" if n.startswith("numpy") else "C0"
                      for n in names])
ax.bar_label(bars, fmt="%.0f µs", padding=3, fontsize="small")
ax.set_xlabel("median time per resolved-rate step [µs]")
ax.set_title(f"Panda, Damped + limits: a qprr step (Stepper.run) is "
             f"{medians['Stepper.run'] / base:.1f}× the numpy closed form", fontsize="medium")
ax.set_xlim(0, 1.2 * max(medians.values()))
ax.grid(True, axis="x", alpha=0.3)
save_figure(fig, FIGURE)
print("wrote docs/figures/bench_step.png")
