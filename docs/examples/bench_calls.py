"""Benchmark: qprr where users call it (issue 11) — resolved_rate, closed-loop steps, import.

Run from the repository root: ``python docs/examples/bench_calls.py`` (about a minute on a
loaded 2-core machine; ``QPRR_BENCH_SECONDS=5`` times the 5 s path of the issue instead of
1 s). The Panda follows the demo path (``qprr.demo.demo_path``, scaled to QPRR_BENCH_SECONDS)
at 1 kHz with ``Damped(rho=0.05)`` and ``JointLimits.from_robot``. In one process, methods
interleaved round by round (three rounds; the fastest round is printed, the one least disturbed
by other jobs on a shared machine):

* numpy, open loop: sample the path, its log twists, and per step ``robot.jacobian_into``,
  θ̇ = Jᵀ solve(JJᵀ + ρ²I, ξ_k), θ_{k+1} = θ_k + Δt θ̇ — the same work as resolved_rate
  without the QP, the limits and the check;
* numpy, gain 5: the same with ξ_k + 5·log(g(θ_k)⁻¹g*(t_k)) (``qprr.lie.log``);
* numpy, twists given: the open loop on the sampled twists (the baseline of ``Stepper.run``);
* ``qprr.resolved_rate`` (Euler, open loop and gain 5; RK4 gain 5);
* closed loop by hand: fk + log + ``Stepper.step`` per step; ``Stepper.run`` on given twists;
* mink: ``mink.solve_ik`` per step (FrameTask on the ``ee`` site with target g*(t_{k+1}),
  ConfigurationLimit, daqp, damping ρ²), ``integrate_inplace`` — the same motion, closed loop;
* ``import qprr`` against ``import numpy, mujoco`` in fresh processes.

Two more loops measure the floor under the goals of issue 11, what the same work costs with
none of qprr's layers:

* numpy, RK4 gain 5: the closed-form loop through RK4's four stages (the segment's log twist,
  the feedback at g*(t_k), g*(t_k + Δt/2) twice and g*(t_k + Δt)), no QP at all;
* daqp by hand: ``daqp.Model`` updated and solved in a plain loop, per sample the two QPs
  ``resolved_rate`` solves (the spline's node rate with the path's twist ξ(t_k), then the
  step's rate with the log twist; the second keeps DAQP's factorization), the box of
  ``JointLimits.rate_bounds``, Euler; no cross-check, no validation, no diagnostics.

Both must plan what ``resolved_rate`` plans (numpy's RK4: ``resolved_rate``'s RK4 without
limits, where the QP is the closed form): the script prints how far apart they end and exits
with an error beyond 1e-9 rad.

It writes docs/figures/bench_calls.png (time per step relative to the numpy loop).
"""

import os
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import daqp
import mink
import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.demo import demo_path
from qprr.plot import save_figure

FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
SECONDS = float(os.environ.get("QPRR_BENCH_SECONDS", "1"))
DT, RHO, GAIN, ROUNDS = 0.001, 0.05, 5.0, 3

robot = qprr.Robot.load("panda")
path = demo_path(robot, duration_scale=SECONDS / 8.0)
limits = qprr.JointLimits.from_robot(robot)
variant = qprr.Damped(rho=RHO)
q0 = robot.home.copy()


def numpy_loop(gain: float) -> np.ndarray:
    samples = path.sample(DT)
    twists, poses = samples.twists("log", "body"), samples.poses
    J = np.empty((6, robot.n))
    damping = RHO**2 * np.eye(6)
    q = q0.copy()
    for k, xi in enumerate(twists):
        robot.jacobian_into(q, J)
        if gain:
            g = robot.last_pose()
            xi = xi + gain * qprr.lie.log(qprr.lie.inverse(g) @ poses[k])
        q = q + DT * (J.T @ np.linalg.solve(J @ J.T + damping, xi))
    return q


def planned(integrator: str, gain: float) -> np.ndarray:
    return qprr.resolved_rate(robot, path, q0, variant, dt=DT, limits=limits, gain=gain,
                              integrator=integrator).q[-1]


samples = path.sample(DT)
TWISTS, POSES = np.asarray(samples.twists("log", "body")), samples.poses
STEPS = len(TWISTS)


