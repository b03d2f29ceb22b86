"""Waypoints: validation, exact log twists vs the naive vectorized difference, interpolation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import pose, rot
from hypothesis import given, settings
from hypothesis import strategies as st

from qprr import lie
from qprr.errors import InputError, NotRigidTransformError
from qprr.lie import rotation_angles
from qprr.paths import Circle, StraightLine
from qprr.waypoints import Waypoints

R0 = rot((0.3, -0.5, 0.8), 1.1)
G0 = pose(R0, (0.4, 0.1, 0.6))
#: 90° about the fixed, non-coordinate spatial axis (1, 1, 1)/√3, plus a translation.
G1 = pose(rot((1.0, 1.0, 1.0), 0.5 * math.pi) @ R0, (0.7, -0.1, 0.7))


def _line_waypoints(dt: float, interpolation: str = "decoupled") -> Waypoints:
    return StraightLine(G0, G1, 1.0, timing="linear", interpolation=interpolation).sample(dt)


def _integrate_body(W: Waypoints, xi: np.ndarray) -> np.ndarray:
    """ĝ_{k+1} = ĝ_k e^{[ξ_k]Δt_k} from ĝ_0 = g_0; returns all ĝ_k."""
    out = [W.poses[0].copy()]
    for k in range(W.n - 1):
        out.append(out[-1] @ lie.exp(xi[k] * W.dt[k]))
    return np.array(out)


def _integrate_spatial(W: Waypoints, xi: np.ndarray) -> np.ndarray:
    """ĝ_{k+1} = e^{[ξ^s_k]Δt_k} ĝ_k from ĝ_0 = g_0."""
    out = [W.poses[0].copy()]
    for k in range(W.n - 1):
        out.append(lie.exp(xi[k] * W.dt[k]) @ out[-1])
    return np.array(out)


def _final_errors(W: Waypoints, g_hat: np.ndarray) -> tuple[float, float]:
    """(position error m, rotation angle rad) of the last integrated pose."""
    g, g_ref = g_hat[-1], W.poses[-1]
    return (float(np.linalg.norm(g[:3, 3] - g_ref[:3, 3])),
            float(rotation_angles(g[:3, :3].T @ g_ref[:3, :3])))


# ---------------------------------------------------------------------- validation
def _stack(n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    W = _line_waypoints(1.0 / (n - 1))
    return np.array(W.t), np.array(W.poses)


def test_basic_properties() -> None:
    t, g = _stack(6)
    W = Waypoints(t, g)
    assert W.n == len(W) == 6
    assert W.duration == pytest.approx(1.0)
    np.testing.assert_allclose(W.dt, 0.2)
    assert W.dt.shape == (5,)
    assert not W.poses.flags.writeable and not W.t.flags.writeable
    g[0, 0, 3] = 99.0  # the waypoints hold a copy
    assert W.poses[0, 0, 3] != 99.0


def test_non_rigid_pose_names_its_index() -> None:
    t, g = _stack(6)
    g[3, :3, :3] *= 1.001
    with pytest.raises(NotRigidTransformError) as e:
        Waypoints(t, g)
    assert e.value.argument == "poses[3]"
    t, g = _stack(6)
    g[4, 3, 0] = 0.5
    with pytest.raises(NotRigidTransformError, match="last row") as e:
        Waypoints(t, g)
    assert e.value.argument == "poses[4]"
    t, g = _stack(6)
    g[2, :3, :3] = np.diag([1.0, 1.0, -1.0])  # a reflection
    with pytest.raises(NotRigidTransformError, match="det") as e:
        Waypoints(t, g)
    assert e.value.argument == "poses[2]"


def test_nan_pose_and_time() -> None:
    t, g = _stack(6)
    g[5, 1, 3] = math.nan
    with pytest.raises(NotRigidTransformError) as e:
        Waypoints(t, g)
    assert e.value.argument == "poses[5]"
    t, g = _stack(6)
    t[2] = math.nan
    with pytest.raises(InputError) as e:
        Waypoints(t, g)
    assert e.value.argument == "t[2]"


def test_repeated_time_names_first_bad_index() -> None:
    t, g = _stack(8)
    t[4] = t[3]
    t[6] = t[5] - 0.01
    with pytest.raises(InputError, match="increase strictly") as e:
        Waypoints(t, g)
    assert e.value.argument == "t[4]"


def test_shape_errors() -> None:
    t, g = _stack(6)
    with pytest.raises(InputError):
        Waypoints(t[:1], g[:1])
    with pytest.raises(InputError):
        Waypoints(t[:5], g)
    with pytest.raises(InputError):
        Waypoints(t, g[:, :3, :])
    with pytest.raises(InputError):
        Waypoints(t[:, None], g)
    with pytest.raises(InputError):
        Waypoints(t, g, pi_tol=-1.0)
    W = Waypoints(t, g)
    with pytest.raises(InputError, match="naive"):
        W.twists("exact")
    with pytest.raises(InputError, match="spatial"):
        W.twists("log", "world")


def test_near_pi_step_names_the_waypoint() -> None:
    n = 7
    t = np.linspace(0.0, 1.0, n)
    angles = np.array([0.0, 0.3, 0.6, 0.6 + math.pi - 5e-4, 4.0, 4.2, 4.5])
    g = np.array([pose(rot((0, 0, 1), a), (0.1 * k, 0, 0)) for k, a in enumerate(angles)])
    W = Waypoints(t, g)  # construction is fine; the log is what is ambiguous
    for frame in ("body", "spatial"):
        with pytest.raises(InputError, match="step 2 → 3") as e:
            W.twists("log", frame)
        assert e.value.argument == "poses[3]"
    with pytest.raises(InputError):
        W.interpolate(0.5)
    W.twists("naive")  # the naive difference does not take the log of the step
    relaxed = Waypoints(t, g, pi_tol=1e-4)  # configurable
    assert relaxed.twists().shape == (n - 1, 6)
    exact_half_turn = g.copy()
    exact_half_turn[3, :3, :3] = exact_half_turn[2, :3, :3] @ np.diag([1.0, -1.0, -1.0])
    with pytest.raises(InputError, match="π"):
        Waypoints(t, exact_half_turn, pi_tol=1e-9).twists()


def test_from_path_is_sample() -> None:
    line = StraightLine(G0, G1, 1.0)
    a, b = Waypoints.from_path(line, 0.03), line.sample(0.03)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.poses, b.poses)
    with pytest.raises(InputError):
        Waypoints.from_path("line", 0.1)  # type: ignore[arg-type]


# ---------------------------------------------------------------------- log twists
@pytest.mark.parametrize("interpolation", ["screw", "decoupled"])
def test_log_twists_reintegrate_exactly(interpolation: str) -> None:
    W = _line_waypoints(0.01, interpolation)
    g_hat = _integrate_body(W, W.twists("log", "body"))
    assert np.max(np.abs(g_hat - W.poses)) < 1e-12
    g_hat = _integrate_spatial(W, W.twists("log", "spatial"))
    assert np.max(np.abs(g_hat - W.poses)) < 1e-12


def test_spatial_log_twist_is_adjoint_of_body() -> None:
    circ = Circle((0.2, 0.1, 0.4), 0.3, 2.0, normal=(1.0, 2.0, 2.0), orientation="following",
                  rotation=rot((1, 0, 0), 0.8), timing="quintic", turns=1.3)
    for W in (_line_waypoints(0.02, "screw"), circ.sample(0.05)):
        xb, xs = W.twists("log", "body"), W.twists("log", "spatial")
        for k in range(W.n - 1):
            np.testing.assert_allclose(xs[k], lie.adjoint(W.poses[k]) @ xb[k], atol=1e-12)


def test_log_twists_of_a_screw_line_are_the_path_twist() -> None:
    # for a linearly timed screw line every step is the same screw: ξ^b_k = ξ/T exactly
    line = StraightLine(G0, G1, 2.0, timing="linear", interpolation="screw")
    W = line.sample(0.1)
    np.testing.assert_allclose(W.twists("log", "body"), np.tile(line.body_twist(1.0), (W.n - 1, 1)),
                               atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 30))
def test_log_twists_reintegrate_random_waypoints(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.01, 0.5, n))
    g = [pose(rot(tuple(rng.normal(size=3)), rng.uniform(0, math.pi)), rng.normal(size=3))]
    for _ in range(n - 1):  # relative steps of up to 2.5 rad (far from π)
        step = rng.normal(size=6)
        step[3:] *= rng.uniform(1e-4, 2.5) / np.linalg.norm(step[3:])
        g.append(g[-1] @ lie.exp(step))
    W = Waypoints(t, np.array(g))
    xb, xs = W.twists("log", "body"), W.twists("log", "spatial")
    for k in range(n - 1):
        np.testing.assert_allclose(W.poses[k] @ lie.exp(xb[k] * W.dt[k]), W.poses[k + 1],
                                   atol=1e-12)
        np.testing.assert_allclose(xs[k], lie.adjoint(W.poses[k]) @ xb[k], atol=1e-11)


# ---------------------------------------------------------------------- naive twists
def test_naive_twists_do_not_reproduce_a_rotating_line() -> None:
    """90° about a fixed non-coordinate axis plus a translation, Δt = 0.01 s, 100 steps."""
    W = _line_waypoints(0.01)
    log_err = _final_errors(W, _integrate_body(W, W.twists("log", "body")))
    naive_err = _final_errors(W, _integrate_body(W, W.twists("naive", "body")))
    naive_sp = _final_errors(W, _integrate_spatial(W, W.twists("naive", "spatial")))
    # measured at Δt = 0.01: log (2e-15 m, 5e-16 rad) in the body frame, (1.4e-14 m, 4e-16 rad)
    # in the spatial frame; naive (0.131 m, 0.882 rad) body and (2.3e-3 m, 0.854 rad) spatial.
    assert log_err[0] < 1e-12 and log_err[1] < 1e-12
    assert naive_err[0] > 1e-2 and naive_err[1] > 0.5
    assert naive_err[0] > 1e9 * max(log_err[0], 1e-16)
    # spatial: v_s = ṗ − ω̃ × p keeps the origin on track to O(Δt) even with the wrong ω,
    # but the orientation error is just as large
    assert naive_sp[1] > 0.5 and naive_sp[0] > 1e-3
    assert naive_sp[0] > 1e9 * max(log_err[0], 1e-16)


def test_naive_error_does_not_vanish_with_dt() -> None:
    # ω̃ = ṙ misses the exponential-map Jacobian B(r): an O(1) error, not an O(Δt) one
    for frame, integrate in (("body", _integrate_body), ("spatial", _integrate_spatial)):
        errs = [_final_errors(W, integrate(W, W.twists("naive", frame)))[1]
                for W in (_line_waypoints(0.05), _line_waypoints(0.005))]
        assert errs[1] > 0.9 * errs[0] > 0.5, frame


def test_naive_matches_log_without_rotation_or_on_axis_through_identity() -> None:
    # pure translation: identical
    g1 = pose(R0, (1.0, -0.5, 0.2))
    W = StraightLine(G0, g1, 1.0, timing="cubic").sample(0.05)
    np.testing.assert_allclose(W.twists("naive"), W.twists("log"), atol=1e-12)
    # rotation about a constant axis starting at R = I, no translation: r = θ(t)·a, B(r)a = a
    g0 = np.eye(4)
    g1 = pose(rot((1, 2, 3), 2.0), (0, 0, 0))
    W = StraightLine(g0, g1, 1.0, timing="cubic").sample(0.05)
    np.testing.assert_allclose(W.twists("naive"), W.twists("log"), atol=1e-12)


def test_naive_jumps_where_rotation_vector_wraps() -> None:
    t = np.linspace(0.0, 1.0, 21)
    angles = 0.1 + 4.5 * t  # passes π between samples (never exactly at a sample)
    g = np.array([pose(rot((0, 0, 1), a), (0, 0, 0)) for a in angles])
    W = Waypoints(t, g)
    w_log = np.linalg.norm(W.twists("log")[:, 3:], axis=1)
    w_naive = np.linalg.norm(W.twists("naive")[:, 3:], axis=1)
    np.testing.assert_allclose(w_log, 4.5, rtol=1e-10)
    k = int(np.argmax(w_naive))
    assert angles[k] < math.pi < angles[k + 1]
    assert w_naive[k] > 20 * 4.5  # Δr ≈ −2π + 0.225 over one step
    others = np.delete(w_naive, k)
    np.testing.assert_allclose(others, 4.5, rtol=1e-10)  # constant axis: fine elsewhere


# ---------------------------------------------------------------------- interpolation
def test_interpolate_hits_waypoints_and_follows_the_screw() -> None:
    W = _line_waypoints(0.1, "decoupled")
    for k in range(W.n):
        np.testing.assert_allclose(W.interpolate(W.t[k]), W.poses[k], atol=1e-13)
    tm = 0.5 * (W.t[3] + W.t[4])
    xi = lie.log(lie.inverse(W.poses[3]) @ W.poses[4])
    np.testing.assert_allclose(W.interpolate(tm), W.poses[3] @ lie.exp(0.5 * xi), atol=1e-15)
    stacked = W.interpolate(np.array([W.t[0], tm, W.t[-1]]))
    assert stacked.shape == (3, 4, 4)
    np.testing.assert_array_equal(W.interpolate(-5.0), W.poses[0])  # clamped


def test_interpolated_motion_has_the_step_twist() -> None:
    W = _line_waypoints(0.1, "screw")
    h = 1e-6
    for tm in (0.05, 0.37, 0.91):
        fd_b = lie.log(lie.inverse(W.interpolate(tm - h)) @ W.interpolate(tm + h)) / (2 * h)
        fd_s = lie.log(W.interpolate(tm + h) @ lie.inverse(W.interpolate(tm - h))) / (2 * h)
        np.testing.assert_allclose(fd_b, W.twist_at(tm, "log", "body"), atol=1e-7)
        np.testing.assert_allclose(fd_s, W.twist_at(tm, "log", "spatial"), atol=1e-7)


def test_twist_at_is_right_continuous() -> None:
    t = np.array([0.0, 0.5, 1.5, 2.0])
    g = np.array([pose(rot((0, 0, 1), 0.2 * k * k), (k, 0.0, 0.0)) for k in range(4)])
    W = Waypoints(t, g)
    tw = W.twists()
    np.testing.assert_array_equal(W.twist_at(0.5), tw[1])
    np.testing.assert_array_equal(W.twist_at(0.5 - 1e-12), tw[0])
    np.testing.assert_array_equal(W.twist_at(2.0), tw[2])  # t_N is in the last step
    np.testing.assert_array_equal(W.twist_at(7.0), tw[2])
    np.testing.assert_array_equal(W.twist_at(np.array([0.0, 1.0, 2.0]), "naive", "spatial"),
                                  W.twists("naive", "spatial")[[0, 1, 2]])
    assert W.segment_index(1.5) == 2 and W.segment_index(0.0) == 0
    with pytest.raises(InputError):
        W.twist_at(math.nan)
