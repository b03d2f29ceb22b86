"""Extending qprr with a new constraint: braking zones before the joint limits.

Within ``margin`` of a position limit, a joint's rate towards it is capped in proportion to the
distance left, ub_i = q̇max_i·clip((q_max,i − θ_i)/margin, 0, 1) and likewise for lb_i: the arm
slows down before a limit instead of stopping at it. A Constraint is one method, the box it puts
on θ̇ at (θ, Δt); the step kernel intersects it with the other limits and certifies the answer
against the result. Run from the repository root: ``python docs/examples/extend_constraint.py``.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.compare import CompareConfig, register_limits, run_comparison
from qprr.constraints import Constraint
from qprr.plot import save_figure

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "extend_constraint.png"


class BrakingZone(Constraint):
    """|θ̇_i| towards a limit ≤ q̇max_i·(distance to it)/margin within the margin."""

    def __init__(self, q_min, q_max, qdot_max, margin: float = 0.3, names=None) -> None:
        self.q_min, self.q_max = np.asarray(q_min, float), np.asarray(q_max, float)
        self.qdot_max = np.broadcast_to(np.asarray(qdot_max, float), self.q_min.shape).copy()
        self.margin, self.names = float(margin), names

    @property
    def n(self) -> int:
        return self.q_min.size

    def rate_bounds(self, q, dt, out=None):
        """lb = −q̇max·clip((θ − q_min)/m, 0, 1), ub = q̇max·clip((q_max − θ)/m, 0, 1)."""
        box = np.empty((2, self.n)) if out is None else out
        box[0] = -self.qdot_max * np.clip((q - self.q_min) / self.margin, 0.0, 1.0)
        box[1] = self.qdot_max * np.clip((self.q_max - q) / self.margin, 0.0, 1.0)
        return box[0], box[1]


robot = qprr.Robot.load("panda")
braking = BrakingZone(robot.q_min, robot.q_max, qdot_max=1.0, margin=0.3,
                      names=robot.joint_names)
limits = [qprr.JointLimits.from_robot(robot), braking]  # the kernel intersects the boxes
register_limits("braking", lambda case, config: BrakingZone(case.q_min, case.q_max, 1.0))

# 1. One QP near joint 4's upper limit, asking for 0.5 rad/s towards it: capped, and checked.
q = robot.home.copy()
q[3] = robot.q_max[3] - 0.05
J = robot.jacobian(q)
towards = 0.5 * J[:, 3]  # the body twist of joint 4 turning at 0.5 rad/s
sol = qprr.solve(J, towards, qprr.Damped(rho=0.05), limits=limits, q=q, dt=0.01)
print(f"solve: joint 4 rate {sol.qdot[3]:+.3f} ≤ {sol.ub[3]:.3f} rad/s, "
      f"{sol.n_active} active, deviation {sol.deviation:.1e}")

# 2. Steps and a planned trajectory that drives joint 4 towards its limit.
g0 = robot.fk(q)
path = qprr.StraightLine(g0, g0 @ qprr.lie.exp(0.2 * J[:, 3]), duration=1.0)
twists = path.sample(0.01).twists("log", "body")
qs, sols = qprr.Stepper(robot, qprr.Damped(rho=0.05), 0.01, limits=limits).run(q, twists)
print(f"Stepper.run: {int((sols.n_active > 0).sum())} of {len(sols)} steps braked")
traj = qprr.resolved_rate(robot, path, q, qprr.Damped(rho=0.05), dt=0.01, limits=limits)
print(f"resolved_rate: joint 4 ends {robot.q_max[3] - traj.q[-1, 3]:.4f} rad from its limit")

# 3. The solver comparison, with the registered limit mode.
rows = run_comparison(CompareConfig(
    solvers=("daqp", "quadprog"), variants=("damped",), limits=("braking",), levels=("default",),
    robots=("panda",), n_random=2, n_trajectory=0, singular=False,
    trajectory_levels=("default",), only=None))
qp_rows = [r for r in rows if r["record"] == "qp"]
print(f"compare: {sum(r['status'] == 'solved' for r in qp_rows)} of {len(qp_rows)} solved")

# Joint 4's distance to its limit and its rate, with the braking cap q̇max·distance/margin.
fig = Figure(figsize=(6, 3.2))
ax = fig.add_subplot()
gap = robot.q_max[3] - traj.q[:, 3]
ax.plot(traj.t, traj.qdot[:, 3], label="θ̇₄ (rad/s)")
ax.plot(traj.t, np.minimum(1.0, gap / braking.margin), "--", label="braking cap (rad/s)")
ax.plot(traj.t, gap, label="q_max − θ₄ (rad)")
ax.set(xlabel="t (s)", title="Braking zone before joint 4's limit")
ax.legend()
ax.grid(alpha=0.3)
save_figure(fig, FIGURE)
