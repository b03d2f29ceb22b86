"""Benchmark: the cost of a qprr step against numpy, mink and qprr's own two solver paths.

Run from the repository root: ``python docs/examples/benchmark.py`` (about 30 s). One run, the
same inputs for every method: the Panda (6×7) follows a 5 s path (``qprr.demo.demo_path``) at
1 kHz with Damped(ρ = 0.05), position limits and velocity limits at 80 % of the peak rates of
the unconstrained plan, so that bounds are active in part of the run. The path is planned once
(Euler, dt = 1 ms), which gives the configurations θ_k and twists ξ_k every method then uses:

(a) the qprr step — Jacobian + QP with the limits as bounds + cross-check against the closed
    form + Euler update — as ``qprr.Stepper.run`` (the checks of a block done together after
    it), as ``Stepper.step`` (each step checked at once), and as a loop over ``qprr.solve``
    (fast path and qpsolvers), against the same Euler step with numpy's closed form
    Jᵀ(JJᵀ + ρ²I)⁻¹ξ (no QP, no limits, no check: the practical lower bound); all with the
    Jacobian of ``robot.jacobian_into``;
(b) the qprr step against ``mink.solve_ik`` with a FrameTask and a ConfigurationLimit (plus
    a VelocityLimit, as qprr has velocity limits) at the same damping (mink's ``damping`` is
    ρ²), daqp, target g(θ_k)·exp(ξ_k dt) so that mink's task is qprr's;
(c) ``qprr.solve`` through qpsolvers against the fast path, per backend of
    ``qprr.FAST_BACKENDS`` (accurate settings, 1000 consecutive steps);
(d) the 5 s trajectory planned (``qprr.resolved_rate``, Euler, dt = 1 ms) and tracked in
    MuJoCo (``qprr.track``), against real time.

In (a) and (b) each method integrates its own θ over blocks of 250 steps, every block starting
from the plan's θ at its first step; blocks are timed whole and methods alternate block by
block, so that drifts of the machine hit all alike; the table gives the median over blocks of
the time per step. BLAS is pinned to one thread (unless OPENBLAS_NUM_THREADS is set): on a
busy 2-vCPU machine OpenBLAS' threads stalled 7×7 triangular solves for milliseconds. Writes
docs/figures/benchmark.png.
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import contextlib  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from importlib import metadata  # noqa: E402
from pathlib import Path  # noqa: E402

import mink  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import qprr  # noqa: E402
from qprr.backends import QpsolversBackend  # noqa: E402
from qprr.demo import demo_path  # noqa: E402

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "benchmark.png"
RHO = 0.05
GAIN = 5.0  # closed loop, as in qprr demo: ξ_k = ξ*_k + K·log(g(θ_k)⁻¹g*(t_k))
DT = 0.001
DURATION = 5.0
BLOCK = 250  # steps per block; methods alternate block by block
ROUNDS = 2  # passes over the inputs for (a) and (b)
WINDOW = 1000  # consecutive steps for (c)

robot = qprr.Robot.load("panda")
path = demo_path(robot, duration_scale=DURATION / 8.0)  # the demo path lasts 8 s at scale 1
variant = qprr.Damped(rho=RHO)
damping = RHO**2 * np.eye(6)  # ρ²I, made once (as in bench_calls.py and bench_joints.py)

# --- the inputs: one plan, then velocity limits that bind near its peaks -------------------
free = qprr.resolved_rate(robot, path, robot.home, variant, dt=DT,
                          limits=qprr.JointLimits.from_robot(robot, velocity=False),
                          solver=qprr.fast_backend("daqp"))
qdot_max = 0.8 * np.abs(free.qdot).max(axis=0)
limits = qprr.JointLimits(robot.q_min, robot.q_max, qdot_max, names=robot.joint_names)

start = time.perf_counter()
plan = qprr.resolved_rate(robot, path, robot.home, variant, dt=DT, limits=limits, gain=GAIN,
                          solver=qprr.fast_backend("daqp"))
plan_fast_s = time.perf_counter() - start
start = time.perf_counter()  # a name ("daqp") would get the fast path: force qpsolvers
plan_qps = qprr.resolved_rate(robot, path, robot.home, variant, dt=DT, limits=limits,
                              gain=GAIN, solver=qprr.get_backend("daqp"))
plan_qps_s = time.perf_counter() - start
start = time.perf_counter()
log = qprr.track(robot, plan.spline(), desired=path.pose)
track_s = time.perf_counter() - start
duration = float(plan.t[-1] - plan.t[0])

samples = path.sample(DT)
K = len(samples.t) - 1
qs = plan.q[:K]
poses = [robot.fk(q) for q in qs]
xi = np.array(samples.twists("log", "body")) + GAIN * np.array(  # ξ_k as resolved_rate has it
    [qprr.lie.log(qprr.lie.inverse(g) @ path.pose(t)) for g, t in zip(poses, samples.t,
                                                                       strict=False)])
active_steps = int(np.count_nonzero(plan.n_active[:K]))
targets = [mink.SE3.from_matrix(g @ qprr.lie.exp(x * DT)) for g, x in zip(poses, xi,
                                                                          strict=True)]

# --- (a), (b): one step per method, chained within blocks ---------------------------------
# Each method integrates its own θ over a block of BLOCK steps, θ_{k+1} = θ_k + Δt θ̇_k, with
# the planned ξ_k; every block starts from the planned θ at its first step, so that all methods
# stay on the plan and meet its active bounds. A block is timed as a whole (Stepper.run checks
# its steps together at the end of the block); the table gives the median over blocks of the
# block time per step.
J_buf = np.empty((6, robot.n))


def numpy_block(b0: int, b1: int) -> np.ndarray:
    q, out = qs[b0], np.empty((b1 - b0, robot.n))
    for k in range(b0, b1):
        robot.jacobian_into(q, J_buf)
        q = q + DT * (J_buf.T @ np.linalg.solve(J_buf @ J_buf.T + damping, xi[k]))
        out[k - b0] = q
    return out


def jacobian_block(b0: int, b1: int) -> np.ndarray:
    for k in range(b0, b1):
        robot.jacobian_into(qs[k], J_buf)
    return qs[b0:b1]  # (no step taken)


def stepper_run_block(stepper: qprr.Stepper):
    def block(b0: int, b1: int) -> np.ndarray:
        return stepper.run(qs[b0], xi[b0:b1])[0][1:]
    return block


def stepper_step_block(stepper: qprr.Stepper):
    def block(b0: int, b1: int) -> np.ndarray:
        q, out = qs[b0], np.empty((b1 - b0, robot.n))
        for k in range(b0, b1):
            q = stepper.step(q, xi[k])[0]
            out[k - b0] = q
        return out
    return block


def solve_block(solver: object):
    def block(b0: int, b1: int) -> np.ndarray:
        q, out = qs[b0], np.empty((b1 - b0, robot.n))
        for k in range(b0, b1):
            robot.jacobian_into(q, J_buf)
            sol = qprr.solve(J_buf, xi[k], variant, limits=limits, q=q, dt=DT, solver=solver)
            q = q + DT * sol.qdot
            out[k - b0] = q
        return out
    return block


configuration = mink.Configuration(robot.model)
task = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=1.0)
mink_limits = [mink.ConfigurationLimit(robot.model, gain=limits.gain),
               mink.VelocityLimit(robot.model, dict(zip(robot.joint_names, qdot_max,
                                                        strict=True)))]


def mink_block(b0: int, b1: int) -> np.ndarray:
    q, out = qs[b0], np.empty((b1 - b0, robot.n))
    for k in range(b0, b1):
        configuration.update(q)
        task.set_target(targets[k])
        v = mink.solve_ik(configuration, [task], DT, "daqp", damping=RHO**2, limits=mink_limits)
        q = configuration.integrate(v, DT)
        out[k - b0] = q
    return out


def stepper(**kwargs: object) -> qprr.Stepper:
    return qprr.Stepper(robot, variant, DT, limits=limits, **kwargs)


steps = {
    "Jacobian only": jacobian_block,
    "numpy closed form": numpy_block,
    "Stepper.run": stepper_run_block(stepper()),
    "Stepper.run, no cross-check": stepper_run_block(stepper(cross_check="off")),
    "Stepper.step": stepper_step_block(stepper()),
    "qprr.solve, fast daqp": solve_block(qprr.fast_backend("daqp")),
    "qprr.solve, daqp via qpsolvers": solve_block("daqp"),
    "mink.solve_ik": mink_block,
}
blocks = [(b0, min(K, b0 + BLOCK)) for b0 in range(0, K, BLOCK)]
per_step = {name: np.empty((ROUNDS, len(blocks))) for name in steps}
outputs: dict[str, np.ndarray] = {name: np.empty((K, robot.n)) for name in steps}
for f in steps.values():  # warm-up
    f(0, 20)
with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # mink warns on configurations at a limit (round-off)
    for r in range(ROUNDS):
        for i, (b0, b1) in enumerate(blocks):
            names = list(steps)
            names = names[(r + i) % len(names):] + names[:(r + i) % len(names)]
            for name in names:
                t0 = time.perf_counter()
                outputs[name][b0:b1] = steps[name](b0, b1)
                per_step[name][r, i] = (time.perf_counter() - t0) / (b1 - b0)
med = {name: 1e6 * float(np.median(ts)) for name, ts in per_step.items()}
p90 = {name: 1e6 * float(np.percentile(ts, 90)) for name, ts in per_step.items()}
first = np.array([b0 for b0, _ in blocks])  # the steps taken from the plan's θ_k itself
inactive = plan.n_active[:K] == 0
dq = {}  # on those: max |θ̇ − θ̇ of Stepper.run| (same θ_k, same ξ_k)
for name in steps:
    rows = first[inactive[first]] if name == "numpy closed form" else first
    rate = (outputs[name][rows] - qs[rows]) / DT
    run_rate = (outputs["Stepper.run"][rows] - qs[rows]) / DT
    dq[name] = float(np.abs(rate - run_rate).max())

# --- (c): qpsolvers path vs fast path, per backend ------------------------------------------


@contextlib.contextmanager
def quiet_stdout():
    """File descriptor 1 to /dev/null: OSQP prints "Polishing not needed" from C."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.close(null)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


