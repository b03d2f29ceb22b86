"""What resolved_rate computes once around the step kernel (issue 11): the path sampled in
batches, RK4's stage poses, the closed-loop error twist, the result's kinematics kept from the
integration, and each step's row solved as the twin of its sample's node-rate row. Each is
checked against the quantity computed independently, one at a time."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import logm

import qprr
from qprr import lie
from qprr.demo import demo_path
from qprr.paths import FunctionPath
from qprr.reference import _error_twist, motion_reference, stage_times


@pytest.fixture(scope="module")
def panda() -> qprr.Robot:
    return qprr.Robot.load("panda")


def _vee(m: np.ndarray) -> np.ndarray:
    """(v, ω) of a 4×4 twist matrix [ξ]."""
    return np.array([m[0, 3], m[1, 3], m[2, 3], m[2, 1], m[0, 2], m[1, 0]])


@pytest.mark.parametrize("frame", ["body", "spatial"])
def test_error_twist_is_the_log_of_the_relative_pose(frame: str) -> None:
    rng = np.random.default_rng(7)
    for scale in (1e-6, 1e-2, 1.0):
        g = lie.exp(rng.normal(size=6))
        g_des = g @ lie.exp(scale * rng.normal(size=6))
        rel = lie.inverse(g) @ g_des if frame == "body" else g_des @ lie.inverse(g)
        e = _error_twist(g, g_des, frame)
        np.testing.assert_allclose(e, lie.log(rel), rtol=0, atol=1e-14)
        np.testing.assert_allclose(e, _vee(np.real(logm(rel))), atol=1e-9 * max(1, scale))


def test_reference_samples_and_stage_poses_are_the_paths_own(panda: qprr.Robot) -> None:
    path = demo_path(panda, duration_scale=0.05)
    ref = motion_reference(path, 0.01, "log", "body", (0.5, 1.0))
    for k in (0, 7, len(ref.t) - 1):
        np.testing.assert_array_equal(ref.poses[k], path.pose(ref.t[k]))
        np.testing.assert_array_equal(ref.node_twists[k], path.body_twist(ref.t[k]))
    times = stage_times(ref.t, (0.5, 1.0))
    assert len(ref.stage_poses) == len(set(times.tolist()))
    h = ref.t[4] - ref.t[3]
    for t in (ref.t[3] + h / 2, ref.t[3] + h):  # the times RK4's stages compute
        np.testing.assert_array_equal(ref.pose_at(t, 3), path.pose(t))
    np.testing.assert_array_equal(ref.pose_at(0.0123, 1), path.pose(0.0123))  # not a stage


@pytest.mark.parametrize(("integrator", "twist"), [("rk4", "log"), ("rk4", "exact"),
                                                    ("euler", "exact")])
def test_batched_path_plans_as_the_one_at_a_time_path(panda: qprr.Robot, integrator: str,
                                                      twist: str) -> None:
    """The same motion as a FunctionPath (sampled one time at a time, no batch) plans the same
    trajectory, closed loop, with RK4's stage poses and the exact twists looked up."""
    path = demo_path(panda, duration_scale=0.03)
    plain = FunctionPath(path.pose, path.duration, path.body_twist)
    limits = qprr.JointLimits.from_robot(panda)
    kw = dict(dt=0.005, limits=limits, gain=5.0, integrator=integrator, twist=twist)
    a = qprr.resolved_rate(panda, path, panda.home, qprr.Damped(rho=0.05), **kw)
    b = qprr.resolved_rate(panda, plain, panda.home, qprr.Damped(rho=0.05), **kw)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.qdot, b.qdot, rtol=0, atol=1e-11)
    np.testing.assert_array_equal(a.pose_desired, b.pose_desired)


def _check_kinematics(robot: qprr.Robot, traj: qprr.JointTrajectory, frame: str) -> None:
    """Poses, errors and σ of the result against FK and the SVD of each sample's Jacobian."""
    for k in range(len(traj)):
        g, J = robot.fk_jacobian(traj.q[k], frame)
        np.testing.assert_allclose(traj.pose[k], g, atol=1e-14)
        s = np.linalg.svd(J, compute_uv=False)
        assert traj.sigma_min[k] == pytest.approx(s[-1], rel=1e-12, abs=1e-15)
        assert traj.manipulability[k] == pytest.approx(np.prod(s), rel=1e-12, abs=1e-15)
        dp, _ = lie.pose_error(g, traj.pose_desired[k])
        assert traj.position_error[k] == pytest.approx(dp, rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("frame", ["body", "spatial"])
def test_kept_kinematics_are_those_of_each_sample(panda: qprr.Robot, frame: str) -> None:
    path = demo_path(panda, duration_scale=0.02)
    traj = qprr.resolved_rate(panda, path, panda.home, qprr.Damped(rho=0.05), dt=0.004,
                              frame=frame, gain=5.0, integrator="rk4")
    _check_kinematics(panda, traj, frame)


def test_kept_kinematics_of_a_partial_result() -> None:
    """A run that fails (singular J for Moore–Penrose at the UR5e wrist): the partial result's
    samples, up to the failing one, have their own FK and Jacobian."""
    ur5e = qprr.Robot.load("ur5e")
    qa = np.array([0.0, -1.3, 1.6, -1.8, -0.3, 0.4])
    qb = qa.copy()
    qb[4] = 0.3
    path = qprr.StraightLine(ur5e.fk(qa), ur5e.fk(qb), 1.0, timing="linear")
    with pytest.raises(qprr.SingularJacobianError) as info:
        qprr.resolved_rate(ur5e, path, qa, qprr.MoorePenrose(), dt=0.01)
    partial = info.value.partial
    assert 1 < len(partial) < 101
    _check_kinematics(ur5e, partial, "body")


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_the_step_row_is_solved_as_the_twin_of_the_node_row(panda: qprr.Robot,
                                                            integrator: str) -> None:
    """Each sample's step rate is solved as the twin of its node rate (the same J, box and P):
    DAQP keeps its factorization for every step, and the plan is that of a backend that is
    given no such hint (solve_same_matrices = solve_trusted), bounds active or not."""
    from qprr.backends import DaqpBackend

    class Plain(DaqpBackend):
        def solve_same_matrices(self, P, q, A, b, lb, ub):  # type: ignore[override]
            return self.solve_trusted(P, q, A, b, lb, ub)

    path = demo_path(panda, duration_scale=0.03)
    limits = qprr.JointLimits(panda.q_min, panda.q_max, 0.4)  # (bounds active on this path)
    kw = dict(dt=0.005, limits=limits, gain=5.0, integrator=integrator)
    daqp, plain = DaqpBackend(), Plain()
    a = qprr.resolved_rate(panda, path, panda.home, qprr.Damped(rho=0.05), solver=daqp, **kw)
    b = qprr.resolved_rate(panda, path, panda.home, qprr.Damped(rho=0.05), solver=plain, **kw)
    assert daqp.factorizations_kept == len(a) - 1 and plain.factorizations_kept == 0
    assert a.n_active.max() >= 1
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.qdot, b.qdot, rtol=0, atol=1e-11)
