"""Null-space preference: qprr.solve(qdot_pref=z), secondary=qprr.Posture on the planners and ik.

References are independent of qprr's closed forms: numpy least squares (minimum-norm lstsq on
the W-scaled Jacobian for the least-norm variants, the stacked damped system for the damped
ones) and scipy's lsq_linear with the box.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import hsettings, raises_input, robot
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

import qprr
from qprr.backends import EXACT_BACKENDS

Q0 = np.array([0.52, -1.16, -0.26, -2.31, 1.49, 1.81, 0.76])


def reference(variant: qprr.Variant, J: np.ndarray, xi: np.ndarray, z: np.ndarray) -> np.ndarray:
    """argmin ‖ξ − Jθ̇‖² + ρ²‖θ̇ − z‖²_W (damped) or min ‖θ̇ − z‖_W s.t. Jθ̇ = ξ, by lstsq."""
    n = J.shape[1]
    L = np.linalg.cholesky(variant.joint_weight(n))  # W = LLᵀ, y = Lᵀ(θ̇ − z)
    JL = np.linalg.solve(L, J.T).T  # J L⁻ᵀ
    r = xi - J @ z
    if isinstance(variant, qprr.DampedWeighted):
        A = np.vstack([JL, variant.rho * np.eye(n)])
        y = np.linalg.lstsq(A, np.concatenate([r, np.zeros(n)]), rcond=None)[0]
    else:
        y = np.linalg.lstsq(JL, r, rcond=None)[0]  # least norm (fat) / least squares (tall)
    return z + np.linalg.solve(L.T, y)


def variants(n: int) -> list[qprr.Variant]:
    W = np.diag(np.linspace(2.0, 0.5, n))
    return [qprr.MoorePenrose(), qprr.Weighted(W=W), qprr.Damped(rho=0.3),
            qprr.DampedWeighted(W=W, rho=0.3)]


@hsettings(25)
@given(m=st.integers(2, 6), n=st.integers(2, 8), seed=st.integers(0, 2**31 - 1))
def test_qdot_pref_matches_the_least_squares_reference(m: int, n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    J, xi, z = rng.normal(size=(m, n)), rng.normal(size=m), 2.0 * rng.normal(size=n)
    for v in variants(n):
        sol = qprr.solve(J, xi, v, qdot_pref=z)
        ref = reference(v, J, xi, z)
        np.testing.assert_allclose(sol.qdot, ref, atol=1e-8 * max(1.0, np.abs(ref).max()))
        # the reported closed form is z + J^†(ξ − Jz), the variant's own J^†
        np.testing.assert_allclose(sol.closed_form, z + v.closed_form(J, xi - J @ z),
                                   atol=1e-12 * max(1.0, np.abs(ref).max()))


def test_moore_penrose_preference_moves_only_the_null_space() -> None:
    r = robot("panda")
    _, J = r.fk_jacobian(Q0, "body")
    rng = np.random.default_rng(3)
    xi, z = rng.normal(size=6), rng.normal(size=7)
    sol = qprr.solve(J, xi, qprr.MoorePenrose(), qdot_pref=z)
    Jp = np.linalg.pinv(J)
    # θ̇ = J^†ξ + (I − J^†J)z (Liégeois), and the task rate is unchanged
    np.testing.assert_allclose(sol.qdot, Jp @ xi + (np.eye(7) - Jp @ J) @ z, atol=1e-9)
    np.testing.assert_allclose(J @ sol.qdot, xi, atol=1e-9)


def test_no_preference_is_z_zero() -> None:
    rng = np.random.default_rng(0)
    J, xi = rng.normal(size=(6, 7)), rng.normal(size=6)
    for v in variants(7):
        a = qprr.solve(J, xi, v)
        b = qprr.solve(J, xi, v, qdot_pref=np.zeros(7))
        np.testing.assert_allclose(a.qdot, b.qdot, atol=1e-14)


@pytest.mark.parametrize("backend", sorted(qprr.installed_backends()))
def test_preference_with_a_box_on_every_backend(backend: str) -> None:
    """Damped + box + z against lsq_linear on the stacked system; the box bounds θ̇ itself."""
    rng = np.random.default_rng(11)
    J, xi, z = rng.normal(size=(6, 7)), rng.normal(size=6), rng.normal(size=7)
    rho = 0.4
    lim = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), 0.3)
    sol = qprr.solve(J, xi, qprr.Damped(rho=rho), qdot_pref=z, limits=lim, solver=backend)
    A = np.vstack([J, rho * np.eye(7)])
    ref = lsq_linear(A, np.concatenate([xi, rho * z]), bounds=(-0.3, 0.3), tol=1e-14,
                     method="bvls").x
    assert sol.n_active > 0
    atol = 1e-9 if backend in EXACT_BACKENDS else 1e-5
    np.testing.assert_allclose(sol.qdot, ref, atol=atol)
    assert (np.abs(sol.qdot) <= 0.3 + 1e-9).all()
    np.testing.assert_allclose(sol.lb, -0.3)  # the reported box is that of θ̇, not of θ̇ − z


def test_moore_penrose_with_a_box_is_certified() -> None:
    r = robot("panda")
    _, J = r.fk_jacobian(Q0, "body")
    xi = np.array([0.05, 0.0, 0.02, 0.0, 0.1, 0.0])
    z = 2.0 * np.linalg.svd(J)[2][-1]  # along the self-motion: some joints hit 0.15 rad/s
    lim = qprr.JointLimits(r.q_min, r.q_max, 0.15)
    sol = qprr.solve(J, xi, qprr.MoorePenrose(), qdot_pref=z, limits=lim, q=Q0, dt=0.01)
    np.testing.assert_allclose(J @ sol.qdot, xi, atol=1e-9)
    assert sol.n_active > 0 and sol.deviation <= sol.tolerance
    # free joints: the same preference restricted to them (KKT of min ‖θ̇ − z‖ s.t. Jθ̇ = ξ):
    # θ̇_F − z_F lies in the row space of J_F
    free = ~sol.active
    resid = sol.qdot[free] - z[free]
    JF = J[:, free]
    proj = JF.T @ np.linalg.lstsq(JF.T, resid, rcond=None)[0]
    np.testing.assert_allclose(proj, resid, atol=1e-9)


def test_preference_in_the_null_space_with_zero_twist_is_checked_relative_to_z() -> None:
    """ξ = 0 and z ∈ null(J): u = θ̇ − z is round-off; the check is relative to θ̇ (not u)."""
    r = robot("panda")
    _, J = r.fk_jacobian(Q0, "body")
    z = 2.0 * np.linalg.svd(J)[2][-1]
    sol = qprr.solve(J, np.zeros(6), qprr.MoorePenrose(), qdot_pref=z)
    np.testing.assert_allclose(sol.qdot, z, atol=1e-12)


def test_bad_preferences_are_refused() -> None:
    J = np.eye(3)
    raises_input("qdot_pref", qprr.solve, J, np.ones(3), qprr.MoorePenrose(),
                 qdot_pref=np.ones(2))
    raises_input("qdot_pref", qprr.solve, J, np.ones(3), qprr.MoorePenrose(),
                 qdot_pref=[np.nan, 0, 0])
    raises_input("gain", qprr.Posture, np.zeros(3), gain=-1.0)
    raises_input("q_rest", qprr.Posture, [0.0, np.inf])
    r = robot("planar3r")
    raises_input("secondary", qprr.Stepper, r, qprr.Damped(), 0.01,
                 secondary=qprr.Posture(np.zeros(7)))
    raises_input("secondary", qprr.Stepper, r, qprr.Damped(), 0.01, secondary=3.0)
    stepper = qprr.Stepper(r, qprr.Damped(), 0.01, secondary=lambda t, q: np.zeros(2))
    raises_input("secondary(t, q)", stepper.step, r.home, np.zeros(6))


def _line(r: qprr.Robot, q0: np.ndarray, duration: float) -> qprr.StraightLine:
    g0 = r.fk(q0)
    g1 = g0.copy()
    g1[:3, 3] += [0.05, 0.04, -0.04]
    return qprr.StraightLine(g0, g1, duration=duration)


def test_posture_moves_only_the_null_space_along_a_trajectory() -> None:
    """Moore–Penrose + RK4: the planned poses with and without the posture differ ≤ 1e-9 m."""
    r = robot("panda")
    path = _line(r, Q0, 0.3)
    q_rest = Q0 + np.linalg.svd(r.fk_jacobian(Q0, "body")[1])[2][-1]
    kw = {"dt": 0.01, "integrator": "rk4"}
    plain = qprr.resolved_rate(r, path, Q0, qprr.MoorePenrose(), **kw)
    pref = qprr.resolved_rate(r, path, Q0, qprr.MoorePenrose(),
                              secondary=qprr.Posture(q_rest, gain=3.0), **kw)
    dp = np.linalg.norm(plain.pose[:, :3, 3] - pref.pose[:, :3, 3], axis=1).max()
    assert dp <= 1e-9
    d_plain = np.linalg.norm(plain.q - q_rest, axis=1)
    d_pref = np.linalg.norm(pref.q - q_rest, axis=1)
    assert d_pref[-1] < d_plain[-1] - 0.1


def test_secondary_is_evaluated_at_the_rk_stages() -> None:
    r = robot("planar3r")
    g0 = r.fk(r.home)
    g1 = g0.copy()
    g1[:3, 3] += [0.02, 0.01, 0.0]
    path = qprr.StraightLine(g0, g1, duration=0.04)
    times: list[float] = []

    def zero(t: float, q: np.ndarray) -> np.ndarray:
        times.append(t)
        return np.zeros(3)

    qprr.resolved_rate(r, path, r.home, qprr.Damped(rho=0.05), dt=0.01, integrator="rk4",
                       secondary=zero)
    assert {0.005, 0.015, 0.025, 0.035} <= {round(t, 9) for t in times}  # the half steps


def test_stepper_step_and_run_apply_the_secondary() -> None:
    r = robot("panda")
    posture = qprr.Posture(r.home, gain=2.0)
    stepper = qprr.Stepper(r, qprr.Damped(rho=0.05), 0.01, secondary=posture)
    xi = np.tile([0.02, 0.0, 0.0, 0.0, 0.0, 0.1], (5, 1))
    q, sols = stepper.run(Q0, xi)
    qs = [Q0]
    for k in range(5):
        qs.append(stepper.step(qs[-1], xi[k])[0])
    np.testing.assert_allclose(np.array(qs), q, atol=1e-12)
    _, J = r.fk_jacobian(Q0, "body")
    direct = qprr.solve(J, xi[0], qprr.Damped(rho=0.05), qdot_pref=posture(0.0, Q0))
    np.testing.assert_allclose(sols.qdot[0], direct.qdot, atol=1e-12)
    np.testing.assert_allclose(sols.closed_form[0], direct.closed_form, atol=1e-12)


@pytest.mark.parametrize("variant", [None, qprr.MoorePenrose()], ids=["damped", "mp"])
def test_ik_with_a_posture_meets_the_same_tolerance_and_prefers_it(variant) -> None:
    r = robot("panda")
    target = r.fk(Q0)
    start = Q0 + np.array([0.2, -0.15, 0.1, 0.2, -0.1, 0.15, 0.1])
    q_rest = Q0 + 0.8 * np.linalg.svd(r.fk_jacobian(Q0, "body")[1])[2][-1]
    plain = qprr.ik(r, target, start, variant=variant, tol=1e-10)
    pref = qprr.ik(r, target, start, variant=variant, tol=1e-10,
                   secondary=qprr.Posture(q_rest, gain=0.5))
    for q in (plain, pref):
        p_err, r_err = qprr.lie.pose_error(r.fk(q), target)
        assert p_err < 1e-10 and r_err < 1e-10
    assert np.linalg.norm(pref - q_rest) < np.linalg.norm(plain - q_rest)


@pytest.mark.parametrize("backend", sorted(qprr.installed_backends()))
@hsettings(4)
@given(name=st.sampled_from(["panda", "ur5e", "planar3r"]), seed=st.integers(0, 2**31 - 1))
def test_posture_preference_on_the_shipped_robots(backend: str, name: str, seed: int) -> None:
    """Every backend, every variant on the shipped robots: the lstsq reference of the
    preference z = q_home − q, to the backend's own tolerance."""
    r = robot(name)
    rng = np.random.default_rng(seed)
    q = r.random_configuration(rng, margin=0.2)
    _, J = r.fk_jacobian(q, "body")
    xi = J @ rng.normal(size=r.n) if r.n < 6 else rng.normal(size=6) * 0.2
    z = qprr.Posture(r.home)(0.0, q)
    for v in variants(r.n):
        sol = qprr.solve(J, xi, v, qdot_pref=z, solver=backend)
        ref = reference(v, J, xi, z)
        rel = 1e-8 if backend in EXACT_BACKENDS else 1e-6
        assert np.abs(sol.qdot - ref).max() <= 10 * rel * max(1.0, np.abs(ref).max())


def test_waypoint_ik_with_a_posture_meets_the_tolerance_at_every_waypoint() -> None:
    r = robot("panda")
    path = _line(r, Q0, 0.05)
    q_rest = Q0 + 0.8 * np.linalg.svd(r.fk_jacobian(Q0, "body")[1])[2][-1]
    start = Q0 + 0.05
    plain = qprr.waypoint_ik(r, path, start, qprr.MoorePenrose(), dt=0.01)
    pref = qprr.waypoint_ik(r, path, start, qprr.MoorePenrose(), dt=0.01,
                            secondary=qprr.Posture(q_rest, gain=0.5))
    assert pref.position_error.max() < 1e-9 and pref.rotation_error.max() < 1e-9
    assert np.linalg.norm(pref.q[0] - q_rest) < np.linalg.norm(plain.q[0] - q_rest)
    # the stored rates differ only in the null space: the same task rates J θ̇
    for k in range(len(pref)):
        _, J = r.fk_jacobian(pref.q[k], "body")
        _, J0 = r.fk_jacobian(plain.q[k], "body")
        np.testing.assert_allclose(J @ pref.qdot[k], J0 @ plain.qdot[k], atol=1e-9)