w0 = int(np.argmax(np.convolve(plan.n_active[:K] > 0, np.ones(WINDOW), "valid")))
window = range(w0, w0 + WINDOW)
jacobians = [robot.fk_jacobian(qs[k], "body")[1] for k in window]
paths: dict[str, dict[str, float]] = {}
for name in qprr.FAST_BACKENDS:
    if name not in qprr.installed_backends():
        continue
    row: dict[str, float] = {}
    answers: dict[str, np.ndarray] = {}
    for label, make in (("qpsolvers", lambda n=name: QpsolversBackend(n)),
                        ("fast", lambda n=name: qprr.fast_backend(n))):
        backend = make()
        ts, inner, xs, warned = [], [], [], 0
        for _ in range(2):
            with warnings.catch_warnings(record=True) as caught, quiet_stdout():
                warnings.simplefilter("always", qprr.CrossCheckWarning)
                for J, k in zip(jacobians, window, strict=True):
                    t0 = time.perf_counter()
                    sol = qprr.solve(J, xi[k], variant, limits=limits, q=qs[k], dt=DT,
                                     solver=backend, cross_check="warn")
                    ts.append(time.perf_counter() - t0)
                    inner.append(sol.solve_time)
                    xs.append(sol.qdot)
            warned += len(caught)
        row[label] = 1e6 * float(np.median(ts))
        row[label + "_backend"] = 1e6 * float(np.median(inner))
        row[label + "_warnings"] = warned
        answers[label] = np.array(xs)
    row["diff"] = float(np.max(np.abs(answers["qpsolvers"] - answers["fast"])))
    paths[name] = row
