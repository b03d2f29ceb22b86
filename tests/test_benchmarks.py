"""pytest-benchmark benchmarks of a resolved-rate step: qprr against numpy and mink.

They measure and never assert a time. In the normal test run they are disabled (``addopts``
has ``--benchmark-disable``): each benchmarked call then runs once, and the test checks its
answer. To time them::

    python -m pytest tests/test_benchmarks.py --benchmark-enable --benchmark-group-by=group

The inputs are those of docs/examples/benchmark.py, shortened: the Panda on the demo path at
1 kHz with Damped(ρ = 0.05), position limits and velocity limits at 80 % of the unconstrained
peak rates; a block of 250 Euler steps from the planned θ with the planned twists.

The group ``calls`` times what users call (issue 11, as docs/examples/bench_calls.py does): the
demo path in 0.5 s at 1 kHz planned by ``qprr.resolved_rate`` (Euler open loop and
gain 5, RK4 gain 5, ``JointLimits.from_robot``) against the numpy loop doing the same work
(sample the path and its log twists; Jacobian, closed-form DLS, Euler; the same feedback term),
and mink in a closed loop.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import qprr
from qprr.backends import QpsolversBackend
from qprr.demo import demo_path

RHO = 0.05
DT = 0.001
BLOCK = 250


@pytest.fixture(scope="module")
def case():
    """(robot, limits, θ_0 of the block, its twists, the planned θ̇ and θ over the block)."""
    robot = qprr.Robot.load("panda")
    path = demo_path(robot, duration_scale=0.25)
    variant = qprr.Damped(rho=RHO)
    free = qprr.resolved_rate(robot, path, robot.home, variant, dt=DT,
                              limits=qprr.JointLimits.from_robot(robot, velocity=False))
    limits = qprr.JointLimits(robot.q_min, robot.q_max, 0.8 * np.abs(free.qdot).max(axis=0),
                              names=robot.joint_names)
    plan = qprr.resolved_rate(robot, path, robot.home, variant, dt=DT, limits=limits)
    k0 = int(np.argmax(np.convolve(plan.n_active > 0, np.ones(BLOCK), "valid")))
    twists = path.sample(DT).twists("log", "body")[k0:k0 + BLOCK]
    return (robot, limits, plan.q[k0], np.asarray(twists), plan.qdot[k0:k0 + BLOCK],
            plan.q[k0:k0 + BLOCK])


def numpy_block(robot, q, twists):
    J = np.empty((6, robot.n))
    damping = RHO**2 * np.eye(6)
    for xi in twists:
        robot.jacobian_into(q, J)
        q = q + DT * (J.T @ np.linalg.solve(J @ J.T + damping, xi))
    return q


@pytest.mark.benchmark(group="step")
def test_numpy_closed_form(benchmark, case):
    robot, _, q0, twists, _, _ = case
    q = benchmark(numpy_block, robot, q0, twists)
    # the baseline computes the unconstrained damped step, as the QP without limits does
    free = qprr.Stepper(robot, qprr.Damped(rho=RHO), DT).run(q0, twists)[0][-1]
    np.testing.assert_allclose(q, free, atol=1e-10)


@pytest.mark.benchmark(group="step")
def test_stepper_run(benchmark, case):
    robot, limits, q0, twists, _, _ = case
    stepper = qprr.Stepper(robot, qprr.Damped(rho=RHO), DT, limits=limits)
    q, sols = benchmark(stepper.run, q0, twists)
    assert len(sols) == BLOCK and np.count_nonzero(sols.n_active) > 0  # bounds bind here
    first = qprr.solve(robot.jacobian(q0), twists[0], qprr.Damped(rho=RHO), limits=limits,
                       q=q0, dt=DT)
    np.testing.assert_allclose(sols.qdot[0], first.qdot, atol=1e-12)
    assert (q >= limits.q_min).all() and (q <= limits.q_max).all()


@pytest.mark.benchmark(group="step")
def test_stepper_step(benchmark, case):
    robot, limits, q0, twists, _, _ = case
    stepper = qprr.Stepper(robot, qprr.Damped(rho=RHO), DT, limits=limits)

    def block():
        q = q0
        for xi in twists:
            q, _ = stepper.step(q, xi)
        return q

    q = benchmark(block)
    np.testing.assert_allclose(q, stepper.run(q0, twists)[0][-1], atol=1e-12)


@pytest.mark.benchmark(group="step")
@pytest.mark.parametrize("path", ["fast", "qpsolvers"])
def test_solve_loop(benchmark, case, path):
    robot, limits, q0, twists, _, _ = case
    backend = qprr.fast_backend("daqp") if path == "fast" else QpsolversBackend("daqp")
    variant = qprr.Damped(rho=RHO)

    def block():
        q, J = q0, np.empty((6, robot.n))
        for xi in twists:
            robot.jacobian_into(q, J)
            q = q + DT * qprr.solve(J, xi, variant, limits=limits, q=q, dt=DT,
                                    solver=backend).qdot
        return q

    q = benchmark(block)
    run = qprr.Stepper(robot, variant, DT, limits=limits).run(q0, twists)[0][-1]
    np.testing.assert_allclose(q, run, atol=1e-10)


@pytest.mark.benchmark(group="step")
def test_mink_solve_ik(benchmark, case):
    mink = pytest.importorskip("mink")
    robot, limits, q0, twists, _, planned_q = case
    configuration = mink.Configuration(robot.model)
    task = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=1.0)
    mink_limits = [mink.ConfigurationLimit(robot.model, gain=limits.gain),
                   mink.VelocityLimit(robot.model, dict(zip(robot.joint_names, limits.qdot_max,
                                                            strict=True)))]
    # target g(θ_k)·exp(ξ_k Δt) at the planned θ_k, as in docs/examples/benchmark.py
    targets = [mink.SE3.from_matrix(robot.fk(qk) @ qprr.lie.exp(xi * DT))
               for qk, xi in zip(planned_q, twists, strict=True)]

    def block():
        q = q0
        for target in targets:
            configuration.update(q)
            task.set_target(target)
            v = mink.solve_ik(configuration, [task], DT, "daqp", damping=RHO**2,
                              limits=mink_limits)
            q = configuration.integrate(v, DT)
        return q

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # mink warns on configurations at a limit (round-off)
        q = benchmark(block)
    assert (q >= limits.q_min - 1e-9).all() and (q <= limits.q_max + 1e-9).all()
    run = qprr.Stepper(robot, qprr.Damped(rho=RHO), DT, limits=limits).run(q0, twists)[0][-1]
    assert np.abs(q - run).max() < 1e-4  # the same task (mink's Jacobian carries jlog)


@pytest.mark.benchmark(group="backend")
@pytest.mark.parametrize("name", [n for n in qprr.FAST_BACKENDS
                                  if n in qprr.installed_backends()])
@pytest.mark.parametrize("path", ["fast", "qpsolvers"])
def test_backend_call(benchmark, case, name, path):
    """One box-constrained damped QP of the block, per backend and path."""
    robot, limits, q0, twists, _, _ = case
    backend = qprr.fast_backend(name) if path == "fast" else QpsolversBackend(name)
    J = robot.jacobian(q0)
    variant = qprr.Damped(rho=RHO)
    qp = variant.qp(J, twists[0])
    lb, ub = limits.bounds(q0, DT)
    backend.solve(qp.P, qp.q, None, None, lb, ub)  # the fast path sets its model up here
    result = benchmark(backend.solve, qp.P, qp.q, None, None, lb, ub)
    exact = qprr.solve(J, twists[0], variant, limits=limits, q=q0, dt=DT, solver="daqp").qdot
    assert np.abs(result.x - exact).max() <= 1e-6 * max(1.0, np.abs(exact).max())


# -- where users call it: resolved_rate, the numpy loop doing the same work, mink ---------------


@pytest.fixture(scope="module")
def calls():
    """(robot, path, limits): the demo path in 0.5 s, the robot's own limits."""
    robot = qprr.Robot.load("panda")
    return robot, demo_path(robot, duration_scale=0.5 / 8), qprr.JointLimits.from_robot(robot)


