"""Benchmark: cost per resolved-rate step against the number of joints n (issue 11).

Run from the repository root: ``python docs/examples/bench_joints.py`` (about 16 s). Serial
chains of n = 7, 14, 21, 28 and 56 hinge joints (axes alternating z, y, x; links of 1/n m, so
that every chain reaches about 1 m), written as MJCF here, follow the same smooth body twists
for 300 steps of 1 ms with ``Damped(rho=0.05)`` and velocity limits of 2 rad/s (none
active: the QP's answer is the closed form's). Methods interleaved, best of several runs, timed
as this thread's CPU time (``time.thread_time``: on a shared machine, time the process spends
waiting for a core does not count):

* numpy: ``robot.jacobian_into``, θ̇ = Jᵀ solve(JJᵀ + ρ²I, ξ), Euler — a 6×6 system at every n;
* ``Stepper.run`` with its cross-check, and with ``cross_check="off"``;
* ``qprr.resolved_rate`` (Euler, open loop) on a straight line of 300 samples (4.1 cm in
  0.3 s from the chain's pose at θ_0), against the numpy loop on that path's log twists (as
  ``bench_calls.py``'s): two checked QPs per sample, the step's and the spline's node rate;
* the backend's own time in ``Stepper.run`` (``Solution.solve_time``, wall clock: DAQP's
  update and solve; the median over a run's steps, the least over the runs), in the form the
  kernel poses (``form``: the θ̇ form below ``qprr.residual.RESIDUAL_MIN_JOINTS`` joints, the
  residual form from there on);
* the same DAQP backend (``qprr.fast_backend("daqp")``, its model kept) on the same steps'
  damped objective in each form: over θ̇ alone, P = JᵀJ + ρ²I (n×n, new at every step); and in
  residual form, x = (θ̇, r): min ½‖r‖² + ½ρ²‖θ̇‖² s.t. Jθ̇ + r = ξ, the box on θ̇ only
  (:mod:`qprr.residual`: a constant diagonal Hessian, J in m equality rows). The two columns
  are what the threshold is set from.

It prints the table and writes bench_joints.png (µs per step against n).
"""

import os
import tempfile
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import save_figure
from qprr.residual import RESIDUAL_MIN_JOINTS

FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
SIZES = (7, 14, 21, 28, 56)
STEPS, DT, RHO, ROUNDS = 300, 0.001, 0.05, 9
AXES = ("0 0 1", "0 1 0", "1 0 0")


def chain_mjcf(n: int) -> str:
    """A serial chain of n hinges, links of 1/n m along z, with the site ``ee`` at its tip."""
    link = 1.0 / n
    body = f'<site name="ee" pos="0 0 {link}"/>'
    for i in reversed(range(n)):
        body = (f'<body name="b{i}" pos="0 0 {0.0 if i == 0 else link}">'
                f'<joint name="j{i}" type="hinge" axis="{AXES[i % 3]}" range="-3 3"/>'
                f'<geom type="capsule" fromto="0 0 0 0 0 {link}" size="0.01" mass="0.1"/>'
                f"{body}</body>")
    return f'<mujoco model="chain{n}"><worldbody>{body}</worldbody></mujoco>'


def twists(rng: np.random.Generator) -> np.ndarray:
    """STEPS smooth body twists (v, ω): a random direction turning slowly, 0.1 m/s, 0.2 rad/s."""
    t = np.arange(STEPS) * DT
    v = 0.1 * np.stack([np.cos(3 * t), np.sin(3 * t), 0.3 * np.ones_like(t)], axis=1)
    w = 0.2 * np.stack([np.sin(2 * t), np.ones_like(t), np.cos(2 * t)], axis=1)
    return np.hstack([v, w]) @ np.linalg.qr(rng.normal(size=(6, 6)))[0]


