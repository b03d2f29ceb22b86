"""Resolved-rate planning, waypoint IK and joint splines on the shipped robots (issue 3).

Every claim the docs make about the method is checked here on a real model: the convergence
order of the integrators, log vs naive waypoint twists, open-loop drift and the closed-loop
gain, the UR5e wrist singularity (Moore–Penrose vs Damped), joint limits, partial results on
failure, body vs spatial frames, the cubic Hermite spline and input validation.
"""

from __future__ import annotations

import numpy as np
import pytest

import qprr
from qprr import lie
from qprr.lie import rotation_angles

# A Panda configuration whose end-effector rotation angle is ≈ 1.42 rad: far from the half-turn
# of the home pose, where rotation vectors wrap (so log vs naive shows the B(r) mismatch only).
PANDA_Q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])

# UR5e configurations on either side of the wrist singularity θ5 = 0 (joint index 4).
UR5E_QA = np.array([0.0, -1.3, 1.6, -1.8, -0.3, 0.4])


@pytest.fixture(scope="module")
def panda() -> qprr.Robot:
    return qprr.Robot.load("panda")


@pytest.fixture(scope="module")
def ur5e() -> qprr.Robot:
    return qprr.Robot.load("ur5e")


@pytest.fixture(scope="module")
def planar3r() -> qprr.Robot:
    return qprr.Robot.load("planar3r")


def rotating_line(robot: qprr.Robot, q0: np.ndarray = PANDA_Q0, duration: float = 1.0,
                  **kw: str) -> qprr.StraightLine:
    """From g(q0): 15 cm of translation and a 0.71 rad rotation (quintic timing)."""
    g0 = robot.fk(q0)
    g1 = g0.copy()
    g1[:3, 3] += [0.10, 0.08, -0.08]
    g1[:3, :3] = lie.rotation_exp(np.array([0.3, -0.4, 0.5])) @ g0[:3, :3]
    return qprr.StraightLine(g0, g1, duration, **kw)


def end_errors(traj: qprr.JointTrajectory) -> np.ndarray:
    """(position error in m, rotation error in rad) at the last sample."""
    return np.array([traj.position_error[-1], traj.rotation_error[-1]])


# -- convergence order ------------------------------------------------------------------------


def test_euler_first_order_rk4_fourth_order(panda: qprr.Robot) -> None:
    path = rotating_line(panda)
    err = {}
    for integrator in ("euler", "rk4", "rk45"):
        for dt in (0.04, 0.02, 0.01):
            traj = qprr.resolved_rate(panda, path, PANDA_Q0, qprr.MoorePenrose(), dt=dt,
                                      integrator=integrator)
            err[integrator, dt] = end_errors(traj)
    assert np.all(err["euler", 0.01] > 1e-4)  # Euler's error is visible at all
    for coarse, fine in ((0.04, 0.02), (0.02, 0.01)):
        euler_ratio = err["euler", coarse] / err["euler", fine]
        rk4_ratio = err["rk4", coarse] / err["rk4", fine]
        assert np.all((euler_ratio >= 1.7) & (euler_ratio <= 2.3)), euler_ratio
        assert np.all((rk4_ratio >= 10.0) & (rk4_ratio <= 22.0)), rk4_ratio
    for dt in (0.04, 0.02, 0.01):
        assert np.all(err["rk4", dt] * 1000.0 <= err["euler", dt])
        assert np.all(err["rk45", dt] <= err["rk4", dt])


def test_rk4_order_on_planar3r_circle(planar3r: qprr.Robot) -> None:
    """A tall 6×3 Jacobian (least-squares Moore–Penrose) on a planar circle it can follow."""
    g0 = planar3r.fk(planar3r.home)
    inward = -g0[:3, 3] / np.linalg.norm(g0[:3, 3])
    circle = qprr.Circle.from_start(g0, g0[:3, 3] + 0.1 * inward, 1.0, timing="cubic")
    err = {}
    for integrator in ("euler", "rk4"):
        for dt in (0.02, 0.01):
            traj = qprr.resolved_rate(planar3r, circle, planar3r.home, qprr.MoorePenrose(),
                                      dt=dt, integrator=integrator)
            assert traj.sigma_min.min() > 0.05
            err[integrator, dt] = traj.position_error[-1]
    assert 1.7 <= err["euler", 0.02] / err["euler", 0.01] <= 2.3
    assert 10.0 <= err["rk4", 0.02] / err["rk4", 0.01] <= 22.0
    assert err["rk4", 0.01] * 1000.0 <= err["euler", 0.01]


