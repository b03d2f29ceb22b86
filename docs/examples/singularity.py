"""Problem 2, blow-up near a singularity: UR5e through its wrist singularity θ5 = 0.

Run from the repository root: ``python docs/examples/singularity.py``. Straight lines from
g(q_a) to g(q_b), with θ5 going from −0.3 to +0.3 rad, planned with Moore–Penrose and with
Damped(ρ). It prints σ_min, peak joint rates and task errors, and writes
docs/figures/singularity.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import plot_conditioning, plot_rate_limits, plot_task_error, save_figure
from qprr.reference import node_twists

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "singularity.png"
DT = 0.01
RHO = 0.05

robot = qprr.Robot.load("ur5e")
q_a = np.array([0.0, -1.3, 1.6, -1.8, -0.3, 0.4])


def wrist_line(d4: float) -> qprr.StraightLine:
    """The line from g(q_a) to g(q_b), q_b = q_a + (0, 0, 0, d4, 0.6, 0)."""
    q_b = q_a + np.array([0.0, 0.0, 0.0, d4, 0.6, 0.0])
    return qprr.StraightLine(robot.fk(q_a), robot.fk(q_b), duration=1.0)


def exact_mp(path: qprr.StraightLine) -> qprr.JointTrajectory:
    """Moore–Penrose integrated accurately (adaptive RK45 on the path's own twist)."""
    return qprr.resolved_rate(robot, path, q_a, qprr.MoorePenrose(), dt=DT, integrator="rk45",
                              twist="exact", cross_check="off", rtol=1e-10, atol=1e-12)


def sample_twists(path: qprr.StraightLine) -> np.ndarray:
    """ξ(t_k) estimated from the waypoints' log twists (node_twists: the interpolated segment
    twists; at the ends, the adjacent segment's). The sample rates θ̇_k = J^†(θ_k) ξ(t_k) are
    solved with the path's own ξ(t_k), which this matches to second order inside and which is
    0 at both ends, where the path is at rest."""
    waypoints = path.sample(DT)
    return node_twists(waypoints.twists("log", "body"), waypoints.t)


def bound_fraction(traj: qprr.JointTrajectory, path: qprr.StraightLine) -> float:
    """max_k ‖θ̇_k‖ / (‖ξ(t_k)‖/(2ρ)), with ξ(t_k) from sample_twists (nonzero at the ends,
    where θ̇_k = 0, so the ratio is 0 there rather than 0/0)."""
    rates = np.linalg.norm(traj.qdot, axis=1)
    return float(np.max(rates * 2.0 * RHO / np.linalg.norm(sample_twists(path), axis=1)))


# 1. Through the singularity: only θ5 moves, so q(t) = q_a + s(t)(q_b − q_a) follows the line
#    exactly and passes through θ5 = 0 at t = 0.5 s.
through = wrist_line(0.0)
try:
    qprr.resolved_rate(robot, through, q_a, qprr.MoorePenrose(), dt=DT)
except qprr.SingularJacobianError as err:
    p = err.partial
    def rounded(x: float) -> str:  # values at round-off level vary from run to run
        return "0 (< 1e-12)" if abs(x) < 1e-12 else f"{x:.1e}"

    print(f"through θ5 = 0, Moore–Penrose: SingularJacobianError at step {err.step} "
          f"(t = {p.t[-1]:.2f} s, θ5 = {rounded(p.q[-1, 4])} rad, σ_min = "
          f"{rounded(err.sigma_min)}); err.partial has {len(p)} samples, max error "
          f"{rounded(p.position_error.max())} m")
damped = qprr.resolved_rate(robot, through, q_a, qprr.Damped(rho=RHO), dt=DT)
print(f"through θ5 = 0, Damped(ρ = {RHO}): min σ_min {damped.sigma_min.min():.1e}, "
      f"peak |θ̇| {np.abs(damped.qdot).max():.2f} rad/s, "
      f"max error {1e3 * damped.position_error.max():.3f} mm")

# 2. Near the singularity: an offset d4 in wrist 1 makes the line miss the singular set by a
#    little; the exact solution must flip the wrist (θ4, θ6 turn by about π) as it passes.
print()
print(f"{'d4 [rad]':>8} | {'MP exact: min σ':>15} {'peak |θ̇|':>9} {'max err [m]':>11} | "
      f"{'MP Euler: peak |θ̇|':>19} | {'Damped: min σ':>13} {'peak |θ̇|':>9} "
      f"{'‖θ̇‖/bound':>10} {'max err [mm]':>12}")
trajs = {}
for d4 in (0.2, 0.1, 0.05, 0.02):
    path = wrist_line(d4)
    mp = exact_mp(path)
    try:
        euler = qprr.resolved_rate(robot, path, q_a, qprr.MoorePenrose(), dt=DT)
        euler_text = f"{np.abs(euler.qdot).max():19.1f}"
    except qprr.QprrError as err:
        euler_text = f"{type(err).__name__ + ' @' + str(err.step):>19}"
    dmp = qprr.resolved_rate(robot, path, q_a, qprr.Damped(rho=RHO), dt=DT)
    trajs[d4] = (mp, dmp)
    print(f"{d4:8.2f} | {mp.sigma_min.min():15.1e} {np.abs(mp.qdot).max():9.1f} "
          f"{mp.position_error.max():11.1e} | {euler_text} | {dmp.sigma_min.min():13.1e} "
          f"{np.abs(dmp.qdot).max():9.2f} {bound_fraction(dmp, path):10.3f} "
          f"{1e3 * dmp.position_error.max():12.2f}")
print(f"(velocity limit of every UR5e joint: {robot.qdot_max[0]:.2f} rad/s; "
      f"bound ‖ξ‖/(2ρ) with ρ = {RHO})")

# Figure: d4 = 0.05, Moore–Penrose (exact) vs Damped, with the qprr.plot panels.
mp, dmp = trajs[0.05]
fig = Figure(figsize=(11, 8.5))
grid = fig.subplots(3, 2, sharex=True)
for col, (traj, name) in enumerate([(mp, "Moore–Penrose (exact, RK45)"),
                                    (dmp, f"Damped ρ = {RHO} (Euler, Δt = {DT} s)")]):
    plot_conditioning(traj, which="sigma_min", log_scale=True, ax=grid[0, col])
    grid[0, col].set_ylim(1e-4, 0.3)
    grid[0, col].set_title(name, fontsize="medium")
    plot_rate_limits(traj, robot.qdot_max, ax=grid[1, col])
    grid[1, col].set_yscale("log")
    grid[1, col].set_ylim(1e-4, 1e3)
    grid[1, col].set_title("")
    plot_task_error(traj, which="position", ax=grid[2, col])
    grid[2, col].set_yscale("log")
    grid[2, col].set_ylim(1e-9, 1e2)
    grid[2, col].set_title("")
    for ax in grid[:2, col]:
        ax.set_xlabel("")
bound = np.linalg.norm(sample_twists(wrist_line(0.05)), axis=1) / (2 * RHO)
grid[1, 1].plot(dmp.t, bound, color="k", ls=":", lw=1.5, label="‖ξ(t_k)‖/(2ρ)")
handles, labels = grid[1, 1].get_legend_handles_labels()
for ax in grid[1]:
    ax.get_legend().remove()
fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize="small",
           bbox_to_anchor=(0.5, -0.01))
fig.suptitle("UR5e, straight line past the wrist singularity (d4 = 0.05 rad)")
save_figure(fig, FIGURE)
print("wrote docs/figures/singularity.png")
