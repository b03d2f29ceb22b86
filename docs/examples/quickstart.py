"""README quickstart: plan a Panda straight line by resolved rate and track it in MuJoCo."""

import os
from pathlib import Path

import numpy as np

import qprr

# Figures go to docs/figures, or to $QPRR_FIGURES (the tests write to a temporary folder).
FIGURES = Path(os.environ.get("QPRR_FIGURES") or Path(__file__).resolve().parents[1] / "figures")

robot = qprr.Robot.load("panda")
g0 = robot.fk(robot.home)                       # 4×4 pose of the flange at home
g1 = g0 @ qprr.lie.exp(np.array([0.1, 0.1, -0.05, 0.0, 0.3, 0.2]))  # a body-frame screw away
path = qprr.StraightLine(g0, g1, duration=2.0)  # quintic timing, screw interpolation

J = robot.jacobian(robot.home, frame="body")    # 6×7 body Jacobian, rows (v, ω)
sol = qprr.solve(J, path.body_twist(1.0), qprr.Damped(rho=0.05))  # one checked QP
print(f"QP vs closed form: {sol.deviation:.1e} rad/s")

stepper = qprr.Stepper(robot, qprr.Damped(rho=0.01), dt=0.01)  # many steps: set up once
q, sols = stepper.run(robot.home, path.sample(0.01).twists("log", "body"))  # Euler, checked
end_error = qprr.lie.pose_error(robot.fk(q[-1]), g1)[0]  # (m, rad)
print(f"{len(sols)} Euler steps, end error {1e3 * end_error:.2f} mm")

traj = qprr.resolved_rate(robot, path, robot.home, qprr.Damped(rho=0.01), dt=0.01,
                          integrator="rk4", limits=qprr.JointLimits.from_robot(robot))
log = qprr.track(robot, traj.spline(), desired=path.pose)
print(f"planned: {1e3 * traj.position_error.max():.4f} mm, "
      f"tracked: {1e3 * log.summary()['rms_position_error_desired']:.3f} mm rms")

from qprr.plot import plot_summary  # noqa: E402  (kept last so the example reads top-down)

plot_summary(traj, log, FIGURES / "quickstart.png", qdot_max=robot.qdot_max)