# -- log vs naive twists ----------------------------------------------------------------------


def test_log_twists_beat_naive_on_a_rotating_path(panda: qprr.Robot) -> None:
    path = rotating_line(panda)
    angles = rotation_angles(path.poses(np.linspace(0.0, 1.0, 51))[:, :3, :3])
    assert 1.0 < angles.min() and angles.max() < 2.0  # the rotation vector never wraps
    err = {}
    for twist in ("log", "naive"):
        for dt in (0.04, 0.01):
            traj = qprr.resolved_rate(panda, path, PANDA_Q0, qprr.MoorePenrose(), dt=dt,
                                      twist=twist)
            err[twist, dt] = end_errors(traj)
    for dt in (0.04, 0.01):
        assert np.all(err["naive", dt] > 5.0 * err["log", dt]), (err["naive", dt], err["log", dt])
    # "log" is first order in Δt; "naive" has an O(1) mismatch (ṙ ≠ ω: B(r) ≠ I) that does not
    # go away with a smaller step.
    assert err["log", 0.01][1] < 0.5 * err["log", 0.04][1]
    assert err["naive", 0.01][1] > 0.8 * err["naive", 0.04][1]
    assert err["naive", 0.01][1] > 0.1  # rad


# -- open-loop drift and the closed-loop gain -------------------------------------------------