def numpy_rk4(gain: float) -> np.ndarray:
    samples = path.sample(DT)
    twists, poses = samples.twists("log", "body"), samples.poses
    middle, end = path.poses(samples.t[:-1] + DT / 2), path.poses(samples.t[:-1] + DT)
    J = np.empty((6, robot.n))
    damping = RHO**2 * np.eye(6)

    def rate(q: np.ndarray, xi: np.ndarray, g_desired: np.ndarray) -> np.ndarray:
        robot.jacobian_into(q, J)
        xi = xi + gain * qprr.lie.log(qprr.lie.inverse(robot.last_pose()) @ g_desired)
        return J.T @ np.linalg.solve(J @ J.T + damping, xi)

    q = q0.copy()
    for k, xi in enumerate(twists):
        k1 = rate(q, xi, poses[k])
        k2 = rate(q + DT / 2 * k1, xi, middle[k])
        k3 = rate(q + DT / 2 * k2, xi, middle[k])
        k4 = rate(q + DT * k3, xi, end[k])
        q = q + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q


def daqp_by_hand(gain: float) -> np.ndarray:
    samples = path.sample(DT)
    twists, poses = samples.twists("log", "body"), samples.poses
    nodes = path.twists(samples.t, "body")  # ξ(t_k), the node rates' twists
    n = robot.n
    J, H, f, box = np.empty((6, n)), np.empty((n, n)), np.empty(n), np.empty((2, n))
    upper, lower = np.empty(n), np.empty(n)
    model = daqp.Model()
    model.settings = {"primal_tol": 1e-12}  # qprr's setting for daqp
    q = q0.copy()
    for k, xi in enumerate(twists):
        robot.jacobian_into(q, J)
        node = nodes[k]
        if gain:
            e = gain * qprr.lie.log(qprr.lie.inverse(robot.last_pose()) @ poses[k])
            xi, node = xi + e, node + e
        lower[:], upper[:] = limits.rate_bounds(q, DT, out=box)
        J.T.dot(J, out=H)
        H.ravel()[:: n + 1] += RHO**2
        np.negative(J.T.dot(node), out=f)
        if k == 0:
            model.setup(H, f, np.zeros((0, n)), upper, lower, np.zeros(n, dtype=np.intc))
        else:
            model.update(H=H, f=f, bupper=upper, blower=lower)
        _, _, flag, _ = model.solve()  # the node rate (kept by resolved_rate for the spline)
        np.negative(J.T.dot(xi), out=f)
        model.update(f=f, bupper=upper, blower=lower)  # the same H: DAQP keeps its factor
        qdot, _, flag2, _ = model.solve()
        if flag != 1 or flag2 != 1:
            raise RuntimeError(f"daqp by hand: exit flags {flag}, {flag2} at step {k}")
        q = q + DT * qdot
    return q


def numpy_given() -> np.ndarray:
    J = np.empty((6, robot.n))
    damping = RHO**2 * np.eye(6)
    q = q0.copy()
    for xi in TWISTS:
        robot.jacobian_into(q, J)
        q = q + DT * (J.T @ np.linalg.solve(J @ J.T + damping, xi))
    return q


def stepper_closed_loop() -> np.ndarray:
    stepper = qprr.Stepper(robot, variant, DT, limits=limits)
    q = q0.copy()
    for k, xi in enumerate(TWISTS):
        g = robot.fk(q)
        q, _ = stepper.step(q, xi + GAIN * qprr.lie.log(qprr.lie.inverse(g) @ POSES[k]))
    return q


def stepper_run() -> np.ndarray:
    return qprr.Stepper(robot, variant, DT, limits=limits).run(q0, TWISTS)[0][-1]


def mink_loop() -> np.ndarray:
    configuration = mink.Configuration(robot.model)
    configuration.update(q0)
    task = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=1.0)
    mink_limits = [mink.ConfigurationLimit(robot.model)]
    for k in range(STEPS):
        task.set_target(mink.SE3.from_matrix(POSES[k + 1]))
        v = mink.solve_ik(configuration, [task], DT, "daqp", damping=RHO**2,
                          limits=mink_limits)
        configuration.integrate_inplace(v, DT)
    return np.asarray(configuration.q[:robot.n])


METHODS = {
    "numpy, open loop": lambda: numpy_loop(0.0),
    "numpy, gain 5": lambda: numpy_loop(GAIN),
    "numpy, twists given": numpy_given,
    "resolved_rate euler, open loop": lambda: planned("euler", 0.0),
    "resolved_rate euler, gain 5": lambda: planned("euler", GAIN),
    "resolved_rate rk4, gain 5": lambda: planned("rk4", GAIN),
    "fk + log + Stepper.step, gain 5": stepper_closed_loop,
    "Stepper.run, twists given": stepper_run,
    "mink.solve_ik, closed loop": mink_loop,
    "floor: numpy, RK4 gain 5": lambda: numpy_rk4(GAIN),
    "floor: daqp by hand, open loop": lambda: daqp_by_hand(0.0),
    "floor: daqp by hand, gain 5": lambda: daqp_by_hand(GAIN),
}


