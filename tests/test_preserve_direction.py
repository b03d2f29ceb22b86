"""preserve_direction=True: Jθ̇ = αξ with the largest α ∈ [0, 1] the bounds allow, then the
least-norm θ̇ — against pinv where nothing binds, the per-joint ratio on a square J, and
scipy's linprog for the maximality of α (no feasible larger α), independently of qprr's LP."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import hsettings, raises_input, robot
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import linprog
from variant_helpers import random_jacobian, random_spd

import qprr
from qprr.backends import EXACT_BACKENDS
from qprr.direction import MARGIN

BACKENDS = qprr.installed_backends()


def feasible(J: np.ndarray, b: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> bool:
    """Is {θ̇ : Jθ̇ = b, lb ≤ θ̇ ≤ ub} non-empty? (linprog's dual simplex, a zero objective,
    feasibility to 1e-10: its default 1e-7 would accept a slightly larger α)."""
    res = linprog(np.zeros(J.shape[1]), A_eq=J, b_eq=b, bounds=list(zip(lb, ub, strict=True)),
                  method="highs-ds", options={"primal_feasibility_tolerance": 1e-10})
    return bool(res.status == 0)


def box(n: int, ub: np.ndarray) -> qprr.JointLimits:
    """Velocity limits ±ub (position limits far away: dt = 1 s leaves them inactive)."""
    return qprr.JointLimits(-np.full(n, 1e3), np.full(n, 1e3), ub)


def solve(J: np.ndarray, xi: np.ndarray, ub: np.ndarray, variant: qprr.Variant | None = None,
          solver: str | None = None) -> qprr.Solution:
    return qprr.solve(J, xi, variant or qprr.MoorePenrose(), limits=box(J.shape[1], ub),
                      q=np.zeros(J.shape[1]), dt=1.0, solver=solver, preserve_direction=True)


def assert_direction_and_maximal(J: np.ndarray, xi: np.ndarray, ub: np.ndarray,
                                 sol: qprr.Solution) -> None:
    alpha = sol.scale
    assert 0.0 <= alpha <= 1.0
    scale = max(1.0, float(np.abs(xi).max()))
    assert np.abs(J @ sol.qdot - alpha * xi).max() <= 1e-9 * scale  # Jθ̇ ∥ ξ
    assert (np.abs(sol.qdot) <= ub * (1 + 1e-9)).all()
    if alpha < 1.0:  # maximal: a larger α (by a little more than the margin) is infeasible
        assert not feasible(J, min(1.0, alpha * (1 + 1e-6) + 1e-12) * xi, -ub, ub)
        assert feasible(J, alpha * xi, -ub, ub)
    assert sol.residual == pytest.approx(np.linalg.norm(J @ sol.qdot - xi), rel=1e-12)


@hsettings(25)
@given(seed=st.integers(0, 2**31 - 1), shape=st.sampled_from([(6, 7), (3, 5), (6, 6), (2, 7)]),
       fraction=st.floats(0.05, 1.5), weighted=st.booleans())
def test_random_problems(seed: int, shape: tuple[int, int], fraction: float,
                         weighted: bool) -> None:
    rng = np.random.default_rng(seed)
    m, n = shape
    J, xi = random_jacobian(rng, m, n), rng.standard_normal(m)
    x0 = np.linalg.pinv(J) @ xi
    ub = fraction * np.abs(x0).max() * rng.uniform(0.5, 1.5, n)
    variant = qprr.Weighted(W=random_spd(rng, n)) if weighted else qprr.MoorePenrose()
    sol = solve(J, xi, ub, variant)
    assert_direction_and_maximal(J, xi, ub, sol)
    if (np.abs(variant.closed_form(J, xi)) <= ub).all():  # nothing binds: the closed form
        assert sol.scale == 1.0 and sol.n_active == 0
        np.testing.assert_allclose(sol.qdot, variant.closed_form(J, xi), rtol=0, atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_every_backend_on_a_binding_and_a_free_problem(backend: str) -> None:
    rng = np.random.default_rng(7)
    J, xi = random_jacobian(rng, 6, 7), rng.standard_normal(6)
    x0 = np.linalg.pinv(J) @ xi
    tol = 1e-9 if backend in EXACT_BACKENDS else 1e-6
    free = solve(J, xi, 2.0 * np.abs(x0).max() * np.ones(7), solver=backend)
    assert free.scale == 1.0
    assert np.abs(free.qdot - x0).max() <= tol * max(1.0, np.abs(x0).max())
    ub = 0.3 * np.abs(x0).max() * np.ones(7)
    sol = solve(J, xi, ub, solver=backend)
    assert sol.scale < 1.0 and sol.n_active >= 1
    ref = solve(J, xi, ub, solver="daqp")
    assert sol.scale == ref.scale  # one LP, whatever the QP backend
    assert np.abs(sol.qdot - ref.qdot).max() <= 1e3 * tol * max(1.0, np.abs(x0).max())
    assert np.abs(J @ sol.qdot - sol.scale * xi).max() <= 1e3 * tol


def test_square_jacobian_alpha_is_the_smallest_joint_ratio() -> None:
    """J square: θ̇ = αJ⁻¹ξ, so α* = min_j ub_j/|(J⁻¹ξ)_j| (capped at 1)."""
    r = robot("ur5e")
    rng = np.random.default_rng(8)
    q = np.array([0.3, -1.2, 1.4, -1.6, 0.9, 0.2])
    J = r.fk_jacobian(q)[1]
    xi = rng.standard_normal(6)
    x0 = np.linalg.solve(J, xi)
    ub = np.abs(x0) * rng.uniform(0.3, 1.2, 6)
    sol = solve(J, xi, ub)
    expected = min(1.0, float(np.min(ub / np.abs(x0))))
    assert expected < 1.0
    assert sol.scale == pytest.approx(expected * (1 - MARGIN), rel=1e-11)
    np.testing.assert_allclose(sol.qdot, sol.scale * x0, rtol=1e-9, atol=1e-12)


def test_redundancy_keeps_full_speed_when_the_null_space_can() -> None:
    """A fat J whose pinv answer breaks one bound, yet Jθ̇ = ξ is feasible in the box: α = 1,
    θ̇ is Moore–Penrose's constrained least-norm answer (its QP with the box)."""
    rng = np.random.default_rng(9)
    J, xi = random_jacobian(rng, 6, 7), rng.standard_normal(6)
    x0 = np.linalg.pinv(J) @ xi
    ub = np.full(7, 10 * np.abs(x0).max())
    j = int(np.argmax(np.abs(x0)))
    ub[j] = 0.9 * abs(x0[j])
    assert feasible(J, xi, -ub, ub)
    sol = solve(J, xi, ub)
    plain = qprr.solve(J, xi, qprr.MoorePenrose(), limits=box(7, ub), q=np.zeros(7), dt=1.0)
    assert sol.scale == 1.0
    np.testing.assert_allclose(sol.qdot, plain.qdot, atol=1e-12)