def test_open_loop_drift_and_gain(panda: qprr.Robot) -> None:
    path = rotating_line(panda)
    open_loop = qprr.resolved_rate(panda, path, PANDA_Q0, qprr.MoorePenrose(), dt=0.02)
    e = open_loop.position_error
    n = len(e)
    first, last = e[: n // 3], e[-(n // 3):]
    assert last.mean() > 5.0 * first.mean()
    assert np.argmax(e) >= 2 * n // 3
    assert np.corrcoef(open_loop.t, e)[0, 1] > 0.8  # the error grows along the path
    closed = qprr.resolved_rate(panda, path, PANDA_Q0, qprr.MoorePenrose(), dt=0.02, gain=10.0)
    assert closed.position_error[-1] * 10.0 <= e[-1]
    assert closed.rotation_error[-1] * 10.0 <= open_loop.rotation_error[-1]


# -- UR5e wrist singularity -------------------------------------------------------------------


def wrist_line(ur5e: qprr.Robot, d4: float) -> tuple[qprr.StraightLine, np.ndarray]:
    """Straight line from g(q_a) to g(q_b), q_b = q_a + (0, 0, 0, d4, 0.6, 0): θ5 −0.3 → 0.3.

    With d4 = 0 the line is the screw of joint 5 alone, so the joint path q_a + s(q_b − q_a)
    realizes it exactly and goes through θ5 = 0. With d4 ≠ 0 the line passes close to the
    singular set without meeting it, and the exact solution flips the wrist.
    """
    qb = UR5E_QA + np.array([0.0, 0.0, 0.0, d4, 0.6, 0.0])
    return qprr.StraightLine(ur5e.fk(UR5E_QA), ur5e.fk(qb), 1.0), qb


def test_path_through_wrist_singularity(ur5e: qprr.Robot) -> None:
    path, qb = wrist_line(ur5e, 0.0)
    # the true joint-space path is q(t) = q_a + s(t)(q_b − q_a): it lies on the line ...
    for t in (0.2, 0.5, 0.8):
        q = UR5E_QA + float(path.timing.s(t)) * (qb - UR5E_QA)
        dp, dr = lie.pose_error(ur5e.fk(q), path.pose(t))
        assert dp < 1e-12 and dr < 1e-12
    # ... and is singular at θ5 = 0
    q_mid = 0.5 * (UR5E_QA + qb)
    assert np.linalg.svd(ur5e.jacobian(q_mid), compute_uv=False)[-1] < 1e-3

    with pytest.raises(qprr.SingularJacobianError) as info:
        qprr.resolved_rate(ur5e, path, UR5E_QA, qprr.MoorePenrose(), dt=0.01)
    err = info.value
    assert err.step is not None and 0 < err.step < 100
    partial = err.partial
    assert isinstance(partial, qprr.JointTrajectory)
    assert len(partial) == err.step + 1 > 1
    assert partial.t[-1] == pytest.approx(0.5)
    assert abs(partial.q[-1, 4]) < 1e-3  # it stopped at the wrist singularity
    assert partial.sigma_min[-1] < 1e-3 < partial.sigma_min[0]
    assert np.all(partial.position_error < 1e-9)  # exact up to the failure
    assert np.all(np.isfinite(partial.qdot[:-1])) and np.all(np.isnan(partial.qdot[-1]))

    rho = 0.05
    damped = qprr.resolved_rate(ur5e, path, UR5E_QA, qprr.Damped(rho=rho), dt=0.01)
    assert len(damped) == 101
    assert damped.sigma_min.min() < 1e-2
    assert np.abs(damped.qdot).max() < 2.0
    assert damped.position_error.max() < 1e-3


def test_near_wrist_singularity_mp_blows_up_damped_bounded(ur5e: qprr.Robot) -> None:
    path, qb = wrist_line(ur5e, 0.05)
    # The exact Moore–Penrose solution (adaptive RK45 on the path's own twist): it tracks the
    # line, but its rates blow up (~1/distance to the singular set) as the wrist flips.
    exact = qprr.resolved_rate(ur5e, path, UR5E_QA, qprr.MoorePenrose(), dt=0.01,
                               integrator="rk45", twist="exact", cross_check="off",
                               rtol=1e-10, atol=1e-12)
    assert exact.position_error.max() < 1e-8
    assert exact.sigma_min.min() < 5e-3
    assert 0.35 < exact.t[np.argmin(exact.sigma_min)] < 0.65
    mp_peak = np.abs(exact.qdot).max()
    assert abs(abs(exact.q[-1, 5] - qb[5]) - np.pi) < 0.05  # θ6 turned by half a turn
    assert mp_peak > 100.0

    rho = 0.05
    damped = qprr.resolved_rate(ur5e, path, UR5E_QA, qprr.Damped(rho=rho), dt=0.01)
    assert damped.sigma_min.min() < 1e-3
    assert 0.35 < damped.t[np.argmin(damped.sigma_min)] < 0.65
    xi = path.sample(0.01).twists("log", "body")
    xi_k = xi[np.minimum(np.arange(len(damped)), len(xi) - 1)]  # twist of each solve
    rates = np.linalg.norm(damped.qdot, axis=1)
    bound = np.linalg.norm(xi_k, axis=1) / (2.0 * rho)
    assert np.all(rates <= bound * (1.0 + 1e-9))  # ‖θ̇_k‖ ≤ ‖ξ_k‖/(2ρ)
    damped_peak = np.abs(damped.qdot).max()
    assert damped_peak < 2.0
    assert mp_peak > 50.0 * damped_peak
    # the price: task error near the singularity, far above the exact solution's and far above
    # Damped's own error before the singular region
    assert damped.position_error.max() > 1e-3
    assert damped.position_error.max() > 1e4 * exact.position_error.max()
    before = damped.t < 0.2
    assert damped.position_error.max() > 20.0 * damped.position_error[before].max()


# -- waypoint IK ------------------------------------------------------------------------------


def test_waypoint_ik_agrees_with_resolved_rate(panda: qprr.Robot, ur5e: qprr.Robot) -> None:
    # non-redundant UR5e on a well-conditioned path: the IK branch is locally unique
    q0 = np.array([0.3, -1.3, 1.6, -1.8, -1.2, 0.4])
    line = rotating_line(ur5e, q0)
    ik_traj = qprr.waypoint_ik(ur5e, line, q0, qprr.MoorePenrose(), dt=0.02)
    rr = qprr.resolved_rate(ur5e, line, q0, qprr.MoorePenrose(), dt=0.02, integrator="rk4",
                            twist="log")
    assert rr.sigma_min.min() > 0.1
    assert np.all(ik_traj.position_error < 1e-9) and np.all(ik_traj.rotation_error < 1e-9)
    assert np.abs(ik_traj.q - rr.q).max() < 1e-6
    assert np.abs(ik_traj.qdot - rr.qdot).max() < 1e-6

    # redundant Panda: both reach every waypoint; they differ only by a self-motion (the
    # min-norm flow is not integrable), which is first order in Δt and in the null space of J
    line = rotating_line(panda)
    diff = {}
    for dt in (0.02, 0.01):
        ik_traj = qprr.waypoint_ik(panda, line, PANDA_Q0, qprr.MoorePenrose(), dt=dt)
        rr = qprr.resolved_rate(panda, line, PANDA_Q0, qprr.MoorePenrose(), dt=dt,
                                integrator="rk4", twist="log")
        assert np.all(ik_traj.position_error < 1e-9) and np.all(ik_traj.rotation_error < 1e-9)
        assert rr.position_error.max() < 1e-8
        d = ik_traj.q - rr.q
        diff[dt] = np.abs(d).max()
        k = int(np.argmax(np.linalg.norm(d, axis=1)))
        J = panda.jacobian(rr.q[k])
        assert np.linalg.norm(J @ d[k]) < 0.01 * np.linalg.norm(J, 2) * np.linalg.norm(d[k])
    assert diff[0.01] < 1e-3
    assert 1.7 <= diff[0.02] / diff[0.01] <= 2.3


def test_ik_reachable_and_unreachable(panda: qprr.Robot) -> None:
    g0 = panda.fk(PANDA_Q0)
    target = g0.copy()
    target[:3, 3] += [0.05, -0.05, 0.05]
    target[:3, :3] = lie.rotation_exp(np.array([0.0, 0.2, 0.1])) @ g0[:3, :3]
    q = qprr.ik(panda, target, PANDA_Q0, tol=1e-10)
    err = lie.body_error(panda.fk(q), target)
    assert np.linalg.norm(err[:3]) < 1e-10 and np.linalg.norm(err[3:]) < 1e-10

    far = g0.copy()
    far[:3, 3] += [5.0, 0.0, 0.0]
    with pytest.raises(qprr.IKError) as info:
        qprr.ik(panda, far, PANDA_Q0, max_iter=50)
    e = info.value
    assert isinstance(e, qprr.QprrError)
    assert e.error.shape == (6,) and np.linalg.norm(e.error[:3]) > 1.0
    assert e.q.shape == (7,) and np.all(np.isfinite(e.q))


# -- joint limits -----------------------------------------------------------------------------


def wrist_pitch_line(panda: qprr.Robot) -> qprr.StraightLine:
    """From home: 10 cm along x and a −1.7 rad pitch about y, which drives joint 6 past 3.75."""
    g0 = panda.fk(panda.home)
    g1 = g0.copy()
    g1[:3, 3] += [0.1, 0.0, 0.0]
    g1[:3, :3] = lie.rotation_exp(np.array([0.0, -1.7, 0.0])) @ g0[:3, :3]
    return qprr.StraightLine(g0, g1, 2.0)


def test_limits_hold_at_every_sample(panda: qprr.Robot) -> None:
    path = wrist_pitch_line(panda)
    variant = qprr.Damped(rho=0.01)
    free = qprr.resolved_rate(panda, path, panda.home, variant, dt=0.02)
    assert free.q[:, 5].max() > panda.q_max[5] + 0.1  # joint 6 would go past its limit
    limits = qprr.JointLimits.from_robot(panda)
    assert limits.qdot_max is not None
    for integrator in ("euler", "rk4", "rk45"):
        traj = qprr.resolved_rate(panda, path, panda.home, variant, dt=0.02, limits=limits,
                                  integrator=integrator)
        assert len(traj) == len(free)
        assert np.all(traj.q >= panda.q_min) and np.all(traj.q <= panda.q_max), integrator
        assert traj.q[:, 5].max() > panda.q_max[5] - 0.05  # it went up to the limit
        assert np.all(np.abs(traj.qdot) <= limits.qdot_max * (1.0 + 1e-9))
        assert traj.n_active.max() >= 1


# -- failures keep partial results ------------------------------------------------------------


def test_infeasible_limits_keep_partial(panda: qprr.Robot) -> None:
    path = wrist_pitch_line(panda)
    limits = qprr.JointLimits.from_robot(panda)
    with pytest.raises(qprr.QprrError) as info:
        qprr.resolved_rate(panda, path, panda.home, qprr.MoorePenrose(), dt=0.02, limits=limits)
    err = info.value
    assert isinstance(err, qprr.InfeasibleError)
    assert err.step is not None and err.step > 0
    partial = err.partial
    assert isinstance(partial, qprr.JointTrajectory)
    assert len(partial) == err.step + 1 > 1
    np.testing.assert_allclose(partial.t, np.arange(len(partial)) * 0.02, atol=1e-12)
    assert np.all(partial.q >= panda.q_min) and np.all(partial.q <= panda.q_max)
    assert np.all(np.isfinite(partial.qdot[:-1]))


# -- frames -----------------------------------------------------------------------------------


@pytest.mark.parametrize("twist", ["log", "exact"])
def test_body_and_spatial_frames_agree(panda: qprr.Robot, twist: str) -> None:
    path = rotating_line(panda)
    body = qprr.resolved_rate(panda, path, PANDA_Q0, qprr.MoorePenrose(), dt=0.01,
                              integrator="rk4", twist=twist, frame="body")
    spatial = qprr.resolved_rate(panda, path, PANDA_Q0, qprr.MoorePenrose(), dt=0.01,
                                 integrator="rk4", twist=twist, frame="spatial")
    assert np.abs(body.q - spatial.q).max() < 1e-8
    assert np.abs(body.qdot - spatial.qdot).max() < 1e-8


# -- spline -----------------------------------------------------------------------------------


def test_spline_interpolates_samples(panda: qprr.Robot) -> None:
    traj = qprr.resolved_rate(panda, rotating_line(panda), PANDA_Q0, qprr.MoorePenrose(),
                              dt=0.05, integrator="rk4")
    assert np.all(np.isfinite(traj.qdot))
    spline = traj.spline()
    assert spline.n == panda.n
    assert spline.t_start == traj.t[0] and spline.t_end == traj.t[-1]
    np.testing.assert_allclose(spline.q(traj.t), traj.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(spline.qdot(traj.t), traj.qdot, rtol=0, atol=1e-12)
    q_s, qd_s = spline(traj.t[3])
    np.testing.assert_allclose(q_s, traj.q[3], atol=1e-12)
    np.testing.assert_allclose(qd_s, traj.qdot[3], atol=1e-12)
    # the derivative of θ*(t) itself (central differences across the knots) is θ̇_k
    h = 1e-6
    inner = traj.t[1:-1]
    fd = (spline.q(inner + h) - spline.q(inner - h)) / (2.0 * h)
    np.testing.assert_allclose(fd, traj.qdot[1:-1], rtol=0, atol=1e-5)
    # between the samples it is a C¹ cubic that stays close to the planned motion
    mid = 0.5 * (traj.t[:-1] + traj.t[1:])
    poses = np.array([panda.fk(q) for q in spline.q(mid)])
    pos = np.linalg.norm(poses[:, :3, 3] - rotating_line(panda).poses(mid)[:, :3, 3], axis=1)
    assert pos.max() < 1e-4
    assert spline.qddot(mid).shape == (mid.size, panda.n)


# -- input errors -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "argument"),
    [
        ({"integrator": "rk2"}, "integrator"),
        ({"twist": "matrix"}, "twist"),
        ({"frame": "world"}, "frame"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.01}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"gain": -1.0}, "gain"),
        ({"gain": float("inf")}, "gain"),
    ],
)
def test_bad_arguments(panda: qprr.Robot, kwargs: dict, argument: str) -> None:
    args = {"dt": 0.05, **kwargs}
    with pytest.raises(qprr.InputError) as info:
        qprr.resolved_rate(panda, rotating_line(panda), PANDA_Q0, qprr.MoorePenrose(), **args)
    assert info.value.argument == argument
    assert isinstance(info.value, ValueError)


