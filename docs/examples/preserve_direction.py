"""Direction-preserving limits: a velocity-limited straight line on the Panda.

Run from the repository root: ``python docs/examples/preserve_direction.py``. The same line,
open loop (Euler on the log twists), with the joint velocity limits at 30 % of the Panda's:

* the plain least-squares QP, Damped(ρ = 1e-3) with the limits as a box: where a limit binds it
  minimises ‖ξ − Jθ̇‖² inside the box, so Jθ̇ turns away from ξ and the hand leaves the line;
* Moore–Penrose with ``preserve_direction=True``: Jθ̇ = αξ with the largest α ∈ [0, 1] the
  limits allow, so the hand stays on the line and only slows down — a time scaling of the path,
  s(t) = Σ α_k Δs_k instead of s*(t).

It asserts Jθ̇_k ∥ ξ_k (to 1e-9) at every step, prints α and the distances off the line, and
writes docs/figures/preserve_direction.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import save_figure

FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "preserve_direction.png"
DT = 0.005
SPEED = 0.3  # velocity limits: this fraction of the Panda's

robot = qprr.Robot.load("panda")
g0 = robot.fk(robot.home)
g1 = g0.copy()
g1[:3, 3] += [0.25, -0.2, -0.15]  # 0.35 m, orientation fixed
line = qprr.StraightLine(g0, g1, duration=0.6)
limits = qprr.JointLimits(robot.q_min, robot.q_max, SPEED * robot.qdot_max,
                          names=robot.joint_names)
xi = line.sample(DT).twists("log", "body")  # ξ_k, body frame, (v, ω)

plain = qprr.Stepper(robot, qprr.Damped(rho=1e-3), dt=DT, limits=limits)
keep = qprr.Stepper(robot, qprr.MoorePenrose(), dt=DT, limits=limits, preserve_direction=True)
q_plain, s_plain = plain.run(robot.home, xi)
q_keep, s_keep = keep.run(robot.home, xi)

# Jθ̇ = αξ at every step: the direction kept, only the speed given up.
J = np.array([robot.fk_jacobian(q)[1] for q in q_keep[:-1]])
parallel = np.abs(np.einsum("kij,kj->ki", J, s_keep.qdot) - s_keep.scale[:, None] * xi).max()
assert parallel <= 1e-9, parallel
assert (np.abs(s_keep.qdot) <= limits.qdot_max * (1 + 1e-9)).all()
alpha = s_keep.scale


def along_and_off(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Progress s ∈ [0, 1] along the line and distance off it (m) of the hand at each q."""
    p = np.array([robot.fk(qk)[:3, 3] for qk in q]) - g0[:3, 3]
    d = g1[:3, 3] - g0[:3, 3]
    s = p @ d / (d @ d)
    return s, np.linalg.norm(p - np.outer(s, d), axis=1)


t = np.arange(len(xi) + 1) * DT
s_ref = np.array([np.linalg.norm(line.pose(min(tk, line.t_end))[:3, 3] - g0[:3, 3])
                  for tk in t]) / np.linalg.norm(g1[:3, 3] - g0[:3, 3])
s_p, off_p = along_and_off(q_plain)
s_k, off_k = along_and_off(q_keep)
# The time scaling implied: each step covers α_k of the reference's Δs_k.
s_implied = np.concatenate([[0.0], np.cumsum(alpha * np.diff(s_ref))])
assert off_k.max() < 1e-2 * off_p.max(), (off_k.max(), off_p.max())
assert np.abs(s_k - s_implied).max() < 1e-3

print(f"velocity limits at {SPEED:.0%} of the Panda's; {len(xi)} Euler steps of {DT} s")
print(f"plain QP (Damped ρ = 1e-3, box): max distance off the line {1e3 * off_p.max():.2f} mm, "
      f"{int((s_plain.n_active > 0).sum())} steps with a bound active")
print(f"preserve_direction: max distance off the line {1e3 * off_k.max():.4f} mm (Euler "
      f"drift), max |Jθ̇ − αξ| = {parallel:.0e}; α from {alpha.min():.3f} to {alpha.max():.3f} "
      f"({int((alpha < 1).sum())} steps slowed)")
print(f"at t = {t[-1]:.2f} s: reference at s = {s_ref[-1]:.3f}, plain at s = {s_p[-1]:.3f}, "
      f"direction-preserving at s = {s_k[-1]:.3f} (Σ α_k Δs_k = {s_implied[-1]:.3f})")

fig = Figure(figsize=(11, 7.5))
(a, b), (c, d) = fig.subplots(2, 2, sharex=True)
a.plot(t[:-1], alpha, color="C2")
a.set_ylabel("α = Solution.scale")
a.set_ylim(0, 1.05)
a.set_title("scale of the task twist (preserve_direction)", fontsize="medium")
b.plot(t, s_ref, "k:", label="reference s*(t)")
b.plot(t, s_p, label="plain QP")
b.plot(t, s_k, label="preserve_direction")
b.plot(t, s_implied, ls="--", color="C2", lw=1, label="Σ α_k Δs*_k")
b.set_ylabel("progress along the line s")
b.set_title("path progress: the time scaling", fontsize="medium")
b.legend(fontsize="small")
c.semilogy(t[1:], off_p[1:], label="plain QP")
c.semilogy(t[1:], np.maximum(off_k[1:], 1e-12), label="preserve_direction")
c.set_ylabel("distance off the line (m)")
c.set_xlabel("t (s)")
c.set_title("path deviation", fontsize="medium")
c.legend(fontsize="small")
for sols, name in ((s_plain, "plain QP"), (s_keep, "preserve_direction")):
    d.plot(t[:-1], np.max(np.abs(sols.qdot) / limits.qdot_max, axis=1), label=name)
d.axhline(1.0, color="k", ls=":", label="limit")
d.set_ylabel("max_j |θ̇_j| / θ̇_max,j")
d.set_xlabel("t (s)")
d.set_title("joint rates against their limits", fontsize="medium")
d.legend(fontsize="small")
fig.suptitle(f"Panda, straight line with velocity limits at {SPEED:.0%}: "
             "least squares bends the path, preserve_direction slows down")
save_figure(fig, FIGURE)
print("wrote docs/figures/preserve_direction.png")
