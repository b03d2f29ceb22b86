"""Adaptive damping: UR5e along the wrist-singularity lines of singularity.py, against Damped.

Run from the repository root: ``python docs/examples/adaptive_damping.py``. The line through
θ5 = 0 (and the one that misses it by d4 = 0.05 rad) planned with AdaptiveDamped(ρ_max, ε) and
with Damped(ρ_max). It checks what the guide page "Adaptive damping" claims — Moore–Penrose to
1e-9 wherever σ_min ≥ ε, a task error before the arm first comes within ε orders of magnitude
below constant damping's, rates within the gain bound everywhere — prints the numbers and writes
docs/figures/adaptive_damping.png.
"""

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import qprr
from qprr.plot import save_figure

FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")
FIGURE = FIGURES / "adaptive_damping.png"
DT = 0.01
RHO_MAX = 0.025  # ρ at a singularity
EPS = 0.05  # the threshold ε on σ_min (ρ_max < ε/√2: the gain bound is 1/(2ρ_max√(1 − ρ_max²/ε²)))

robot = qprr.Robot.load("ur5e")
q_a = np.array([0.0, -1.3, 1.6, -1.8, -0.3, 0.4])  # as in singularity.py: θ5 from −0.3 to 0.3


def wrist_line(d4: float) -> qprr.StraightLine:
    """The line from g(q_a) to g(q_b), q_b = q_a + (0, 0, 0, d4, 0.6, 0) (singularity.py)."""
    q_b = q_a + np.array([0.0, 0.0, 0.0, d4, 0.6, 0.0])
    return qprr.StraightLine(robot.fk(q_a), robot.fk(q_b), duration=1.0)


adaptive = qprr.AdaptiveDamped(RHO_MAX, EPS)
damped = qprr.Damped(rho=RHO_MAX)
print(f"AdaptiveDamped(ρ_max = {RHO_MAX}, ε = {EPS}): gain bound ‖θ̇‖/‖ξ‖ ≤ "
      f"{adaptive.gain_bound():.3f} (1/ε = {1 / EPS:.0f}; Damped(ρ_max): 1/(2ρ_max) = "
      f"{1 / (2 * RHO_MAX):.0f})")

runs = {}
for d4 in (0.0, 0.05):
    path = wrist_line(d4)
    # RK4: its drift (O(Δt⁴)) stays below what the damping itself costs
    ad = qprr.resolved_rate(robot, path, q_a, adaptive, dt=DT, integrator="rk4")
    dmp = qprr.resolved_rate(robot, path, q_a, damped, dt=DT, integrator="rk4")
    J = np.array([robot.fk_jacobian(q)[1] for q in ad.q])
    xi = np.array([path.body_twist(t) for t in ad.t])  # the twists of the sample rates
    xi_norm = np.linalg.norm(xi, axis=1)
    moving = xi_norm > 0.0  # (ξ = 0 at the ends of the line, where θ̇ = 0)
    rho = adaptive.damping_batch(J)
    away = ad.sigma_min >= EPS
    k0 = int(np.argmax(~away))  # the first sample within the threshold

    # 1. Moore–Penrose wherever σ_min ≥ ε (NumPy's pinv as the reference).
    mp = np.array([np.linalg.pinv(Jk) @ x for Jk, x in zip(J, xi, strict=True)])
    gap = float(np.abs(ad.qdot[away] - mp[away]).max())
    assert gap <= 1e-9, gap
    assert (rho[away] == 0.0).all() and (rho[~away] > 0.0).all()
    # 2. The task error accrued before the arm first comes within ε.
    before_ad, before_d = ad.position_error[:k0].max(), dmp.position_error[:k0].max()
    assert before_ad <= 1e-3 * before_d, (before_ad, before_d)
    # 3. The rates within the gain bound, at every sample.
    gain = np.zeros(len(ad))
    gain[moving] = np.linalg.norm(ad.qdot[moving], axis=1) / xi_norm[moving]
    assert (gain <= adaptive.gain_bound() * (1 + 1e-9)).all()
    assert np.abs(ad.qdot[~moving]).max() == 0.0
    runs[d4] = (path, ad, dmp, rho, gain, mp, xi, k0)
    print(f"d4 = {d4:.2f}: min σ_min {ad.sigma_min.min():.1e}, within ε from t = "
          f"{ad.t[k0]:.2f} s; |θ̇ − J⁺ξ| where σ_min ≥ ε: {gap:.0e} rad/s")
    print(f"   position error before t = {ad.t[k0]:.2f} s: adaptive {before_ad:.1e} m, "
          f"Damped {before_d:.1e} m ({before_d / max(before_ad, 1e-300):.0e}×); "
          f"max over the line: adaptive {ad.position_error.max():.1e} m, "
          f"Damped {dmp.position_error.max():.1e} m")
    print(f"   peak ‖θ̇‖/‖ξ‖: adaptive {gain.max():.2f} (bound {adaptive.gain_bound():.2f}), "
          f"Moore–Penrose at the same configurations "
          f"{np.max(np.linalg.norm(mp[moving], axis=1) / xi_norm[moving]):.1f}")