window_active = int(np.count_nonzero(plan.n_active[w0:w0 + WINDOW]))

# --- the table --------------------------------------------------------------------------------


def version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "—"


cpu = platform.processor() or platform.machine()
if Path("/proc/cpuinfo").exists():
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip()
            break
run, npy, mk = med["Stepper.run"], med["numpy closed form"], med["mink.solve_ik"]
lines = [
    f"Machine: {cpu}, {os.cpu_count()} CPUs, {platform.platform()}; Python "
    f"{platform.python_version()}, numpy {version('numpy')}, mujoco {version('mujoco')}, "
    f"qpsolvers {version('qpsolvers')}, daqp {version('daqp')}, mink {version('mink')}; "
    f"BLAS threads {os.environ['OPENBLAS_NUM_THREADS']}; load average "
    f"{os.getloadavg()[0]:.1f} at the end of the run.",
    "",
    f"Panda 6×7, Damped(ρ = {RHO}), position + velocity limits; {K} steps of 1 ms in "
    f"{len(blocks)} blocks of {BLOCK}, a bound active in {active_steps} steps "
    f"({100 * active_steps / K:.0f} %); {ROUNDS} passes; median and p90 over the blocks of the "
    "block time per step.",
    "",
    "| (a, b) one step: Jacobian + solve (+ cross-check) + Euler | median µs/step | p90 | "
    "ratio |",
    "|---|---|---|---|",
]
labels = {
    "Jacobian only": "Jacobian only (`robot.jacobian_into`)",
    "numpy closed form": "numpy closed form (no QP, no limits, no check)",
    "Stepper.run": "**qprr step**: `Stepper.run` (checks batched per block)",
    "Stepper.run, no cross-check": "`Stepper.run`, `cross_check='off'`",
    "Stepper.step": "`Stepper.step` (each step checked at once)",
    "qprr.solve, fast daqp": "`qprr.solve` loop, `fast_backend('daqp')`",
    "qprr.solve, daqp via qpsolvers": "`qprr.solve` loop, daqp via qpsolvers",
    "mink.solve_ik": "`mink.solve_ik` (FrameTask + ConfigurationLimit + VelocityLimit, daqp, "
                     "damping = ρ²)",
}
for name, label in labels.items():
    ratio = f"{med[name] / npy:.2f}× numpy"
    if name != "Jacobian only":
        ratio += f"; mink is {mk / med[name]:.2f}× this"
    lines.append(f"| {label} | {med[name]:.1f} | {p90[name]:.1f} | {ratio} |")
