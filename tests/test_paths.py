"""Task-space paths and joint-space motions: poses, exact twists, joins, sampling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import pose, rot
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from qprr import lie
from qprr.errors import InputError, NotRigidTransformError
from qprr.paths import (
    Circle,
    FunctionPath,
    JointLine,
    JointSplineMotion,
    Path,
    PiecewisePath,
    StraightLine,
)
from qprr.trajectory import JointReference, JointTrajectory
from qprr.waypoints import Waypoints

H = 1e-6  # finite-difference step of the reference checks




def fd_body(path: Path, t: float, h: float = H) -> np.ndarray:
    """Reference ξ^b ≈ log(g(t−h)⁻¹ g(t+h)) / 2h."""
    return lie.log(lie.inverse(path.pose(t - h)) @ path.pose(t + h)) / (2 * h)


def fd_spatial(path: Path, t: float, h: float = H) -> np.ndarray:
    """Reference ξ^s ≈ log(g(t+h) g(t−h)⁻¹) / 2h."""
    return lie.log(path.pose(t + h) @ lie.inverse(path.pose(t - h))) / (2 * h)


G0 = pose(rot((0.3, -0.5, 0.8), 1.1), (0.4, 0.1, 0.6))
G1 = pose(rot((1.0, 1.0, 1.0), 0.5 * math.pi) @ G0[:3, :3], (0.1, 0.5, 0.3))


def expm_se3(xi: np.ndarray) -> np.ndarray:
    """e^{[ξ]} = [[R, V v], [0, 1]] with series-safe coefficients (independent of lie.exp).

    R = I + A[ω] + B[ω]², V = I + B[ω] + C[ω]², A = sin θ/θ, B = (1 − cos θ)/θ²,
    C = (θ − sin θ)/θ³ (Lynch & Park eqs. 3.51 and 3.88), Taylor series for θ < 1e-2.
    """
    w, v = xi[3:], xi[:3]
    th2 = float(w @ w)
    th = math.sqrt(th2)
    if th < 1e-2:
        A = 1 - th2 / 6 + th2**2 / 120 - th2**3 / 5040
        B = 0.5 - th2 / 24 + th2**2 / 720 - th2**3 / 40320
        C = 1 / 6 - th2 / 120 + th2**2 / 5040 - th2**3 / 362880
    else:
        A, B, C = math.sin(th) / th, (1 - math.cos(th)) / th2, (th - math.sin(th)) / th**3
    W = lie.skew(w)
    W2 = W @ W
    g = np.eye(4)
    g[:3, :3] = np.eye(3) + A * W + B * W2
    g[:3, 3] = (np.eye(3) + B * W + C * W2) @ v
    return g


def _compound(t: float) -> np.ndarray:
    """g(t) = e^{t[ξ1]} e^{sin t [ξ2]}, a non-screw motion with a known twist."""
    return expm_se3(t * XI1) @ expm_se3(math.sin(t) * XI2)


def _compound_twist(t: float) -> np.ndarray:
    """g⁻¹ġ = Ad_{B⁻¹} ξ1 + cos t·ξ2 with B = e^{sin t [ξ2]}."""
    B = expm_se3(math.sin(t) * XI2)
    return lie.adjoint(lie.inverse(B)) @ XI1 + math.cos(t) * XI2


XI1 = np.array([0.2, -0.1, 0.3, 0.4, -0.2, 0.7])
XI2 = np.array([-0.3, 0.2, 0.1, 0.5, 0.6, -0.4])


def _demo_path() -> PiecewisePath:
    line = StraightLine(G0, G1, 2.0, timing="quintic", interpolation="decoupled")
    end = line.pose(line.duration)
    center = end[:3, 3] + np.array([0.1, -0.05, 0.0])
    circle = Circle.from_start(end, center, 3.0, normal=(0.0, 0.0, 1.0),
                               orientation="following", timing="cubic")
    return PiecewisePath([line, circle])


PATHS = {
    "line-screw-quintic": lambda: StraightLine(G0, G1, 1.5),
    "line-decoupled-cubic": lambda: StraightLine(G0, G1, 2.5, timing="cubic",
                                                 interpolation="decoupled"),
    "line-translation-linear": lambda: StraightLine(G0, pose(G0[:3, :3], (1.0, 0.0, 0.0)), 1.0,
                                                    timing="linear"),
    "circle-fixed": lambda: Circle((0.3, -0.2, 0.5), 0.15, 2.0, normal=(0.2, 0.3, 1.0),
                                   rotation=rot((1, 2, 3), 0.7), start_angle=0.4),
    "circle-following": lambda: Circle((0.3, -0.2, 0.5), 0.15, 2.0, normal=(1.0, -0.5, 0.3),
                                       rotation=rot((1, 0, 1), 2.0), orientation="following",
                                       timing="quintic", turns=1.5),
    "function-analytic": lambda: FunctionPath(_compound, 2.0, _compound_twist),
    "function-numeric": lambda: FunctionPath(_compound, 2.0),
    "piecewise-demo": _demo_path,
}


def _interior_times(path: Path, n: int = 9) -> np.ndarray:
    ts = np.linspace(0.0, path.duration, n + 2)[1:-1]
    if isinstance(path, PiecewisePath):  # keep the reference stencil inside one segment
        for tj in path.join_times:
            ts = ts[np.abs(ts - tj) > 10 * H]
    return ts


@pytest.mark.parametrize("name", list(PATHS))
def test_body_twist_matches_log_difference(name: str) -> None:
    path = PATHS[name]()
    for t in _interior_times(path):
        np.testing.assert_allclose(path.body_twist(t), fd_body(path, t), atol=1e-6,
                                   err_msg=f"{name} at t = {t}")


@pytest.mark.parametrize("name", list(PATHS))
def test_spatial_twist_is_adjoint_of_body(name: str) -> None:
    path = PATHS[name]()
    for t in _interior_times(path):
        xs = path.spatial_twist(t)
        np.testing.assert_allclose(xs, lie.adjoint(path.pose(t)) @ path.body_twist(t),
                                   atol=1e-12)
        np.testing.assert_allclose(xs, fd_spatial(path, t), atol=1e-6)
        np.testing.assert_allclose(path.twist(t, "spatial"), xs, atol=0)


@pytest.mark.parametrize("name", list(PATHS))
def test_poses_are_rigid_and_sampling(name: str) -> None:
    path = PATHS[name]()
    W = path.sample(0.07)
    assert isinstance(W, Waypoints)
    assert W.t[0] == 0.0 and W.t[-1] == path.duration
    np.testing.assert_allclose(np.diff(W.t)[:-1], 0.07, rtol=1e-12)
    for k in (0, W.n // 2, W.n - 1):
        lie.check_pose(W.poses[k], tol=1e-12)
        np.testing.assert_array_equal(W.poses[k], path.pose(W.t[k]))
    ts = np.array([0.0, 0.3 * path.duration, path.duration])
    np.testing.assert_array_equal(path.poses(ts), np.stack([path.pose(t) for t in ts]))
    np.testing.assert_array_equal(path.twists(ts), np.stack([path.body_twist(t) for t in ts]))
    W2 = Waypoints.from_path(path, 0.07)
    np.testing.assert_array_equal(W2.poses, W.poses)
    np.testing.assert_array_equal(W2.t, W.t)


def test_sample_rejects_bad_dt() -> None:
    line = PATHS["line-screw-quintic"]()
    for dt in (0.0, -0.1, math.nan):
        with pytest.raises(InputError) as e:
            line.sample(dt)
        assert e.value.argument == "dt"


def test_times_are_clamped() -> None:
    line = PATHS["line-screw-quintic"]()
    np.testing.assert_array_equal(line.pose(-1.0), line.pose(0.0))
    np.testing.assert_array_equal(line.pose(99.0), line.pose(line.duration))
    with pytest.raises(InputError):
        line.pose(math.nan)


# ---------------------------------------------------------------------- StraightLine
@pytest.mark.parametrize("interp", ["screw", "decoupled"])
@pytest.mark.parametrize("timing", ["linear", "cubic", "quintic"])
def test_line_hits_endpoints(interp: str, timing: str) -> None:
    line = StraightLine(G0, G1, 1.7, timing=timing, interpolation=interp)
    np.testing.assert_allclose(line.pose(0.0), G0, atol=1e-15)
    np.testing.assert_allclose(line.pose(1.7), G1, atol=1e-12)


def test_screw_and_decoupled_differ_in_the_middle_only() -> None:
    screw = StraightLine(G0, G1, 1.0, interpolation="screw")
    dec = StraightLine(G0, G1, 1.0, interpolation="decoupled")
    mid_s, mid_d = screw.pose(0.5), dec.pose(0.5)
    # same rotation R0 e^{s[r]} (the rotation part of e^{s[ξ]}), different origin paths
    np.testing.assert_allclose(mid_s[:3, :3], mid_d[:3, :3], atol=1e-12)
    assert np.linalg.norm(mid_s[:3, 3] - mid_d[:3, 3]) > 1e-2
    # decoupled origin is on the segment p0 → p1; the screw's is not
    s = dec.timing.s(0.5)
    np.testing.assert_allclose(mid_d[:3, 3], G0[:3, 3] + s * (G1[:3, 3] - G0[:3, 3]), atol=1e-15)
    for t in (0.0, 1.0):
        np.testing.assert_allclose(screw.pose(t), dec.pose(t), atol=1e-12)


def test_translation_only_screw_equals_decoupled() -> None:
    g1 = pose(G0[:3, :3], (1.0, -2.0, 0.5))
    a, b = StraightLine(G0, g1, 1.0), StraightLine(G0, g1, 1.0, interpolation="decoupled")
    for t in np.linspace(0, 1, 7):
        np.testing.assert_allclose(a.pose(t), b.pose(t), atol=1e-14)
        np.testing.assert_allclose(a.body_twist(t), b.body_twist(t), atol=1e-14)


def test_screw_body_twist_is_constant_direction() -> None:
    line = StraightLine(G0, G1, 2.0)
    xi = lie.log(lie.inverse(G0) @ G1)
    for t in (0.3, 1.0, 1.7):
        np.testing.assert_allclose(line.body_twist(t), line.timing.sdot(t) * xi, atol=1e-15)


def test_line_rejects_half_turn() -> None:
    flip = pose(np.diag([1.0, -1.0, -1.0]), (0.1, 0.0, 0.0))  # exactly π about x
    with pytest.raises(InputError, match="intermediate") as e:
        StraightLine(np.eye(4), flip, 1.0)
    assert e.value.argument == "g1"
    near = pose(rot((0, 1, 1), math.pi - 1e-7), (0.0, 0.0, 0.0))
    with pytest.raises(InputError):
        StraightLine(np.eye(4), near, 1.0, interpolation="decoupled")
    ok = pose(rot((0, 1, 1), math.pi - 1e-4), (0.0, 0.0, 0.0))
    line = StraightLine(np.eye(4), ok, 1.0)
    np.testing.assert_allclose(line.pose(1.0), ok, atol=1e-12)


def test_line_validation() -> None:
    bad = G0.copy()
    bad[:3, :3] *= 1.01
    with pytest.raises(NotRigidTransformError) as e:
        StraightLine(bad, G1, 1.0)
    assert e.value.argument == "g0"
    with pytest.raises(NotRigidTransformError) as e:
        StraightLine(G0, bad, 1.0)
    assert e.value.argument == "g1"
    with pytest.raises(InputError, match="screw"):
        StraightLine(G0, G1, 1.0, interpolation="cartesian")
    with pytest.raises(InputError) as e:
        StraightLine(G0, G1, 0.0)
    assert e.value.argument == "duration"
    with pytest.raises(InputError, match="quintic"):
        StraightLine(G0, G1, 1.0, timing="fast")


def test_reference_exponential_matches_lie_exp() -> None:
    for xi in (XI1, XI2, 3.0 * XI1, np.array([1.0, 2.0, 3.0, 0.0, 0.0, 2e-2])):
        np.testing.assert_allclose(expm_se3(xi), lie.exp(xi), atol=1e-14)


def test_screw_line_with_tiny_rotation_hits_g1() -> None:
    g1 = pose(rot((0, 0, 1), 5e-6), (1.0, 0.0, 0.0))
    line = StraightLine(np.eye(4), g1, 1.0)
    np.testing.assert_allclose(line.pose(1.0), g1, atol=1e-12)


# ---------------------------------------------------------------------- Circle
@pytest.mark.parametrize("orientation", ["fixed", "following"])
def test_circle_stays_on_circle(orientation: str) -> None:
    c = np.array([0.3, -0.2, 0.5])
    n = np.array([0.2, -0.4, 1.0]) / np.linalg.norm([0.2, -0.4, 1.0])
    circ = Circle(c, 0.25, 2.0, normal=n, orientation=orientation, turns=1.25,
                  rotation=rot((1, 0, 0), 0.3))
    for t in np.linspace(0.0, 2.0, 41):
        d = circ.pose(t)[:3, 3] - c
        assert np.linalg.norm(d) == pytest.approx(0.25, abs=1e-14)
        assert abs(d @ n) < 1e-14
        # constant speed with linear timing: |ṗ| = 2π r turns / T
        v = circ.spatial_twist(t)
        pdot = v[:3] + np.cross(v[3:], circ.pose(t)[:3, 3])
        assert np.linalg.norm(pdot) == pytest.approx(2 * math.pi * 0.25 * 1.25 / 2.0, rel=1e-12)


def test_circle_default_basis_and_direction() -> None:
    circ = Circle((1.0, 2.0, 3.0), 0.5, 4.0, timing="linear")
    np.testing.assert_allclose(circ.pose(0.0)[:3, 3], (1.5, 2.0, 3.0), atol=1e-15)
    np.testing.assert_allclose(circ.pose(1.0)[:3, 3], (1.0, 2.5, 3.0), atol=1e-15)  # ccw
    np.testing.assert_allclose(circ.pose(4.0)[:3, 3], (1.5, 2.0, 3.0), atol=1e-14)
    cw = Circle((0, 0, 0), 1.0, 4.0, turns=-1.0)
    np.testing.assert_allclose(cw.pose(1.0)[:3, 3], (0.0, -1.0, 0.0), atol=1e-15)


def test_circle_fixed_keeps_orientation() -> None:
    R0 = rot((1, 2, 3), 0.7)
    circ = Circle((0, 0, 0), 0.2, 1.0, rotation=R0, timing="quintic")
    for t in np.linspace(0, 1, 11):
        np.testing.assert_array_equal(circ.pose(t)[:3, :3], R0)
        np.testing.assert_array_equal(circ.body_twist(t)[3:], 0.0)


@pytest.mark.parametrize("turns", [1.0, 1.5, -0.75])
def test_circle_following_rotates_by_two_pi_turns(turns: float) -> None:
    n = np.array([1.0, -0.5, 0.3]) / np.linalg.norm([1.0, -0.5, 0.3])
    R0 = rot((1, 0, 1), 2.0)
    circ = Circle((0.3, -0.2, 0.5), 0.15, 2.0, normal=n, rotation=R0, orientation="following",
                  timing="quintic", turns=turns)
    total, _ = quad(lambda t: float(n @ circ.spatial_twist(t)[3:]), 0.0, 2.0, epsabs=1e-12)
    assert total == pytest.approx(2 * math.pi * turns, abs=1e-9)
    for t in np.linspace(0, 2, 9):  # R(t) = e^{α(t)[n]} R0 and ω_s ∥ n
        alpha = 2 * math.pi * turns * circ.timing.s(t)
        np.testing.assert_allclose(circ.pose(t)[:3, :3], lie.rotation_exp(alpha * n) @ R0,
                                   atol=1e-14)
        w = circ.spatial_twist(t)[3:]
        np.testing.assert_allclose(np.cross(w, n), 0.0, atol=1e-14)
    # the radius keeps its direction in the body frame (the body turns with it)
    radial0 = R0.T @ (circ.pose(0.0)[:3, 3] - circ.center)
    radial1 = circ.pose(0.7)[:3, :3].T @ (circ.pose(0.7)[:3, 3] - circ.center)
    np.testing.assert_allclose(radial0, radial1, atol=1e-14)


def test_circle_from_start_starts_exactly_there() -> None:
    start = pose(rot((0, 1, 0), 0.4), (0.5, 0.2, 0.3))
    circ = Circle.from_start(start, (0.4, 0.25, 0.3), 2.0, orientation="following")
    np.testing.assert_allclose(circ.pose(0.0), start, atol=1e-15)
    assert circ.radius == pytest.approx(math.hypot(0.1, 0.05))
    np.testing.assert_allclose(circ.pose(2.0), start, atol=1e-14)  # one full turn
    with pytest.raises(InputError, match="off the circle's plane") as e:
        Circle.from_start(start, (0.4, 0.25, 0.35), 2.0)
    assert e.value.argument == "center"
    with pytest.raises(InputError, match="positive radius"):
        Circle.from_start(start, (0.5, 0.2, 0.3), 2.0)


def test_circle_validation() -> None:
    with pytest.raises(InputError) as e:
        Circle((0, 0, 0), 0.0, 1.0)
    assert e.value.argument == "radius"
    with pytest.raises(InputError) as e:
        Circle((0, 0, 0), 1.0, 1.0, normal=(0, 0, 0))
    assert e.value.argument == "normal"
    with pytest.raises(InputError, match="parallel"):
        Circle((0, 0, 0), 1.0, 1.0, normal=(0, 0, 1), reference=(0, 0, 2))
    with pytest.raises(NotRigidTransformError) as e:
        Circle((0, 0, 0), 1.0, 1.0, rotation=2 * np.eye(3))
    assert e.value.argument == "rotation"
    with pytest.raises(InputError, match="following"):
        Circle((0, 0, 0), 1.0, 1.0, orientation="tangent")
    with pytest.raises(InputError):
        Circle((0, 0, math.nan), 1.0, 1.0)


# ---------------------------------------------------------------------- FunctionPath
def test_function_path_numeric_twist_matches_analytic() -> None:
    numeric = FunctionPath(_compound, 2.0)
    ts = np.concatenate([[0.0, 1e-7, 1e-6, 1.5e-6, 1e-5], np.linspace(0.1, 1.9, 7),
                         [2.0 - 1.5e-6, 2.0 - 1e-7, 2.0]])
    worst = max(np.max(np.abs(numeric.body_twist(t) - _compound_twist(t))) for t in ts)
    assert worst < 1e-7


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 1.0))
def test_function_path_numeric_twist_of_a_line(frac: float) -> None:
    line = StraightLine(G0, G1, 1.3, timing="quintic", interpolation="decoupled")
    numeric = FunctionPath(line.pose, line.duration)
    t = frac * line.duration
    np.testing.assert_allclose(numeric.body_twist(t), line.body_twist(t), atol=1e-7)
    np.testing.assert_allclose(numeric.spatial_twist(t), line.spatial_twist(t), atol=1e-7)


def test_function_path_validates_poses() -> None:
    def sloppy(t: float) -> np.ndarray:
        g = np.eye(4)
        g[:3, :3] *= 1.0 + t  # stops being a rotation for t > 0
        return g

    path = FunctionPath(sloppy, 1.0)
    lie.check_pose(path.pose(0.0))
    with pytest.raises(NotRigidTransformError) as e:
        path.pose(0.25)
    assert e.value.argument == "pose(t=0.25)"
    with pytest.raises(InputError):
        FunctionPath("not callable", 1.0)  # type: ignore[arg-type]
    with pytest.raises(InputError) as e:
        FunctionPath(_compound, 1.0, lambda t: np.zeros(5)).body_twist(0.5)
    assert e.value.argument.startswith("body_twist(t=")


# ---------------------------------------------------------------------- PiecewisePath
def test_piecewise_demo_joins_and_locates() -> None:
    path = _demo_path()
    line, circle = path.segments
    assert path.duration == pytest.approx(line.duration + circle.duration)
    np.testing.assert_array_equal(path.join_times, [line.duration])
    tj = line.duration
    np.testing.assert_allclose(path.pose(tj), line.pose(line.duration), atol=1e-9)
    np.testing.assert_array_equal(path.pose(tj), circle.pose(0.0))
    np.testing.assert_allclose(path.pose(tj + 0.4), circle.pose(0.4), atol=1e-14)
    np.testing.assert_array_equal(path.pose(0.3), line.pose(0.3))
    np.testing.assert_array_equal(path.body_twist(tj), circle.body_twist(0.0))  # right-cont.
    np.testing.assert_array_equal(path.pose(path.duration), circle.pose(circle.duration))
    assert path.locate(tj) == (1, 0.0)
    # a cubic-timed circle starts at rest like the quintic line ends: the twist is continuous
    np.testing.assert_allclose(path.body_twist(tj - 1e-9), path.body_twist(tj), atol=1e-6)


def test_piecewise_rejects_gap_naming_join() -> None:
    a = StraightLine(G0, G1, 1.0)
    b = StraightLine(G1, G0, 1.0)
    c = StraightLine(G1 + np.pad(np.full((3, 1), 1e-6), ((0, 1), (3, 0))), G0, 1.0)
    PiecewisePath([a, b, a])  # fine
    with pytest.raises(InputError, match="join 2") as e:
        PiecewisePath([a, b, StraightLine(G1, G0, 1.0)])
    assert e.value.argument == "paths[2]"
    with pytest.raises(InputError, match="join 1") as e:
        PiecewisePath([a, c])
    assert e.value.argument == "paths[1]"
    assert "position gap 1.7" in str(e.value)
    with pytest.raises(InputError):
        PiecewisePath([])
    with pytest.raises(InputError) as e:
        PiecewisePath([a, "circle"])  # type: ignore[list-item]
    assert e.value.argument == "paths[1]"


# ---------------------------------------------------------------------- joint space
def test_joint_line() -> None:
    q0, q1 = np.array([0.1, -0.5, 1.0]), np.array([0.8, 0.2, -0.3])
    m = JointLine(q0, q1, 2.0)
    assert isinstance(m, JointReference)
    assert m.n == 3 and m.t_start == 0.0 and m.t_end == 2.0 and m.duration == 2.0
    np.testing.assert_array_equal(m.q(0.0), q0)
    np.testing.assert_allclose(m.q(2.0), q1, atol=1e-15)
    np.testing.assert_array_equal(m.qdot(0.0), 0.0)
    for t in (0.3, 1.0, 1.6):
        h = 1e-6
        np.testing.assert_allclose(m.qdot(t), (m.q(t + h) - m.q(t - h)) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(m.qddot(t), (m.qdot(t + h) - m.qdot(t - h)) / (2 * h),
                                   atol=1e-7)
    assert m.q(np.array([0.0, 1.0, 2.0])).shape == (3, 3)
    np.testing.assert_array_equal(m.q(5.0), m.q(2.0))


def test_joint_line_trajectory() -> None:
    m = JointLine([0.0, 1.0], [1.0, -1.0], 1.0, timing="cubic", joint_names=["a", "b"])
    traj = m.trajectory(0.03)
    assert isinstance(traj, JointTrajectory)
    assert traj.t[0] == 0.0 and traj.t[-1] == 1.0 and traj.n == 2
    assert traj.joint_names == ["a", "b"]
    np.testing.assert_array_equal(traj.q, m.q(traj.t))
    np.testing.assert_array_equal(traj.qdot, m.qdot(traj.t))
    spline = traj.spline()  # C¹ Hermite through exact samples reproduces the cubic
    ts = np.linspace(0, 1, 17)
    np.testing.assert_allclose(spline.q(ts), m.q(ts), atol=1e-12)
    with pytest.raises(InputError):
        m.trajectory(-1.0)
    with pytest.raises(InputError):
        JointLine([0.0, 1.0], [1.0], 1.0)
    with pytest.raises(InputError):
        JointLine([0.0], [1.0], 1.0, joint_names=["a", "b"])


def test_joint_spline_motion() -> None:
    t = np.array([0.5, 1.0, 2.0, 2.5, 4.0])
    q = np.array([[0.0, 1.0], [0.5, 0.8], [1.2, -0.2], [1.0, 0.0], [0.2, 0.5]])
    m = JointSplineMotion(t, q)
    assert isinstance(m, JointReference)
    assert (m.t_start, m.t_end, m.n) == (0.5, 4.0, 2)
    assert m.duration == pytest.approx(3.5)
    np.testing.assert_allclose(m.q(t), q, atol=1e-14)
    np.testing.assert_allclose(m.qdot(0.5), 0.0, atol=1e-14)
    np.testing.assert_allclose(m.qdot(4.0), 0.0, atol=1e-14)
    h = 1e-6
    for tt in (0.7, 1.0 + 1e-3, 1.9, 3.3):
        np.testing.assert_allclose(m.qdot(tt), (m.q(tt + h) - m.q(tt - h)) / (2 * h), atol=1e-7)
    for tk in t[1:-1]:  # C² at the knots
        np.testing.assert_allclose(m.qddot(tk - 1e-9), m.qddot(tk + 1e-9), atol=1e-6)
    traj = m.trajectory(0.1)
    assert traj.t[0] == 0.5 and traj.t[-1] == 4.0
    np.testing.assert_allclose(traj.qdot, m.qdot(traj.t), atol=0)
    np.testing.assert_allclose(traj.spline().q(2.25), m.q(2.25), atol=1e-4)


def test_joint_spline_end_velocities_and_validation() -> None:
    m = JointSplineMotion([0.0, 1.0, 2.0], [0.0, 1.0, 0.0], qdot_start=[0.5], qdot_end=[-1.0])
    assert m.n == 1
    assert m.qdot(0.0)[0] == pytest.approx(0.5)
    assert m.qdot(2.0)[0] == pytest.approx(-1.0)
    with pytest.raises(InputError) as e:
        JointSplineMotion([0.0, 1.0, 1.0, 2.0], np.zeros((4, 2)))
    assert e.value.argument == "t[2]"
    with pytest.raises(InputError):
        JointSplineMotion([0.0, 1.0], np.zeros((3, 2)))
    with pytest.raises(InputError):
        JointSplineMotion([0.0, 1.0], [[0.0], [math.nan]])
    with pytest.raises(InputError):
        JointSplineMotion([0.0, 1.0], np.zeros((2, 2)), qdot_end=[1.0])


@pytest.mark.parametrize("name", list(PATHS))
def test_batched_poses_and_twists_are_the_scalar_ones_bit_for_bit(name: str) -> None:
    """poses/twists (and so sample) evaluate each segment in one batch: the same floats as
    pose(t), body_twist(t) and spatial_twist(t) one time at a time, also outside [0, T] (clamped)
    and at the joins."""
    path = PATHS[name]()
    ts = np.concatenate([np.linspace(-0.2, path.duration + 0.2, 57), [0.0, path.duration]])
    if isinstance(path, PiecewisePath):
        ts = np.concatenate([ts, path.join_times, np.nextafter(path.join_times, 0.0)])
    np.testing.assert_array_equal(path.poses(ts), np.stack([path.pose(t) for t in ts]))
    np.testing.assert_array_equal(path.twists(ts), np.stack([path.body_twist(t) for t in ts]))
    np.testing.assert_array_equal(path.twists(ts, "spatial"),
                                  np.stack([path.spatial_twist(t) for t in ts]))
    assert path.poses([]).shape == (0, 4, 4) and path.twists([]).shape == (0, 6)
    with pytest.raises(InputError) as info:
        path.poses([0.1, float("nan")])
    assert info.value.argument == "t"


def test_a_subclass_that_overrides_pose_is_sampled_with_its_own_pose() -> None:
    """The batches are the class's own: a subclass overriding pose (or body_twist) only is
    sampled one time at a time, so poses/twists/sample never bypass the override."""

    class Raised(StraightLine):
        def pose(self, t: float) -> np.ndarray:
            g = super().pose(t).copy()
            g[2, 3] += 1.0
            return g

    class Slower(StraightLine):
        def body_twist(self, t: float) -> np.ndarray:
            return 0.5 * super().body_twist(t)

    ts = np.linspace(0.0, 1.5, 7)
    for cls in (Raised, Slower):
        path = cls(G0, G1, 1.5, interpolation="decoupled")
        np.testing.assert_array_equal(path.poses(ts), np.stack([path.pose(t) for t in ts]))
        np.testing.assert_array_equal(path.twists(ts),
                                      np.stack([path.body_twist(t) for t in ts]))
        joined = PiecewisePath([path])
        np.testing.assert_array_equal(joined.poses(ts), path.poses(ts))
    assert Raised(G0, G1, 1.5).sample(0.5).poses[0, 2, 3] == pytest.approx(G0[2, 3] + 1.0)