def forms(J: np.ndarray, xi: np.ndarray, lb: np.ndarray, ub: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """DAQP's answers θ̇_k and own times (µs per solve) for the damped objective of each
    (J_k, ξ_k) with the box lb ≤ θ̇ ≤ ub, over θ̇ alone and in residual form (r unbounded):
    (θ̇ form answers, its times, residual form answers, its times)."""
    K, m, n = J.shape
    out = []
    theta, residual = qprr.fast_backend("daqp"), qprr.fast_backend("daqp")
    P, f = np.empty((n, n)), np.empty(n)
    Pr = np.diag(np.r_[np.full(n, RHO**2), np.ones(m)])
    fr, A = np.zeros(n + m), np.hstack([J[0], np.eye(m)])
    low, high = np.r_[lb, np.full(m, -np.inf)], np.r_[ub, np.full(m, np.inf)]
    for solve in ("theta", "residual"):
        x, times = np.empty((K, n)), np.empty(K)
        for k in range(K):
            if solve == "theta":
                np.matmul(J[k].T, J[k], out=P)
                P.flat[:: n + 1] += RHO**2
                np.negative(J[k].T @ xi[k], out=f)
                result = theta.solve_trusted(P, f, None, None, lb, ub)
            else:
                A[:, :n] = J[k]
                result = residual.solve_trusted(Pr, fr, A, xi[k], low, high)
            x[k], times[k] = result.x[:n], result.solve_time
        out += [x, times[1:]]  # (the first call sets the model up)
    return out[0], out[1], out[2], out[3]


def measure(path: Path, n: int) -> tuple[float, ...]:
    """(n, numpy, Stepper.run, Stepper.run with the check off, DAQP's own time in it,
    DAQP's time over θ̇ alone and in residual form, the largest difference of the final θ,
    that of the two forms' θ̇) for the chain of n joints in ``path``; times in µs per step."""
    robot = qprr.Robot.load(path)
    q0 = np.full(n, 0.3) * np.where(np.arange(n) % 2, 1.0, -1.0)
    xi = twists(np.random.default_rng(n))
    limits = qprr.JointLimits(np.full(n, -np.inf), np.full(n, np.inf), qdot_max=2.0)
    checked = qprr.Stepper(robot, qprr.Damped(rho=RHO), DT, limits=limits)
    unchecked = qprr.Stepper(robot, qprr.Damped(rho=RHO), DT, limits=limits, cross_check="off")
    J = np.empty((6, n))
    damping = RHO**2 * np.eye(6)

    def numpy_loop() -> np.ndarray:
        q = q0
        for k in range(STEPS):
            robot.jacobian_into(q, J)
            q = q + DT * (J.T @ np.linalg.solve(J @ J.T + damping, xi[k]))
        return q

    own: list[float] = []  # DAQP's own time, median over a run's steps (wall clock, µs)

    def run() -> None:
        own.append(float(np.median(checked.run(q0, xi)[1].solve_time)) * 1e6)

    g0 = robot.fk(q0)
    g1 = g0.copy()
    g1[:3, 3] += [0.03, -0.02, 0.02]
    line = qprr.StraightLine(g0, g1, duration=STEPS * DT)

    def numpy_path() -> np.ndarray:  # (the same path's log twists, as bench_calls.py's loop)
        q = q0
        for twist in line.sample(DT).twists("log", "body"):
            robot.jacobian_into(q, J)
            q = q + DT * (J.T @ np.linalg.solve(J @ J.T + damping, twist))
        return q

    def plan() -> qprr.JointTrajectory:
        return qprr.resolved_rate(robot, line, q0, qprr.Damped(rho=RHO), dt=DT, limits=limits)

    methods = {"numpy": numpy_loop, "run": run, "run, check off": lambda: unchecked.run(q0, xi),
               "numpy, path": numpy_path, "resolved_rate": plan}
    best = dict.fromkeys(methods, np.inf)
    for _ in range(ROUNDS):
        for name, method in methods.items():
            start = time.thread_time()
            method()
            best[name] = min(best[name], (time.thread_time() - start) / STEPS * 1e6)
    q, sols = checked.run(q0, xi)
    assert not sols.active.any(), "a bound became active: the comparison assumes none"
    assert not plan().n_active.any(), "a bound became active in resolved_rate"
    Js = np.empty((STEPS, 6, n))
    for k in range(STEPS):
        robot.jacobian_into(q[k], Js[k])
    lb, ub = -limits.qdot_max, limits.qdot_max  # (no position limits: the velocity box)
    best_theta = best_residual = np.inf
    for _ in range(ROUNDS):
        qdot_theta, t_theta, qdot_residual, t_residual = forms(Js, xi, lb, ub)
        best_theta = min(best_theta, float(np.median(t_theta)) * 1e6)  # (as `own`)
        best_residual = min(best_residual, float(np.median(t_residual)) * 1e6)
    gap_forms = float(np.max(np.abs(qdot_theta - qdot_residual)))
    return (n, best["numpy"], best["run"], best["run, check off"], best["numpy, path"],
            best["resolved_rate"], min(own), best_theta, best_residual,
            float(np.max(np.abs(q[-1] - numpy_loop()))), gap_forms)


rows = []
with tempfile.TemporaryDirectory() as folder:
    for n in SIZES:
        path = Path(folder) / f"chain{n}.xml"
        path.write_text(chain_mjcf(n))
        rows.append(measure(path, n))

print("| n | form | numpy µs/step | `Stepper.run` µs/step | ratio | check off | ratio | "
      "numpy on the path µs/step | `resolved_rate` µs/step | ratio |")
print("|---|---|---|---|---|---|---|---|---|---|")
for n, num, run, off, num_path, plan, *_ in rows:
    form = "residual" if n >= RESIDUAL_MIN_JOINTS else "θ̇"
    print(f"| {n} | {form} | {num:.1f} | {run:.1f} | {run / num:.2f}× | {off:.1f} | "
          f"{off / num:.2f}× | {num_path:.1f} | {plan:.1f} | {plan / num_path:.2f}× |")
print()
print("| n | DAQP's own µs in `Stepper.run` | DAQP θ̇ form µs | DAQP residual form µs | "
      "max \\|Δθ\\| vs numpy rad | max \\|Δθ̇\\| of the forms rad/s |")
print("|---|---|---|---|---|---|")
for n, *_, own, theta, resid, gap, gap_forms in rows:
    print(f"| {n} | {own:.1f} | {theta:.1f} | {resid:.1f} | {gap:.1e} | {gap_forms:.1e} |")

fig = Figure(figsize=(6.0, 3.6))
ax = fig.add_subplot()
ns = [r[0] for r in rows]
for col, label in ((1, "numpy closed form"), (2, "Stepper.run"), (3, "Stepper.run, check off"),
                   (5, "resolved_rate"), (6, "DAQP's own time in Stepper.run"),
                   (7, "DAQP, θ̇ form"), (8, "DAQP, residual form")):
    ax.plot(ns, [r[col] for r in rows], "o-", label=label)
ax.set_xlabel("joints n")
ax.set_ylabel("µs per step")
ax.set_xticks(ns)
ax.set_title("Cost per step against the number of joints (Damped, no bound active)")
ax.legend()
ax.grid(alpha=0.3)
save_figure(fig, FIGURES / "bench_joints.png")
print(f"wrote {FIGURES / 'bench_joints.png'}")