def test_scale_is_one_on_every_other_solution() -> None:
    rng = np.random.default_rng(10)
    J, xi = rng.standard_normal((6, 7)), rng.standard_normal(6)
    for v in (qprr.MoorePenrose(), qprr.Damped(), qprr.AdaptiveDamped(0.05, 0.1)):
        assert qprr.solve(J, xi, v).scale == 1.0
    assert qprr.solve(J, xi, qprr.MoorePenrose(), preserve_direction=True).scale == 1.0


def test_defined_only_for_moore_penrose_and_weighted_on_square_or_fat_j() -> None:
    rng = np.random.default_rng(11)
    J, xi = rng.standard_normal((6, 7)), rng.standard_normal(6)
    for v in (qprr.Damped(), qprr.DampedWeighted(W=np.ones(7)), qprr.AdaptiveDamped(0.05, 0.1)):
        err = raises_input("preserve_direction", qprr.solve, J, xi, v, preserve_direction=True)
        assert "MoorePenrose and Weighted" in str(err)
    raises_input("preserve_direction", qprr.solve, rng.standard_normal((6, 3)),
                 xi, qprr.MoorePenrose(), preserve_direction=True)
    raises_input("preserve_direction", qprr.Stepper, robot("planar3r"), qprr.MoorePenrose(),
                 preserve_direction=True)
    raises_input("preserve_direction", qprr.Stepper, robot("panda"), qprr.Damped(),
                 preserve_direction=True)
    raises_input("preserve_direction", qprr.solve, J, xi, qprr.MoorePenrose(),
                 preserve_direction="yes")