def numpy_plan(robot, path, gain):
    """The numpy loop of bench_calls.py: θ_{k+1} = θ_k + Δt Jᵀ(JJᵀ + ρ²I)⁻¹(ξ_k + K·e_k)."""
    samples = path.sample(DT)
    twists, poses = samples.twists("log", "body"), samples.poses
    J, damping, q = np.empty((6, robot.n)), RHO**2 * np.eye(6), robot.home.copy()
    for k, xi in enumerate(twists):
        robot.jacobian_into(q, J)
        if gain:
            xi = xi + gain * qprr.lie.log(qprr.lie.inverse(robot.last_pose()) @ poses[k])
        q = q + DT * (J.T @ np.linalg.solve(J @ J.T + damping, xi))
    return q


@pytest.mark.benchmark(group="calls")
@pytest.mark.parametrize("gain", [0.0, 5.0])
def test_numpy_plan(benchmark, calls, gain):
    robot, path, _ = calls
    q = benchmark(numpy_plan, robot, path, gain)
    # the same plan as resolved_rate's without limits (the QP is then the closed form)
    free = qprr.resolved_rate(robot, path, robot.home, qprr.Damped(rho=RHO), dt=DT, gain=gain)
    np.testing.assert_allclose(q, free.q[-1], atol=1e-10)


