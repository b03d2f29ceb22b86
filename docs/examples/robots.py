"""Real robots end to end: MuJoCo Menagerie arms and a URDF arm, planned and tracked.

Run from the repository root: ``python docs/examples/robots.py``. It loads the Menagerie UR5e
and Panda (with its hand) and a small URDF arm from tests/data, plans a 10 cm + 20° line from
each robot's home, tracks it with the default gains and with the inverse-dynamics
feed-forward, prints the numbers quoted on the "Real robots" page and writes
docs/figures/robots.png.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import qprr
from qprr.lie import rotation_exp

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")

ARMS = [
    ("tests/data/menagerie/ur5e.xml", "attachment_site"),  # a site
    ("tests/data/menagerie/panda.xml", "hand"),  # a body: the file has no site
    ("tests/data/arm6.urdf", "tool0"),  # a URDF link on a fixed joint
]

fig, axes = plt.subplots(1, len(ARMS), figsize=(12, 3.2), sharey=True)
for ax, (path, ee) in zip(axes, ARMS, strict=True):
    robot = qprr.Robot.load(path, ee)
    print(f"{robot.name}: {robot.n} joints {robot.joint_names}, end-effector {robot.ee_kind} "
          f"{robot.ee!r}, home from {robot.home_source}")
    print(f"  torque limits {robot.torque_max}, default bandwidth {robot.bandwidth:.0f} rad/s, "
          f"kp {np.round(robot.kp, 1)}")

    # A 10 cm + 20° screw line from the home pose, planned with the joint limits.
    g0 = robot.fk(robot.home)
    g1 = g0.copy()
    g1[:3, 3] += [0.06, 0.0, -0.08]
    g1[:3, :3] = g0[:3, :3] @ rotation_exp(np.radians(20.0) * np.array([0.48, -0.6, 0.64]))
    line = qprr.StraightLine(g0, g1, 2.0, timing="quintic", interpolation="screw")
    limits = qprr.JointLimits.from_robot(robot)
    traj = qprr.resolved_rate(robot, line, robot.home, qprr.Damped(rho=0.02), dt=0.01,
                              limits=limits, gain=5.0)
    q_end = qprr.ik(robot, g1, robot.home, limits=limits)
    print(f"  plan: max {1e3 * traj.position_error.max():.3f} mm off the line, inside the "
          f"limits: {robot.within_limits(traj.q[-1])}; ik residual "
          f"{np.abs(robot.fk(q_end) - g1).max():.1e}")

    # Track: PD + bias compensation with the default gains, then computed torque.
    spline = traj.spline()
    pd = qprr.track(robot, spline, desired=line.pose)
    ff = qprr.track(robot, spline, desired=line.pose, feedforward="inverse_dynamics")
    s, f = pd.summary(), ff.summary()
    print(f"  track ({pd.actuation}): PD {1e3 * s['rms_position_error_desired']:.3f} mm rms vs "
          f"the line, at a torque limit {100 * s['saturation_fraction']:.0f} % of the time; "
          f"feed-forward {1e3 * f['rms_position_error_planned']:.4f} mm rms vs the plan")

    ax.semilogy(pd.t, 1e3 * pd.position_error_planned + 1e-6, label="PD + bias")
    ax.semilogy(ff.t, 1e3 * ff.position_error_planned + 1e-6, label="inverse dynamics")
    ax.set_title(f"{robot.name} ({robot.ee})")
    ax.set_xlabel("t (s)")
axes[0].set_ylabel("tracked vs planned (mm)")
axes[0].legend()
fig.tight_layout()
FIGURES.mkdir(parents=True, exist_ok=True)
fig.savefig(FIGURES / "robots.png", dpi=110)
print(f"wrote {FIGURES / 'robots.png'}")
