"""Extending qprr with a new variant: damping that grows as the manipulability falls.

ManipulabilityDamped (after Nakamura & Hanafusa 1986) damps with
ρ(J) = ρ_min + (ρ_max − ρ_min)(1 − w/w₀)² while w = √det(JJᵀ) < w₀, and ρ_min above w₀.
It is a Damped whose ρ depends on J: one method, and the QP, the closed form (also with joints
fixed at their bounds), the cross-check and every entry point follow. Run from the repository
root: ``python docs/examples/extend_variant.py``.
"""

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.compare import CompareConfig, run_comparison
from qprr.plot import save_figure

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "extend_variant.png"


@dataclass(frozen=True, repr=False)
class ManipulabilityDamped(qprr.Damped):
    """Damped least squares with ρ(J) rising from rho (ρ_min) to rho_max as w(J) → 0."""

    rho_max: float = 0.1
    w0: float = 0.02

    def damping(self, J: np.ndarray) -> float:
        """ρ(J) = ρ_min + (ρ_max − ρ_min)(1 − w/w₀)² for w = √det(JJᵀ) < w₀ (Nakamura 1986)."""
        w = float(np.prod(np.linalg.svd(J, compute_uv=False)))
        return self.rho + (self.rho_max - self.rho) * max(0.0, 1.0 - w / self.w0) ** 2


qprr.variants.register(
    "manipulability_damped", lambda *, rho=0.01, **_: ManipulabilityDamped(rho=rho))
variant = ManipulabilityDamped(rho=0.005, rho_max=0.1, w0=0.02)

# 1. One QP, checked against its closed form, near the UR5e's wrist singularity.
robot = qprr.Robot.load("ur5e")
q = robot.home.copy()
q[4] = 0.02  # wrist nearly singular
J = robot.jacobian(q)
sol = qprr.solve(J, np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.2]), variant)
print(f"solve: ρ = {variant.damping(J):.4f}, deviation {sol.deviation:.1e} rad/s")

# 2. Steps and a planned trajectory with joint limits.
limits = qprr.JointLimits.from_robot(robot)
g0 = robot.fk(robot.home)
path = qprr.StraightLine(g0, g0 @ qprr.lie.exp(np.array([0.05, 0.05, 0.0, 0.0, 0.0, 0.3])),
                         duration=1.0)
twists = path.sample(0.01).twists("log", "body")
qs, sols = qprr.Stepper(robot, variant, 0.01, limits=limits).run(robot.home, twists)
print(f"Stepper.run: {len(sols)} steps, max deviation {np.nanmax(sols.deviation):.1e} rad/s")
traj = qprr.resolved_rate(robot, path, robot.home, variant, dt=0.01, integrator="rk4",
                          limits=limits, gain=5.0)
print(f"resolved_rate: planned error {1e3 * traj.position_error.max():.3f} mm")

# 3. The solver comparison, by the registered name.
rows = run_comparison(CompareConfig(
    solvers=("daqp", "quadprog"), variants=("manipulability_damped",), limits=("none", "robot"),
    levels=("default",), robots=("ur5e",), n_random=1, n_trajectory=0, singular=True,
    trajectory_levels=("default",), only=None))
qp_rows = [r for r in rows if r["record"] == "qp"]
print(f"compare: {sum(r['status'] == 'solved' for r in qp_rows)} of {len(qp_rows)} solved")

# The damping along the UR5e's wrist as it passes through the singularity (θ_5 → 0).
wrist = np.linspace(-0.3, 0.3, 301)
qs_wrist = np.repeat(robot.home[None], wrist.size, axis=0)
qs_wrist[:, 4] = wrist
rho = [variant.damping(robot.jacobian(qk)) for qk in qs_wrist]
fig = Figure(figsize=(6, 3.2))
ax = fig.add_subplot()
ax.plot(wrist, rho)
ax.set(xlabel="θ₅ (rad)", ylabel="ρ(J)", title="ManipulabilityDamped near the wrist singularity")
ax.grid(alpha=0.3)
save_figure(fig, FIGURE)