def import_times(rounds: int = 5) -> dict[str, float]:
    code = {"import numpy, mujoco": "import numpy, mujoco", "import qprr": "import qprr"}
    times: dict[str, list[float]] = {k: [] for k in code}
    root = Path(__file__).resolve().parents[2]
    for _ in range(rounds):
        for name, c in code.items():
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", c], check=True, cwd=root)
            times[name].append(time.perf_counter() - start)
    return {k: statistics.median(v) for k, v in times.items()}


times: dict[str, list[float]] = {k: [] for k in METHODS}
with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # mink warns on configurations at a limit (round-off)
    for name in METHODS:  # warm-up: imports, native models, caches
        METHODS[name]()
    for _ in range(ROUNDS):
        for name, run in METHODS.items():
            start = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - start)
us = {k: 1e6 * min(v) / STEPS for k, v in times.items()}
imports = import_times()



def baseline(name: str) -> float:
    """The numpy loop doing the same work as ``name``."""
    if "twists given" in name:
        return us["numpy, twists given"]
    return us["numpy, open loop" if "open loop" in name else "numpy, gain 5"]


def baseline_ratio(name: str) -> float:
    return us[name] / baseline(name)


print(f"Panda, Damped(rho={RHO}), JointLimits.from_robot; {STEPS} steps of {DT * 1e3:g} ms "
      f"({SECONDS:g} s path); fastest of {ROUNDS} interleaved rounds; load average "
      f"{os.getloadavg()[0]:.1f} at the end.\n")
print("| what | µs/step | vs numpy loop |")
print("|---|---|---|")
for name, value in us.items():
    base = baseline(name)
    print(f"| {name} | {value:.0f} | {value / base:.2f} |")
rk4 = us["resolved_rate rk4, gain 5"] * STEPS * 1e-6
print(f"\nresolved_rate rk4 gain 5: {rk4:.2f} s for a {SECONDS:g} s trajectory "
      f"({SECONDS / rk4:.2f}× real time)")
print(f"mink / resolved_rate euler gain 5: "
      f"{us['mink.solve_ik, closed loop'] / us['resolved_rate euler, gain 5']:.2f}")
floor_rk4 = us["floor: numpy, RK4 gain 5"] * STEPS * 1e-6
print(f"floor: numpy RK4 gain 5, no QP: {floor_rk4:.2f} s for the {SECONDS:g} s trajectory "
      f"({SECONDS / floor_rk4:.2f}× real time; the goal for resolved_rate rk4: ≥ 5×)")
print(f"floor: daqp by hand {baseline_ratio('floor: daqp by hand, open loop'):.2f}× the numpy "
      f"loop open loop, {baseline_ratio('floor: daqp by hand, gain 5'):.2f}× with gain 5 (the "
      f"goal for resolved_rate euler: ≤ 2×); mink / daqp by hand gain 5: "
      f"{us['mink.solve_ik, closed loop'] / us['floor: daqp by hand, gain 5']:.2f} (the goal "
      f"for resolved_rate: ≥ 3)")
# The floor loops do the same work: daqp by hand ends where resolved_rate does, and numpy's RK4
# where resolved_rate's RK4 without limits does (the QP is then the closed form).
apart = [float(np.max(np.abs(daqp_by_hand(g) - planned("euler", g)))) for g in (0.0, GAIN)]
free = qprr.resolved_rate(robot, path, q0, variant, dt=DT, gain=GAIN, integrator="rk4").q[-1]
apart_rk4 = float(np.max(np.abs(numpy_rk4(GAIN) - free)))
print(f"daqp by hand plans what resolved_rate plans: |Δθ| at the end {apart[0]:.1e} rad (open "
      f"loop), {apart[1]:.1e} rad (gain 5); numpy RK4 against resolved_rate rk4 without "
      f"limits: {apart_rk4:.1e} rad")
if max(*apart, apart_rk4) > 1e-9:
    sys.exit("a floor loop does not plan what resolved_rate plans: it is not the same work")
print(f"import qprr {imports['import qprr']:.2f} s, import numpy, mujoco "
      f"{imports['import numpy, mujoco']:.2f} s: "
      f"{imports['import qprr'] / imports['import numpy, mujoco']:.2f}×")

fig = Figure(figsize=(7.5, 4.2), layout="constrained")
ax = fig.subplots()
names = list(us)
ratios = [us[k] / baseline(k) for k in names]
ax.barh(names, ratios, color=["0.6" if k.startswith("numpy") else "0.8" if k.startswith("floor")
                             else "C0" for k in names])
ax.axvline(1.0, color="k", lw=0.8)
ax.invert_yaxis()
ax.set_xlabel("time per step / numpy loop doing the same work")
ax.set_title(f"qprr where users call it: Panda, 1 kHz, {SECONDS:g} s path")
save_figure(fig, FIGURES / "bench_calls.png")