@pytest.mark.benchmark(group="calls")
@pytest.mark.parametrize(("integrator", "gain"), [("euler", 0.0), ("euler", 5.0),
                                                  ("rk4", 5.0)])
def test_resolved_rate(benchmark, calls, integrator, gain):
    robot, path, limits = calls
    traj = benchmark(qprr.resolved_rate, robot, path, robot.home, qprr.Damped(rho=RHO), dt=DT,
                     limits=limits, gain=gain, integrator=integrator)
    assert np.count_nonzero(traj.n_active) > 0  # the robot's own velocity limits bind here
    assert (traj.q >= limits.q_min).all() and (traj.q <= limits.q_max).all()
    assert (np.abs(traj.qdot) <= limits.qdot_max * (1 + 1e-9)).all()
    assert (traj.deviation <= 1e-6).all()
    if gain:  # the velocity limits hold the arm back; the closed loop then catches up
        open_loop = qprr.resolved_rate(robot, path, robot.home, qprr.Damped(rho=RHO), dt=DT,
                                       limits=limits)
        assert traj.position_error[-1] < 0.5 * open_loop.position_error[-1]


@pytest.mark.benchmark(group="calls")
def test_mink_closed_loop(benchmark, calls):
    mink = pytest.importorskip("mink")
    robot, path, _ = calls
    poses = path.sample(DT).poses

    def plan():
        configuration = mink.Configuration(robot.model)
        configuration.update(robot.home)
        task = mink.FrameTask("ee", "site", position_cost=1.0, orientation_cost=1.0)
        mink_limits = [mink.ConfigurationLimit(robot.model)]
        for k in range(len(poses) - 1):
            task.set_target(mink.SE3.from_matrix(poses[k + 1]))
            v = mink.solve_ik(configuration, [task], DT, "daqp", damping=RHO**2,
                              limits=mink_limits)
            configuration.integrate_inplace(v, DT)
        return np.asarray(configuration.q[:robot.n])

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # mink warns on configurations at a limit (round-off)
        q = benchmark(plan)
    dp, _ = qprr.lie.pose_error(robot.fk(q), poses[-1])
    assert dp < 2e-3  # mink follows the path (no velocity limit; it aims at each next pose)