def test_exact_twist_needs_a_path(panda: qprr.Robot) -> None:
    path = rotating_line(panda)
    waypoints = path.sample(0.05)
    with pytest.raises(qprr.InputError) as info:
        qprr.resolved_rate(panda, waypoints, PANDA_Q0, qprr.MoorePenrose(), twist="exact")
    assert info.value.argument == "twist"
    with pytest.raises(qprr.InputError) as info:
        qprr.resolved_rate(panda, path, PANDA_Q0, qprr.MoorePenrose())  # a path needs dt
    assert info.value.argument == "dt"
    with pytest.raises(qprr.InputError):
        qprr.resolved_rate(panda, "not a path", PANDA_Q0, qprr.MoorePenrose(), dt=0.05)
    # waypoints run on their own times
    traj = qprr.resolved_rate(panda, waypoints, PANDA_Q0, qprr.MoorePenrose())
    np.testing.assert_allclose(traj.t, waypoints.t)


def test_q0_none_starts_from_the_ik_of_the_path_start() -> None:
    """θ(t₀) = IK(g*(t₀)) from robot.home (the notes' initial condition), for paths and
    waypoints; waypoint_ik(q0=None) seeds its first IK from home."""
    import warnings

    r = qprr.Robot.load("panda")
    g0 = r.fk(r.home) @ qprr.lie.exp(np.array([0.03, -0.02, 0.02, 0.1, 0.0, -0.1]))
    path = qprr.StraightLine(g0, g0 @ qprr.lie.exp(np.array([0.05, 0, 0, 0, 0, 0.2])),
                             duration=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", qprr.QprrWarning)  # the start is on the path: no warning
        traj = qprr.resolved_rate(r, path, None, qprr.Damped(rho=0.01), dt=0.02,
                                  integrator="rk4", gain=5.0)
        wp = qprr.resolved_rate(r, path.sample(0.02), None, qprr.Damped(rho=0.01))
    for t in (traj, wp):
        err = qprr.lie.pose_error(r.fk(t.q[0]), g0)
        assert err[0] < 1e-9 and err[1] < 1e-9
    assert traj.position_error.max() < 1e-4
    ik_traj = qprr.waypoint_ik(r, path.sample(0.1), None)
    assert qprr.lie.pose_error(r.fk(ik_traj.q[0]), g0)[0] < 1e-9


def test_q0_off_the_path_start_warns_or_is_refused() -> None:
    r = qprr.Robot.load("panda")
    g0 = r.fk(r.home)
    path = qprr.StraightLine(g0, g0 @ qprr.lie.exp(np.array([0.05, 0, 0, 0, 0, 0.2])),
                             duration=1.0)
    off = r.home + 0.2
    with pytest.warns(qprr.QprrWarning, match="mm"):
        qprr.resolved_rate(r, path, off, qprr.Damped(rho=0.01), dt=0.05)
    with pytest.raises(qprr.QprrError, match="q0"):
        qprr.resolved_rate(r, path, off, qprr.Damped(rho=0.01), dt=0.05, strict=True)


# -- checks deferred over a block of evaluations ---------------------------------------------


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_a_wrong_answer_mid_block_is_caught_and_the_run_taken_up_again(
        panda: qprr.Robot, integrator: str) -> None:
    """The checks of a run are made a block at a time (qprr.deferred): a QP answer that is
    wrong by 1e-3 rad/s at evaluation 37 (real DAQP answers, one shifted) is caught by its
    check at the end of the block, the run is taken up again from that step with its
    evaluations checked at once, and the result is the clean run's; with the cross-check off
    the wrong answer is kept (so the check, not luck, made the difference)."""
    from kernel_helpers import Perturbing

    path = rotating_line(panda, duration=1.0)
    kw = dict(dt=0.01, integrator=integrator, gain=5.0)
    clean = qprr.resolved_rate(panda, path, PANDA_Q0, qprr.Damped(rho=0.05), **kw)
    mended = qprr.resolved_rate(panda, path, PANDA_Q0, qprr.Damped(rho=0.05),
                                solver=Perturbing(bad=37), **kw)
    np.testing.assert_allclose(mended.q, clean.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mended.qdot, clean.qdot, rtol=0, atol=1e-12)
    assert np.all(mended.deviation <= 1e-9)
    kept = qprr.resolved_rate(panda, path, PANDA_Q0, qprr.Damped(rho=0.05),
                              solver=Perturbing(bad=37), cross_check="off", **kw)
    assert np.abs(kept.q[-1] - clean.q[-1]).max() > 1e-6