lines += [
    "",
    f"Goals: qprr step ≤ 2× numpy — {run / npy:.2f}×; qprr step ≥ 3× faster than mink — "
    f"{mk / run:.2f}× (`Stepper.step`: {med['Stepper.step'] / npy:.2f}× numpy, "
    f"{mk / med['Stepper.step']:.2f}× faster than mink).",
    f"Agreement on the {len(first)} first steps of the blocks (taken from the plan's θ_k): "
    f"max |θ̇_numpy − θ̇_qprr| = {dq['numpy closed form']:.1e} rad/s on those without an active "
    f"bound; max |θ̇_mink − θ̇_qprr| = {dq['mink.solve_ik']:.1e} rad/s (mink's task Jacobian "
    f"carries jlog); Stepper.step, qprr.solve (fast path, qpsolvers) vs Stepper.run: "
    f"{max(dq[n] for n in steps if n.startswith(('Stepper.step', 'qprr.solve'))):.1e} rad/s.",
    "",
    f"(c) `qprr.solve` (J given) on {WINDOW} consecutive steps, {window_active} with a bound "
    "active; in brackets the backend's own time (`Solution.solve_time`).",
    "",
    "| backend | qpsolvers path µs | fast path µs | speed-up | max \\|Δθ̇\\| rad/s |",
    "|---|---|---|---|---|",
]
for name, row in paths.items():
    warn = (f" ({row['qpsolvers_warnings']:.0f}/{row['fast_warnings']:.0f} cross-check "
            "warnings)" if row["qpsolvers_warnings"] or row["fast_warnings"] else "")
    lines.append(f"| {name}{warn} | {row['qpsolvers']:.1f} ({row['qpsolvers_backend']:.1f}) | "
                 f"{row['fast']:.1f} ({row['fast_backend']:.1f}) | "
                 f"{row['qpsolvers'] / row['fast']:.1f}× | {row['diff']:.1e} |")
lines += [
    "",
    f"| (d) {duration:.0f} s at 1 kHz | wall s | real-time factor |",
    "|---|---|---|",
    f"| plan, `resolved_rate` Euler, fast daqp ({len(plan)} samples) | {plan_fast_s:.2f} | "
    f"{plan_fast_s / duration:.2f} |",
    f"| plan, `resolved_rate` Euler, daqp via qpsolvers | {plan_qps_s:.2f} | "
    f"{plan_qps_s / duration:.2f} |",
    f"| track, `qprr.track` (MuJoCo, {1e3 * robot.model.opt.timestep:g} ms steps) | "
    f"{track_s:.2f} | {track_s / duration:.2f} |",
    "",
    f"Planned EE error max {1e3 * plan.position_error.max():.2f} mm; tracked EE error vs the "
    f"path rms {1e3 * log.summary()['rms_position_error_desired']:.2f} mm; planning with the "
    f"two paths differs by {np.max(np.abs(plan.q - plan_qps.q)):.1e} rad.",
]
print("\n".join(lines))

# --- the figure -------------------------------------------------------------------------------
fig = Figure(figsize=(11, 3.8), layout="constrained")
ax1, ax2 = fig.subplots(1, 2, width_ratios=[1, 1.3])
names = list(med)
bars = ax1.barh(names[::-1], [med[n] for n in names[::-1]],
                color=["C3" if n.startswith("mink") else "C1" if n.startswith("numpy")
                       else "0.6" if n.startswith("Jacobian") else "C0" for n in names[::-1]])
ax1.bar_label(bars, fmt="%.0f µs", padding=3, fontsize="small")
ax1.set_xlabel("median time per step [µs]")
ax1.set_title(f"one resolved-rate step (Panda, {K} steps)")
ax1.set_xlim(0, 1.25 * max(med.values()))
x = np.arange(len(paths))
b1 = ax2.bar(x - 0.2, [r["qpsolvers"] for r in paths.values()], 0.4, label="qpsolvers path")
b2 = ax2.bar(x + 0.2, [r["fast"] for r in paths.values()], 0.4, label="fast path")
ax2.bar_label(b1, fmt="%.0f", fontsize="x-small")
ax2.bar_label(b2, fmt="%.0f", fontsize="x-small")
ax2.set_xticks(x, list(paths))
ax2.set_yscale("log")
ax2.set_ylabel("median qprr.solve [µs]")
ax2.set_title("qprr.solve per backend: qpsolvers vs fast path")
ax2.legend(fontsize="small")
FIGURE.parent.mkdir(parents=True, exist_ok=True)
fig.savefig(FIGURE, dpi=120)
print(f"\nwrote {FIGURE.relative_to(Path.cwd()) if FIGURE.is_relative_to(Path.cwd()) else FIGURE}")