def test_zero_outside_the_box_is_infeasible() -> None:
    """A position limit that forces motion (θ̇ = 0 not in the box) and no direction that
    meets it: InfeasibleError."""
    J = np.eye(2)
    limits = qprr.JointLimits([0.0, -1.0], [1.0, 1.0], None, gain=1.0)
    with pytest.raises(qprr.InfeasibleError):
        qprr.solve(J, np.array([0.0, 1.0]), qprr.MoorePenrose(), limits=limits,
                   q=np.array([-0.5, 0.0]), dt=1.0, preserve_direction=True)


def panda_line() -> tuple[qprr.Robot, qprr.StraightLine, qprr.JointLimits]:
    r = robot("panda")
    g0 = r.fk(r.home)
    g1 = g0.copy()
    g1[:3, 3] += [0.25, -0.2, -0.15]
    limits = qprr.JointLimits(r.q_min, r.q_max, 0.3 * r.qdot_max)
    return r, qprr.StraightLine(g0, g1, duration=0.4), limits


def test_stepper_run_and_step_keep_the_direction() -> None:
    r, path, limits = panda_line()
    xi = path.sample(0.02).twists("log", "body")
    stepper = qprr.Stepper(r, qprr.MoorePenrose(), dt=0.02, limits=limits,
                           preserve_direction=True)
    q, sols = stepper.run(r.home, xi)
    assert sols.scale.min() < 0.9 and sols.scale.max() == 1.0
    for k in range(len(sols)):
        J = r.fk_jacobian(q[k])[1]
        assert np.abs(J @ sols.qdot[k] - sols.scale[k] * xi[k]).max() <= 1e-9
    q1, s1 = stepper.step(r.home, xi[0])
    np.testing.assert_allclose(q1, q[1], atol=1e-14)
    assert s1.scale == sols[0].scale


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_resolved_rate_stays_on_the_line(integrator: str) -> None:
    """Open loop, Euler on the body log twists of a line of fixed orientation: each step moves
    along the line (Jθ̇ ∥ ξ), so the arm stays on it (to the Euler drift of a curved joint
    path) while the plain damped QP with the same limits leaves it."""
    r, path, limits = panda_line()
    traj = qprr.resolved_rate(r, path, r.home, qprr.MoorePenrose(), dt=0.02, limits=limits,
                              integrator=integrator, preserve_direction=True)
    plain = qprr.resolved_rate(r, path, r.home, qprr.Damped(rho=1e-3), dt=0.02, limits=limits,
                               integrator=integrator)
    g0, g1 = path.pose(path.t_start), path.pose(path.t_end)
    axis = (g1[:3, 3] - g0[:3, 3]) / np.linalg.norm(g1[:3, 3] - g0[:3, 3])

    def off_line(tr: qprr.JointTrajectory) -> float:
        d = tr.pose[:, :3, 3] - g0[:3, 3]
        return float(np.linalg.norm(d - np.outer(d @ axis, axis), axis=1).max())

    assert off_line(traj) < 0.05 * off_line(plain)
    assert traj.position_error.max() > 1e-3  # it fell behind g*(t): it only slowed down


def test_compare_sweeps_it() -> None:
    """qprr compare: the equality-constrained variants also as the two-stage solve, in every
    limit mode with a box, matching the exact backend's certified closed form."""
    from qprr.compare import CompareConfig, run_comparison

    config = CompareConfig.quick(solvers=("daqp", "quadprog"), variants=("moore_penrose",),
                                 limits=("none", "tight_velocity"), levels=("accurate",),
                                 trajectory=False, priority=False)
    rows = run_comparison(config)
    kept = [r for r in rows if r["preserve_direction"]]
    assert kept and all(r["problem"].endswith("/preserve_direction") for r in kept)
    assert {r["limits"] for r in kept} == {"tight_velocity"}
    solved = [r for r in kept if r["status"] == "solved"]
    assert solved and all(0.0 <= r["scale"] <= 1.0 for r in solved)
    assert any(r["scale"] < 1.0 for r in solved)
    assert all(r["error_closed_form_rel"] <= 1e-8 for r in solved if r["expected"] == "feasible")
    assert all(r["scale"] == 1.0 and r["rho"] == 0.0 for r in rows
               if not r["preserve_direction"] and r["status"] == "solved")