# Figure: σ_min and ρ(t) on the line through θ5 = 0; the task errors; the gain on d4 = 0.05.
fig = Figure(figsize=(11, 7.5))
(a, b), (c, d) = fig.subplots(2, 2, sharex=True)
path, ad, dmp, rho, gain, mp, xi, k0 = runs[0.0]
a.semilogy(ad.t, ad.sigma_min, label="σ_min(J), through θ5 = 0")
a.semilogy(runs[0.05][1].t, runs[0.05][1].sigma_min, label="σ_min(J), d4 = 0.05")
a.axhline(EPS, color="k", ls=":", label="threshold ε")
a.set_ylabel("σ_min")
a.set_title("conditioning", fontsize="medium")
a.legend(fontsize="small")
b.plot(ad.t, rho, label="AdaptiveDamped ρ(J)")
b.axhline(RHO_MAX, color="C1", label="Damped ρ = ρ_max")
b.set_ylabel("ρ")
b.set_title("damping used (Solution.rho)", fontsize="medium")
b.legend(fontsize="small")
for ax in (a, b):
    ax.axvspan(ad.t[k0], ad.t[np.flatnonzero(ad.sigma_min < EPS)[-1]], color="0.9")
c.semilogy(ad.t[1:], ad.position_error[1:], label="AdaptiveDamped")
c.semilogy(dmp.t[1:], dmp.position_error[1:], label="Damped(ρ_max)")
c.axvline(ad.t[k0], color="k", ls=":", lw=1)
c.set_ylabel("position error (m)")
c.set_xlabel("t (s)")
c.set_title("task error, through θ5 = 0", fontsize="medium")
c.legend(fontsize="small")
path, ad, dmp, rho, gain, mp, xi, k0 = runs[0.05]
k = np.linalg.norm(xi, axis=1) > 0.0
xi_norm = np.linalg.norm(xi[k], axis=1)
d.semilogy(ad.t[k], np.linalg.norm(mp[k], axis=1) / xi_norm, color="C3",
           label="Moore–Penrose at the same θ")
d.semilogy(ad.t[k], gain[k], label="AdaptiveDamped")
d.semilogy(dmp.t[k], np.linalg.norm(dmp.qdot[k], axis=1) / xi_norm, label="Damped(ρ_max)")
d.axhline(adaptive.gain_bound(), color="k", ls=":", label="gain bound")
d.set_ylabel("‖θ̇‖ / ‖ξ‖")
d.set_xlabel("t (s)")
d.set_title("gain, d4 = 0.05", fontsize="medium")
d.legend(fontsize="small")
fig.suptitle(f"UR5e past the wrist singularity: AdaptiveDamped(ρ_max = {RHO_MAX}, ε = {EPS}) "
             "vs Damped(ρ_max)")
save_figure(fig, FIGURE)
print("wrote docs/figures/adaptive_damping.png")
