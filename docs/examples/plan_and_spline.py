"""Plan by resolved rate, compare with IK at the waypoints, and spline the result.

Run from the repository root: ``python docs/examples/plan_and_spline.py``. It plans a rotating
Panda straight line (RK4, log twists), solves IK at every waypoint of the same line
(``waypoint_ik``) on the Panda and on the UR5e, evaluates the cubic Hermite spline, shows the
partial result a failure keeps, and writes docs/figures/plan_and_spline.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import plot_joints, save_figure

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "plan_and_spline.png"


def rotating_line(robot: qprr.Robot, q0: np.ndarray) -> qprr.StraightLine:
    """15 cm and 0.71 rad away from g(q0), in 1 s (screw interpolation, quintic timing)."""
    g0 = robot.fk(q0)
    g1 = g0.copy()
    g1[:3, 3] += [0.10, 0.08, -0.08]
    g1[:3, :3] = qprr.lie.rotation_exp(np.array([0.3, -0.4, 0.5])) @ g0[:3, :3]
    return qprr.StraightLine(g0, g1, duration=1.0)


panda = qprr.Robot.load("panda")
q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])
path = rotating_line(panda, q0)

# 1. Resolved rate: one checked QP per RK4 stage.
traj = qprr.resolved_rate(panda, path, q0, qprr.MoorePenrose(), dt=0.05, integrator="rk4")
s = traj.summary()
print(f"resolved rate ({traj.method}): {len(traj)} samples, max error "
      f"{s['max_position_error']:.1e} m / {s['max_rotation_error']:.1e} rad, "
      f"min σ_min {s['min_sigma']:.3f}, peak |θ̇| {s['peak_joint_rate']:.2f} rad/s, "
      f"max cross-check deviation {s['max_deviation']:.1e} rad/s")

# 2. IK at every waypoint vs resolved rate, redundant (Panda) and not (UR5e).
ur5e = qprr.Robot.load("ur5e")
q0_ur = np.array([0.3, -1.3, 1.6, -1.8, -1.2, 0.4])
print(f"{'robot':<6} {'dt [s]':>6} {'IK max error [m]':>17} {'max |Δθ| [rad]':>15} "
      f"{'‖J Δθ‖/(‖J‖‖Δθ‖)':>18}")
for robot, start in ((panda, q0), (ur5e, q0_ur)):
    line = rotating_line(robot, start)
    for dt in (0.02, 0.01):
        ik = qprr.waypoint_ik(robot, line, start, qprr.MoorePenrose(), dt=dt)
        rr = qprr.resolved_rate(robot, line, start, qprr.MoorePenrose(), dt=dt,
                                integrator="rk4")
        d = ik.q - rr.q
        k = int(np.argmax(np.linalg.norm(d, axis=1)))
        J = robot.jacobian(rr.q[k])
        task = np.linalg.norm(J @ d[k]) / (np.linalg.norm(J, 2) * np.linalg.norm(d[k]))
        print(f"{robot.name:<6} {dt:6.2f} {ik.position_error.max():17.1e} "
              f"{np.abs(d).max():15.1e} {task:18.1e}")

# 3. The cubic Hermite spline through (t_k, θ_k, θ̇_k), θ̇_k = J^†(θ_k) ξ(t_k). On a path, ξ(t_k)
#    is the path's own twist at t_k with twist="log" as with twist="exact" (0 at both ends, where
#    the path is at rest); the two differ in the twists that drive the RK4 stages: the segments'
#    log twists or the path's.
spline = traj.spline()
at_samples = max(np.abs(spline.q(traj.t) - traj.q).max(),
                 np.abs(spline.qdot(traj.t) - traj.qdot).max())
print(f"spline: max |θ*(t_k) − θ_k|, |θ̇*(t_k) − θ̇_k| = {at_samples:.1e}")
plans = {}
for twist in ("log", "exact"):
    for dt in (0.05, 0.01):
        planned = qprr.resolved_rate(panda, path, q0, qprr.MoorePenrose(), dt=dt,
                                     integrator="rk4", twist=twist)
        plans[twist, dt] = planned
        sp = planned.spline()
        mid = 0.5 * (planned.t[:-1] + planned.t[1:])
        between = max(np.linalg.norm(panda.fk(q)[:3, 3] - path.pose(t)[:3, 3])
                      for q, t in zip(sp.q(mid), mid, strict=True))
        print(f"  twist={twist!r:<8} dt = {dt:.2f} s: EE error halfway between samples "
              f"{between:.1e} m, peak |θ̈*| {np.abs(sp.qddot(np.linspace(0, 1, 2001))).max():5.2f}"
              f" rad/s²")

# 4. A failure keeps what was computed: Moore–Penrose into the UR5e wrist singularity.
q_b = np.array([0.0, -1.3, 1.6, -1.8, 0.3, 0.4])
q_a = q_b - [0.0, 0.0, 0.0, 0.0, 0.6, 0.0]
through = qprr.StraightLine(ur5e.fk(q_a), ur5e.fk(q_b), duration=1.0)
try:
    qprr.resolved_rate(ur5e, through, q_a, qprr.MoorePenrose(), dt=0.01)
except qprr.QprrError as err:
    print(f"{type(err).__name__} at step {err.step}: err.partial is a JointTrajectory of "
          f"{len(err.partial)} samples up to t = {err.partial.t[-1]:.2f} s")

fig = Figure(figsize=(9, 8.4))
axes = fig.subplots(3, 1, sharex=True)
plot_joints(traj, ax=axes[:2])  # the samples θ_k, θ̇_k (dots), twist="log"
plot_joints(plans["exact", 0.05], which="qdot", ax=axes[2])
dense = np.linspace(traj.t[0], traj.t[-1], 400)
exact_spline = plans["exact", 0.05].spline()
for ax, values in zip(axes, (spline.q(dense), spline.qdot(dense), exact_spline.qdot(dense)),
                      strict=True):
    for i in range(panda.n):
        ax.plot(dense, values[:, i], color=ax.get_lines()[i].get_color(), lw=0.8, alpha=0.6)
axes[0].set_title("Panda, resolved rate (RK4, Δt = 0.05 s): samples (dots) and the cubic "
                  "Hermite spline (thin)", fontsize="medium")
axes[1].set_ylabel('θ̇ [rad/s], twist="log"')
axes[2].set_ylabel('θ̇ [rad/s], twist="exact"')
axes[2].set_title("")
axes[1].set_xlabel("")
for ax in axes[1:]:
    ax.get_legend().remove()
save_figure(fig, FIGURE)
print("wrote docs/figures/plan_and_spline.png")
