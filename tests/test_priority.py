"""Strict task priority (issue 10, feature 2): qprr.solve_priority and resolved_rate_priority.

References never call qprr: the recursive closed form of Siciliano & Slotine is written out
here with scipy's pseudo-inverse (projectors P_k, damped inverse in the updates), the
lexicographic optimum with bounds comes from scipy ``lsq_linear`` (BVLS: level 1 exactly,
level 2 with the level-1 rows as a large penalty), and the null-space reference from numpy
``lstsq`` on an orthonormal null-space basis (scipy ``null_space``).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from helpers import hsettings, raises_input, robot
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

import qprr
from qprr.backends import EXACT_BACKENDS
from qprr.priority import task_residuals

INF = np.inf


def reference_recursion(tasks, rho=0.0, W=None, rcond=1e-6):
    """θ̇_k = θ̇_{k−1} + (J_kP_{k−1})^†(ξ_k − J_kθ̇_{k−1}), P_k = P_{k−1} − (J_kP)^+(J_kP), with
    (·)^† damped (ρ > 0) or the pseudo-inverse; W = LLᵀ through y = Lᵀθ̇."""
    n = tasks[0][0].shape[1]
    L = np.eye(n) if W is None else np.linalg.cholesky(W)
    Linv_t = np.linalg.inv(L).T
    y, P = np.zeros(n), np.eye(n)
    for J, xi in tasks:
        Jw = J @ Linv_t
        M = Jw @ P
        cut = rcond * np.linalg.norm(Jw, 2)
        pinv = scipy.linalg.pinv(M, atol=cut, rtol=0.0)
        inv = pinv if rho == 0.0 else M.T @ np.linalg.inv(M @ M.T + rho**2 * np.eye(len(M)))
        y = y + inv @ (xi - Jw @ y)
        P = P - pinv @ M
    return Linv_t @ y


def reference_nullspace(tasks):
    """Moore–Penrose hierarchy by lstsq on an orthonormal null-space basis N of the rows above:
    θ̇ ← θ̇ + N·lstsq(J_kN, ξ_k − J_kθ̇) (minimum norm), N ← N·null(J_kN)."""
    n = tasks[0][0].shape[1]
    x, N = np.zeros(n), np.eye(n)
    for J, xi in tasks:
        if N.shape[1] == 0:
            break
        z = np.linalg.lstsq(J @ N, xi - J @ x, rcond=1e-10)[0]
        x = x + N @ z
        N = N @ scipy.linalg.null_space(J @ N, rcond=1e-10)
    return x


def level_reference(J1, xi1, J2, xi2, lb, ub, rho=0.0, w=1e6):
    """(θ̇*_1, ‖J_1θ̇*_1 − ξ_1‖, f_2*) of the lexicographic optimum within the box by scipy
    lsq_linear: level 1 exactly, level 2 — f_2 = ‖J_2θ̇ − ξ_2‖² + ρ²‖θ̇‖² — with J_1θ̇ = J_1θ̇*_1
    as the penalty w‖J_1θ̇ − J_1θ̇*_1‖, the better of BVLS and TRF (BVLS alone stops short on
    some degenerate faces)."""
    n = J1.shape[1]
    damp = [rho * np.eye(n)] if rho else []
    zeros = [np.zeros(n)] if rho else []
    a = lsq_linear(np.vstack([J1, *damp]), np.concatenate([xi1, *zeros]), bounds=(lb, ub),
                   method="bvls", tol=1e-14).x
    C = np.vstack([w * J1, J2, *damp])
    d = np.concatenate([w * J1 @ a, xi2, *zeros])
    f2 = []
    for method in ("bvls", "trf"):
        b = lsq_linear(C, d, bounds=(lb, ub), method=method, tol=1e-14, max_iter=10000).x
        f2.append(level2_objective(J2, xi2, rho, b))
    return a, float(np.linalg.norm(J1 @ a - xi1)), min(f2)


def level2_objective(J2, xi2, rho, x):
    """‖J_2θ̇ − ξ_2‖² + ρ²‖θ̇‖²."""
    return float(np.sum((J2 @ x - xi2) ** 2) + rho**2 * x @ x)


@st.composite
def hierarchies(draw, levels=None):
    """2–3 levels (or ``levels``) of random tasks on n = 4..8 joints (m_k = 1..4 rows each)."""
    levels = st.integers(2, 3) if levels is None else levels
    n = draw(st.integers(4, 8))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    tasks = []
    for _ in range(draw(levels)):
        m = int(rng.integers(1, 5))
        tasks.append((rng.normal(size=(m, n)), rng.normal(size=m)))
    return tasks


# --- without bounds: the recursive closed form --------------------------------------------


@given(hierarchies(), st.sampled_from([0.0, 0.05, 0.5]))
@hsettings(25)
def test_matches_recursive_closed_form(tasks, rho):
    variant = qprr.MoorePenrose() if rho == 0.0 else qprr.Damped(rho=rho)
    sol = qprr.solve_priority(tasks, variant)
    ref = reference_recursion(tasks, rho=rho)
    scale = max(1.0, np.abs(ref).max())
    assert np.abs(sol.qdot - ref).max() <= 1e-9 * scale
    assert np.abs(sol.closed_form - ref).max() <= 1e-9 * scale
    assert sol.n_active == 0 and sol.deviation <= sol.tolerance
    for (J, xi), r in zip(tasks, sol.residuals, strict=True):
        assert r == pytest.approx(np.linalg.norm(J @ sol.qdot - xi), abs=1e-12)


@given(hierarchies())
@hsettings(15)
def test_moore_penrose_matches_nullspace_lstsq(tasks):
    sol = qprr.solve_priority(tasks)
    ref = reference_nullspace(tasks)
    assert np.abs(sol.qdot - ref).max() <= 1e-9 * max(1.0, np.abs(ref).max())


@given(hierarchies(), st.sampled_from([0.0, 0.3]))
@hsettings(12)
def test_weighted_matches_recursion_in_the_weighted_coordinates(tasks, rho):
    n = tasks[0][0].shape[1]
    W = np.diag(np.linspace(0.5, 3.0, n))
    variant = qprr.Weighted(W=W) if rho == 0.0 else qprr.DampedWeighted(W=W, rho=rho)
    sol = qprr.solve_priority(tasks, variant)
    ref = reference_recursion(tasks, rho=rho, W=W)
    assert np.abs(sol.qdot - ref).max() <= 1e-9 * max(1.0, np.abs(ref).max())


def test_panda_position_orientation_posture_closed_form():
    panda = robot("panda")
    q = panda.home + 0.1
    g, J = panda.fk_jacobian(q, "body")
    R = g[:3, :3]
    tasks = [(R @ J[:3], np.array([0.1, 0.0, -0.05])), (R @ J[3:], np.array([0.0, 0.0, 0.8])),
             (np.eye(7), 0.5 * (panda.home - q))]
    for variant, rho in ((qprr.MoorePenrose(), 0.0), (qprr.Damped(rho=0.05), 0.05)):
        sol = qprr.solve_priority(tasks, variant)
        ref = reference_recursion(tasks, rho=rho)
        assert np.abs(sol.qdot - ref).max() <= 1e-9 * max(1.0, np.abs(ref).max())
        assert sol.forms == (("eq", "eq", "eq") if rho == 0.0 else ("ls", "ls", "ls"))
        if rho == 0.0:  # 6 rows on 7 joints: position and orientation met exactly
            assert sol.residuals[0] < 1e-12 and sol.residuals[1] < 1e-12


# --- a lower level never disturbs a higher one ---------------------------------------------


@pytest.mark.parametrize("variant", [qprr.MoorePenrose(), qprr.Damped(rho=0.1)],
                         ids=["moore_penrose", "damped"])
@pytest.mark.parametrize("qdot_max", [None, 0.4], ids=["no-box", "box"])
def test_conflicting_level_leaves_higher_level_unchanged(variant, qdot_max):
    rng = np.random.default_rng(7)
    n = 6
    J1 = rng.normal(size=(3, n))
    xi1 = rng.normal(size=3)
    # level 2 asks the opposite of level 1 on two of its rows, and more on three others
    J2 = np.vstack([J1[:2], rng.normal(size=(3, n))])
    xi2 = np.concatenate([-10.0 * xi1[:2], rng.normal(size=3)])
    limits = None if qdot_max is None else qprr.JointLimits(
        np.full(n, -INF), np.full(n, INF), np.full(n, qdot_max))
    alone = qprr.solve_priority([(J1, xi1)], variant, limits=limits)
    both = qprr.solve_priority([(J1, xi1), (J2, xi2)], variant, limits=limits)
    assert np.abs(J1 @ both.qdot - J1 @ alone.qdot).max() <= 1e-9
    assert abs(both.residuals[0] - alone.residuals[0]) <= 1e-9
    assert both.residuals[1] > 1.0  # the conflict is real: level 2 gives way


# --- with bounds: the lexicographic optimum (scipy lsq_linear) -----------------------------


@given(hierarchies(levels=st.just(2)), st.sampled_from([0.0, 0.1]),
       st.floats(0.05, 0.6))
@hsettings(25)
def test_with_bounds_matches_lexicographic_lsq_linear(tasks, rho, qdot_max):
    (J1, xi1), (J2, xi2) = tasks
    n = J1.shape[1]
    lb, ub = np.full(n, -qdot_max), np.full(n, qdot_max)
    limits = qprr.JointLimits(np.full(n, -INF), np.full(n, INF), ub)
    variant = qprr.MoorePenrose() if rho == 0.0 else qprr.Damped(rho=rho)
    sol = qprr.solve_priority(tasks, variant, limits=limits)
    assert (sol.qdot >= lb - 1e-9).all() and (sol.qdot <= ub + 1e-9).all()
    x1, r1, f2 = level_reference(J1, xi1, J2, xi2, lb, ub, rho)
    assert sol.residuals[0] == pytest.approx(r1, abs=1e-8)
    if rho:  # strictly convex level 1: θ̇*_1 itself is unique
        assert np.abs(sol.levels[0].qdot - x1).max() <= 1e-7
    # level 2's optimum (the penalty reference keeps level 1 to about 1e-9)
    assert level2_objective(J2, xi2, rho, sol.qdot) == pytest.approx(f2, rel=1e-5, abs=1e-8)


def test_undamped_level_the_box_blocks_is_least_squares_then_least_norm():
    rng = np.random.default_rng(3)
    n = 7
    tasks = [(rng.normal(size=(2, n)), rng.normal(size=2)),
             (rng.normal(size=(2, n)), 5.0 * rng.normal(size=2))]
    lb, ub = np.full(n, -0.3), np.full(n, 0.3)
    limits = qprr.JointLimits(np.full(n, -INF), np.full(n, INF), ub)
    sol = qprr.solve_priority(tasks, limits=limits)
    assert sol.forms[-1] == "ls"  # the box keeps level 2 from its twist
    (J1, xi1), (J2, xi2) = tasks
    _, r1, f2 = level_reference(J1, xi1, J2, xi2, lb, ub)
    assert sol.residuals[0] == pytest.approx(r1, abs=1e-8)
    assert sol.residuals[1] ** 2 == pytest.approx(f2, rel=1e-5)
    # among the θ̇ with both levels' task values, the least-norm one: KKT of min ½‖θ̇‖² s.t.
    # Aθ̇ = Aθ̇*, box — θ̇ = Aᵀλ + μ, μ ≥ 0 at lower bounds, ≤ 0 at upper (BVLS on λ, μ)
    A = np.vstack([J1, J2])
    x = sol.qdot
    at_lo, at_hi = x <= lb + 1e-9, x >= ub - 1e-9
    act = np.flatnonzero(at_lo | at_hi)
    K = np.hstack([A.T, np.eye(n)[:, act]])
    lo = np.concatenate([np.full(len(A), -INF), np.where(at_lo[act], 0.0, -INF)])
    hi = np.concatenate([np.full(len(A), INF), np.where(at_lo[act], INF, 0.0)])
    m = lsq_linear(K, x, bounds=(lo, hi), method="bvls", tol=1e-14).x
    assert np.abs(K @ m - x).max() <= 1e-8


# --- every backend that can express it ------------------------------------------------------


@pytest.mark.parametrize("name", qprr.installed_backends())
def test_every_backend_damped_with_bounds(name):
    rng = np.random.default_rng(11)
    n = 7
    tasks = [(rng.normal(size=(3, n)), rng.normal(size=3)),
             (rng.normal(size=(3, n)), rng.normal(size=3)), (np.eye(n), rng.normal(size=n))]
    for qd in (INF, 0.3):
        limits = qprr.JointLimits(np.full(n, -INF), np.full(n, INF), np.full(n, qd))
        sol = qprr.solve_priority(tasks, qprr.Damped(rho=0.1), limits=limits, solver=name,
                                  fallback=False)
        exact = qprr.solve_priority(tasks, qprr.Damped(rho=0.1), limits=limits, solver="daqp")
        tol = 1e-8 if name in EXACT_BACKENDS else 1e-5
        assert np.abs(sol.qdot - exact.qdot).max() <= tol * max(1.0, np.abs(exact.qdot).max())


@pytest.mark.parametrize("name", qprr.installed_backends())
def test_every_backend_moore_penrose_with_a_blocking_box(name):
    rng = np.random.default_rng(15)  # the box blocks levels 1-3: least-squares stages
    n = 7
    tasks = [(rng.normal(size=(3, n)), rng.normal(size=3)),
             (rng.normal(size=(3, n)), rng.normal(size=3)), (np.eye(n), rng.normal(size=n))]
    limits = qprr.JointLimits(np.full(n, -INF), np.full(n, INF), np.full(n, 0.3))
    sol = qprr.solve_priority(tasks, limits=limits, solver=name)
    exact = qprr.solve_priority(tasks, limits=limits, solver="daqp")
    assert "ls" in sol.forms
    tol = 1e-8 if name in EXACT_BACKENDS else 1e-5
    assert np.abs(sol.qdot - exact.qdot).max() <= tol * max(1.0, np.abs(exact.qdot).max())


@pytest.mark.parametrize("name", qprr.installed_backends())
def test_every_backend_moore_penrose_without_bounds(name):
    rng = np.random.default_rng(12)
    tasks = [(rng.normal(size=(3, 7)), rng.normal(size=3)), (np.eye(7), rng.normal(size=7))]
    sol = qprr.solve_priority(tasks, solver=name, fallback=False)
    ref = reference_recursion(tasks)
    tol = 1e-8 if name in EXACT_BACKENDS else 1e-5
    assert np.abs(sol.qdot - ref).max() <= tol * max(1.0, np.abs(ref).max())


# --- along a trajectory --------------------------------------------------------------------


def panda_line(duration=0.6):
    panda = robot("panda")
    g0 = panda.fk(panda.home)
    g1 = g0.copy()
    g1[:3, 3] += [0.0, 0.1, 0.0]
    g1[:3, :3] = qprr.lie.rotation_exp(np.array([0.0, 0.0, 0.8])) @ g0[:3, :3]
    return panda, qprr.StraightLine(g0, g1, duration=duration)


def test_panda_keeps_position_while_orientation_and_posture_give_way():
    panda, path = panda_line()
    tasks = [qprr.PositionTask(path, gain=10.0), qprr.OrientationTask(path, gain=10.0),
             qprr.PostureTask(panda.home, gain=2.0)]
    base = qprr.JointLimits.from_robot(panda)
    limits = qprr.JointLimits(base.q_min, base.q_max, 0.3 * base.qdot_max)
    traj = qprr.resolved_rate_priority(panda, tasks, panda.home, dt=0.02, limits=limits)
    res = task_residuals(panda, tasks, traj)
    assert res[:, 0].max() <= 1e-9  # level 1 met at every sample
    assert res[:, 1].max() > 1e-2  # orientation gave way to the velocity limits
    single = qprr.resolved_rate(panda, path, panda.home, qprr.Damped(rho=0.05), dt=0.02,
                                limits=limits, gain=10.0)
    # the single pose task spreads the error over position; the hierarchy does not
    assert traj.position_error.max() < 0.1 * single.position_error.max()
    assert traj.rotation_error.max() > single.rotation_error.max()
    assert np.all(traj.qdot <= limits.qdot_max + 1e-9)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_plan_without_limits_is_the_stacked_pose_task(integrator):
    panda, path = panda_line(0.4)
    tasks = [qprr.PositionTask(path, gain=2.0), qprr.OrientationTask(path, gain=2.0)]
    traj = qprr.resolved_rate_priority(panda, tasks, panda.home, dt=0.02, integrator=integrator)
    # 6 rows on 7 joints, nothing binds: both levels are met, and the rates are the
    # Moore–Penrose rates of the two stacked (lstsq on [R J_v; R J_ω])
    for t, q, qdot in zip(traj.t, traj.q, traj.qdot, strict=True):
        g, J = panda.fk_jacobian(q, "body")
        rows = [task.evaluate(float(t), q, g, J) for task in tasks]
        J6 = np.vstack([r[0] for r in rows])
        xi6 = np.concatenate([r[1] for r in rows])
        ref = np.linalg.lstsq(J6, xi6, rcond=None)[0]
        assert np.abs(qdot - ref).max() <= 1e-9 * max(1.0, np.abs(ref).max())
    assert traj.position_error.max() < (5e-3 if integrator == "euler" else 1e-5)


# --- bad input ------------------------------------------------------------------------------


def test_bad_input_is_a_typed_error():
    J, xi = np.ones((2, 3)), np.ones(2)
    raises_input("tasks", qprr.solve_priority, [])
    raises_input("tasks", qprr.solve_priority, (J, xi))  # a pair, not a list of pairs
    raises_input("tasks", qprr.solve_priority, [(J, xi), (np.ones((2, 4)), xi)])
    raises_input("tasks[1] xi", qprr.solve_priority, [(J, xi), (J, np.ones(3))])
    raises_input("tasks[0] J", qprr.solve_priority, [(np.full((2, 3), np.nan), xi)])
    raises_input("variant", qprr.solve_priority, [(J, xi)], "damped")
    raises_input("cross_check", qprr.solve_priority, [(J, xi)], cross_check="maybe")
    raises_input("rcond", qprr.solve_priority, [(J, xi)], rcond=-1.0)
    panda, _ = panda_line()
    raises_input("tasks", qprr.resolved_rate_priority, panda, [(J, xi)], panda.home, dt=0.1)
    raises_input("q_rest", qprr.resolved_rate_priority, panda, [qprr.PostureTask(np.zeros(3))],
                 panda.home, dt=0.1, duration=0.2)
    raises_input("duration", qprr.resolved_rate_priority, panda,
                 [qprr.PostureTask(panda.home)], panda.home, dt=0.1)
    raises_input("path", qprr.PositionTask, "line")


def test_repr_is_short():
    sol = qprr.solve_priority([(np.eye(3), np.ones(3))])
    text = repr(sol)
    assert text.startswith("PrioritySolution(levels=1, n=3") and len(text) < 160


def test_compare_includes_the_priority_problem():
    from qprr.compare import CompareConfig
    from qprr.compare.priority import priority_rows, wanted

    config = CompareConfig(solvers=("daqp",), levels=("default",), trajectory=False,
                           only=("panda/priority/",))
    assert wanted(config) and not wanted(CompareConfig(only=("panda/random/0",)))
    rows = priority_rows("daqp", config)
    assert {(r["variant"], r["limits"]) for r in rows} == {
        ("moore_penrose", "none"), ("moore_penrose", "tight_velocity"), ("damped", "none"),
        ("damped", "tight_velocity")}
    for r in rows:
        assert r["record"] == "priority" and r["status"] == "solved" and r["cross_check"] == "pass"
        assert r["error_reference"] <= 1e-8
        if r["limits"] == "none":
            assert r["error_closed_form"] <= 1e-9


def test_a_kept_hierarchy_gives_the_answers_of_fresh_solves():
    # one Hierarchy along many calls remembers which levels the box blocked: same answers
    from qprr.backends import resolve
    from qprr.priority import Hierarchy

    rng = np.random.default_rng(5)
    n = 7
    kept = Hierarchy(qprr.MoorePenrose(), [], resolve("daqp"), n)
    lb, ub = np.full(n, -0.4), np.full(n, 0.4)
    limits = qprr.JointLimits(np.full(n, -INF), np.full(n, INF), ub)
    for scale in (0.1, 3.0, 3.0, 0.1, 0.1, 3.0):  # the box binds at the large twists only
        tasks = [(rng.normal(size=(3, n)), scale * rng.normal(size=3)),
                 (rng.normal(size=(3, n)), scale * rng.normal(size=3))]
        fresh = qprr.solve_priority(tasks, limits=limits)
        again = kept.solve(tasks, lb, ub)
        assert np.abs(again.qdot - fresh.qdot).max() <= 1e-9
        assert np.abs(again.residuals - fresh.residuals).max() <= 1e-9


def test_qp_with_rows_stacks_the_hierarchy_rows_above_the_variants_own():
    J, xi = np.array([[1.0, 2.0, 0.0]]), np.array([0.5])
    qp = qprr.MoorePenrose().qp(J, xi)  # fat J: P = I, A = J, b = ξ
    A, b = np.array([[0.0, 0.0, 1.0]]), np.array([0.2])
    both = qp.with_rows(A, b)
    assert np.array_equal(both.A, np.vstack([A, J])) and np.array_equal(both.b, [0.2, 0.5])
    assert qp.with_rows(np.zeros((0, 3)), np.zeros(0)) is qp
    damped = qprr.Damped(rho=0.1).qp(J, xi).with_rows(A, b)  # no rows of its own
    assert np.array_equal(damped.A, A) and np.array_equal(damped.b, b)


@given(hierarchies(), st.sampled_from([0.0, 0.1]), st.floats(0.05, 0.6))
@hsettings(20)
def test_no_level_disturbs_the_levels_above_it(tasks, rho, qdot_max):
    n = tasks[0][0].shape[1]
    limits = qprr.JointLimits(np.full(n, -INF), np.full(n, INF), np.full(n, qdot_max))
    variant = qprr.MoorePenrose() if rho == 0.0 else qprr.Damped(rho=rho)
    full = qprr.solve_priority(tasks, variant, limits=limits)
    for k in range(1, len(tasks)):
        upper = qprr.solve_priority(tasks[:k], variant, limits=limits)
        for J, _ in tasks[:k]:  # every level above k keeps its task value
            assert np.abs(J @ full.qdot - J @ upper.qdot).max() <= 1e-9
        assert np.abs(full.residuals[:k] - upper.residuals).max() <= 1e-9


def test_ur5e_pose_levels_leave_the_posture_nothing():
    ur5e = robot("ur5e")
    q = np.array([0.3, -1.3, 1.6, -1.8, 0.9, 0.4])
    g, J = ur5e.fk_jacobian(q, "body")
    R = g[:3, :3]
    tasks = [(R @ J[:3], np.array([0.05, 0.0, 0.0])), (R @ J[3:], np.array([0.0, 0.1, 0.0])),
             (np.eye(6), -q)]
    sol = qprr.solve_priority(tasks)
    assert sol.forms == ("eq", "eq", "fixed")  # 6 joints, 6 rows: the posture cannot act
    full = np.linalg.solve(np.vstack([R @ J[:3], R @ J[3:]]), np.array([0.05, 0, 0, 0, 0.1, 0]))
    assert np.abs(sol.qdot - full).max() <= 1e-9 * max(1.0, np.abs(full).max())
    assert sol.residuals[2] == pytest.approx(np.linalg.norm(sol.qdot + q))


@pytest.mark.parametrize("threshold", [0.05, 5.0], ids=["undamped-here", "damped-here"])
def test_adaptive_damping_levels_follow_their_own_rho(threshold):
    # AdaptiveDamped's ρ(J_k) is 0 where σ_min(J_k) ≥ threshold: that level is then the
    # Moore–Penrose one; below it the damped one — each level with the ρ of its own J_k
    rng = np.random.default_rng(8)
    tasks = [(rng.normal(size=(3, 7)), rng.normal(size=3)), (np.eye(7), rng.normal(size=7))]
    variant = qprr.AdaptiveDamped(rho_max=0.1, threshold=threshold)
    sol = qprr.solve_priority(tasks, variant)
    n = 7
    y, P = np.zeros(n), np.eye(n)
    for J, xi in tasks:
        rho = variant.damping(J)
        M = J @ P
        pinv = scipy.linalg.pinv(M, atol=1e-9 * np.linalg.norm(J, 2), rtol=0.0)
        inv = pinv if rho == 0.0 else M.T @ np.linalg.inv(M @ M.T + rho**2 * np.eye(len(M)))
        y, P = y + inv @ (xi - J @ y), P - pinv @ M
    assert np.abs(sol.qdot - y).max() <= 1e-9 * max(1.0, np.abs(y).max())
