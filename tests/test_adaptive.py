"""AdaptiveDamped (ρ(J)² = ρ_max²(1 − σ_min²/ε²)₊) and Solution.rho, against NumPy/SciPy
references: the SVD for σ_min and the damping, pinv away from the threshold, the stacked
least squares near it, scipy's lsq_linear with bounds, and the gain bound of the guide."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import hsettings, raises_input, robot
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import lsq_linear
from variant_helpers import orthogonal, random_spd, sqrtm_spd

import qprr
from qprr.backends import EXACT_BACKENDS
from qprr.compare import CompareConfig, run_comparison
from qprr.variants import make

BACKENDS = qprr.installed_backends()


def with_sigmas(rng: np.random.Generator, m: int, n: int, s: np.ndarray) -> np.ndarray:
    """An m×n J with the singular values s (min(m, n) of them)."""
    r = min(m, n)
    return orthogonal(rng, m)[:, :r] @ np.diag(s) @ orthogonal(rng, n)[:, :r].T


def ref_rho(J: np.ndarray, rho_max: float, eps: float, W: np.ndarray | None = None) -> float:
    """ρ from numpy's SVD of J W^{-1/2} (the symmetric root, not qprr's Cholesky factor)."""
    A = J if W is None else J @ np.linalg.inv(sqrtm_spd(W))
    s = np.linalg.svd(A, compute_uv=False)[-1]
    return rho_max * math.sqrt(1.0 - (s / eps) ** 2) if s < eps else 0.0


def ref_damped(J: np.ndarray, xi: np.ndarray, rho: float, W: np.ndarray | None = None
               ) -> np.ndarray:
    """lstsq of [J; ρW^{1/2}] x = [ξ; 0], or pinv / the W-least-norm KKT at ρ = 0."""
    m, n = J.shape
    if rho == 0.0:
        if W is None or m >= n:
            return np.linalg.pinv(J) @ xi
        K = np.block([[W, J.T], [J, np.zeros((m, m))]])
        return np.linalg.solve(K, np.concatenate([np.zeros(n), xi]))[:n]
    S = np.eye(n) if W is None else sqrtm_spd(W)
    return np.linalg.lstsq(np.vstack([J, rho * S]), np.concatenate([xi, np.zeros(n)]),
                           rcond=None)[0]


# --- the damping --------------------------------------------------------------------------


@hsettings(25)
@given(seed=st.integers(0, 2**31 - 1), shape=st.sampled_from([(6, 7), (6, 6), (3, 5), (6, 3)]),
       weighted=st.booleans(), smin=st.floats(1e-6, 0.5))
def test_damping_is_the_formula_of_sigma_min(seed: int, shape: tuple[int, int], weighted: bool,
                                             smin: float) -> None:
    rng = np.random.default_rng(seed)
    m, n = shape
    s = np.sort(rng.uniform(0.3, 2.0, min(m, n)))[::-1]
    s[-1] = smin
    J = with_sigmas(rng, m, n, s)
    W = random_spd(rng, n) if weighted else None
    v = qprr.AdaptiveDamped(0.04, 0.1, W=W)
    expected = ref_rho(J, 0.04, 0.1, W)
    assert v.damping(J) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert v.damping_batch(np.stack([J, J]))[1] == pytest.approx(expected, rel=1e-9, abs=1e-12)


def test_damping_is_zero_at_and_above_the_threshold_and_rho_max_at_a_singularity() -> None:
    rng = np.random.default_rng(0)
    v = qprr.AdaptiveDamped(0.05, 0.1)
    for smin, rho in ((0.1, 0.0), (0.3, 0.0), (0.0, 0.05), (0.05, 0.05 * math.sqrt(0.75))):
        J = with_sigmas(rng, 6, 7, np.array([2.0, 1.5, 1.0, 0.8, 0.5, smin]))
        assert v.damping(J) == pytest.approx(rho, abs=1e-12)


# --- solve: closed forms and independent references ----------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("weighted", [False, True])
def test_solve_matches_pinv_away_and_damped_near_the_threshold(backend: str,
                                                               weighted: bool) -> None:
    rng = np.random.default_rng(1)
    tol = 1e-9 if backend in EXACT_BACKENDS else 1e-6
    for shape in ((6, 7), (6, 6), (6, 3)):
        m, n = shape
        W = random_spd(rng, n) if weighted else None
        v = qprr.AdaptiveDamped(0.05, 0.1, W=W)
        for smin in (0.5, 0.02):
            s = np.array([2.0, 1.5, 1.2, 1.0, 0.8, 0.6][:min(m, n)])
            s[-1] = smin
            J = with_sigmas(rng, m, n, s)
            if W is not None:  # σ_min of J W^{-1/2} is what decides: scale J for it
                J = J @ sqrtm_spd(W)
            xi = rng.standard_normal(m)
            sol = qprr.solve(J, xi, v, solver=backend)
            rho = ref_rho(J, 0.05, 0.1, W)
            assert (rho == 0.0) == (smin >= 0.1)
            assert sol.rho == pytest.approx(rho, rel=1e-12, abs=0.0)
            ref = ref_damped(J, xi, rho, W)
            assert np.abs(sol.qdot - ref).max() <= tol * max(1.0, np.abs(ref).max())


@pytest.mark.parametrize("backend", BACKENDS)
def test_with_an_active_bound_the_free_joints_use_the_same_rho(backend: str) -> None:
    """ρ > 0 with a bound: lsq_linear on [J; ρI] with the box (ρ from the full J); ρ = 0 on a
    square J: lsq_linear on J; ρ = 0 on a fat J: Moore–Penrose's QP with the same box."""
    rng = np.random.default_rng(2)
    tol = 1e-8 if backend in EXACT_BACKENDS else 1e-5
    v = qprr.AdaptiveDamped(0.05, 0.1)
    for shape, smin in (((6, 7), 0.03), ((6, 6), 0.03), ((6, 6), 0.4), ((6, 7), 0.4)):
        m, n = shape
        J = with_sigmas(rng, m, n, np.array([2.0, 1.5, 1.2, 1.0, 0.8, smin]))
        xi = rng.standard_normal(m)
        free = ref_damped(J, xi, ref_rho(J, 0.05, 0.1))
        ub = np.full(n, 10.0 * np.abs(free).max())
        j = int(np.argmax(np.abs(free)))
        ub[j] = 0.7 * abs(free[j])  # one joint bound: Jθ̇ = ξ stays feasible on a fat J
        limits = qprr.JointLimits(-np.full(n, 9.0), np.full(n, 9.0), ub)
        sol = qprr.solve(J, xi, v, limits=limits, q=np.zeros(n), dt=1.0, solver=backend)
        assert sol.n_active >= 1
        rho = ref_rho(J, 0.05, 0.1)
        if rho > 0.0 or m == n:
            ref = lsq_linear(np.vstack([J, rho * np.eye(n)]), np.concatenate([xi, np.zeros(n)]),
                             bounds=(-ub, ub), method="bvls", tol=1e-14).x
        else:
            ref = qprr.solve(J, xi, qprr.MoorePenrose(), limits=limits, q=np.zeros(n),
                             dt=1.0).qdot
        assert np.abs(sol.qdot - ref).max() <= tol * max(1.0, np.abs(ref).max())
        assert sol.rho == pytest.approx(rho, abs=1e-15)


def test_rho_on_every_solution() -> None:
    rng = np.random.default_rng(3)
    J, xi = rng.standard_normal((6, 7)), rng.standard_normal(6)
    assert qprr.solve(J, xi, qprr.MoorePenrose()).rho == 0.0
    assert qprr.solve(J, xi, qprr.Weighted(W=np.ones(7))).rho == 0.0
    assert qprr.solve(J, xi, qprr.Damped(rho=0.07)).rho == 0.07
    assert qprr.solve(J, xi, qprr.DampedWeighted(W=np.ones(7), rho=0.03)).rho == 0.03
    sol = qprr.solve(J, xi, qprr.MoorePenrose(), cross_check="off")
    assert sol.rho == 0.0 and sol.scale == 1.0


# --- the gain bound -------------------------------------------------------------------------


@hsettings(20)
@given(seed=st.integers(0, 2**31 - 1), eps=st.floats(0.01, 1.0), ratio=st.floats(0.05, 1.5),
       smin=st.floats(1e-4, 2.0), shape=st.sampled_from([(6, 7), (6, 6), (3, 5)]))
def test_gain_never_exceeds_the_bound(seed: int, eps: float, ratio: float, smin: float,
                                      shape: tuple[int, int]) -> None:
    """‖θ̇‖/‖ξ‖ ≤ gain_bound() ≤ max(1/ε, 1/(2ρ_max√(1 − ρ_max²/ε²))) (the issue's bound,
    for ρ_max < ε; equal to it for ρ_max < ε/√2, 1/ε above), for ξ along the smallest
    singular direction (where the gain peaks) and for a random ξ."""
    rng = np.random.default_rng(seed)
    m, n = shape
    rho_max = ratio * eps
    v = qprr.AdaptiveDamped(rho_max, eps)
    bound = v.gain_bound()
    if ratio < 1.0:
        issue = max(1.0 / eps, 1.0 / (2 * rho_max * math.sqrt(1 - ratio**2)))
        assert bound <= issue * (1 + 1e-12)
        if ratio < 1 / math.sqrt(2):
            assert bound == pytest.approx(issue, rel=1e-12)
    if ratio >= 1 / math.sqrt(2):
        assert bound == pytest.approx(1.0 / eps, rel=1e-12)
    s = np.sort(rng.uniform(smin, smin + 3.0, m))[::-1]
    s[-1] = smin * eps
    U = orthogonal(rng, m)
    J = U @ np.diag(s) @ orthogonal(rng, n)[:, :m].T
    for xi in (U[:, -1], rng.standard_normal(m)):
        qdot = qprr.solve(J, xi, v).qdot
        # at σ_min = ε the bound is attained: the answer is the closed form to the
        # cross-check's 1e-8 relative tolerance (seen 1.8e-9 over it at numpy 1.24)
        assert np.linalg.norm(qdot) <= bound * np.linalg.norm(xi) * (1 + 2e-8)


@pytest.mark.parametrize("ratio", [0.2, 0.5, 0.7])
def test_gain_bound_is_attained_where_the_derivation_says(ratio: float) -> None:
    """For ρ_max < ε/√2 the gain σ/(σ² + ρ(σ)²) peaks at σ* = ρ_max/√(1 − ρ_max²/ε²) with
    the bound's value: the bound is tight, not just an upper bound."""
    eps = 0.1
    rho_max = ratio * eps
    v = qprr.AdaptiveDamped(rho_max, eps)
    sigma_star = rho_max / math.sqrt(1 - ratio**2)
    assert sigma_star < eps
    rng = np.random.default_rng(4)
    U = orthogonal(rng, 6)
    J = U @ np.diag([2.0, 1.5, 1.0, 0.8, 0.5, sigma_star]) @ orthogonal(rng, 7)[:, :6].T
    gain = np.linalg.norm(qprr.solve(J, U[:, -1], v).qdot)
    assert gain == pytest.approx(v.gain_bound(), rel=1e-9)


@pytest.mark.parametrize("name", ["panda", "ur5e", "planar3r"])
def test_gain_bound_on_the_shipped_robots(name: str) -> None:
    r = robot(name)
    v = qprr.AdaptiveDamped(0.02, 0.05)
    rng = np.random.default_rng(5)
    lo = np.where(np.isfinite(r.q_min), r.q_min, -np.pi)
    hi = np.where(np.isfinite(r.q_max), r.q_max, np.pi)
    qs = [lo + (hi - lo) * rng.random(r.n) for _ in range(6)]
    from qprr.compare.cases import SINGULAR_CONFIGURATIONS

    qs += [np.array(q) for _, q in SINGULAR_CONFIGURATIONS[name]]
    inside = 0
    for q in qs:
        J = r.fk_jacobian(q)[1]
        s = np.linalg.svd(J, compute_uv=False)
        U = np.linalg.svd(J)[0]
        for xi in (U[:, len(s) - 1], rng.standard_normal(6)):
            if J.shape[0] > J.shape[1]:  # planar3r: a task it can follow
                xi = J @ rng.standard_normal(r.n)
            sol = qprr.solve(J, xi, v)
            assert np.linalg.norm(sol.qdot) <= v.gain_bound() * np.linalg.norm(xi) * (1 + 1e-9)
            assert sol.rho == pytest.approx(ref_rho(J, 0.02, 0.05), abs=1e-15)
        inside += s[-1] < 0.05
    assert inside >= 1  # the singular configurations are within the threshold


# --- every entry point --------------------------------------------------------------------


def ur5e_wrist_line() -> tuple[qprr.Robot, qprr.StraightLine, np.ndarray]:
    r = robot("ur5e")
    q_a = np.array([0.0, -1.3, 1.6, -1.8, -0.3, 0.4])
    q_b = q_a + np.array([0.0, 0.0, 0.0, 0.0, 0.6, 0.0])
    return r, qprr.StraightLine(r.fk(q_a), r.fk(q_b), duration=0.5), q_a


@pytest.mark.parametrize("integrator", ["euler", "rk4", "rk45"])
def test_resolved_rate_every_integrator_through_the_wrist_singularity(integrator: str) -> None:
    """Exact Moore–Penrose where σ_min ≥ ε (the sample rates equal pinv to 1e-9), damped and
    bounded near θ5 = 0, with a limit binding near the singularity."""
    r, path, q0 = ur5e_wrist_line()
    eps = 0.05
    v = qprr.AdaptiveDamped(0.025, eps)
    traj = qprr.resolved_rate(r, path, q0, v, dt=0.02, integrator=integrator)
    assert traj.sigma_min.min() < 0.01
    away = traj.sigma_min >= eps
    assert away.sum() >= 5 and (~away).sum() >= 5
    for k in np.flatnonzero(away):
        J = r.fk_jacobian(traj.q[k])[1]
        xi = path.body_twist(traj.t[k])
        assert np.abs(traj.qdot[k] - np.linalg.pinv(J) @ xi).max() <= 1e-9
    xi_norm = np.linalg.norm([path.body_twist(t) for t in traj.t], axis=1)
    assert (np.linalg.norm(traj.qdot, axis=1) <= v.gain_bound() * xi_norm * (1 + 1e-9)).all()


def test_stepper_step_and_run_with_an_active_limit() -> None:
    r, path, q0 = ur5e_wrist_line()
    w = path.sample(0.02)
    xi = w.twists("log", "body")
    v = qprr.AdaptiveDamped(0.025, 0.05)
    limits = qprr.JointLimits(r.q_min, r.q_max, 0.15 * r.qdot_max)
    stepper = qprr.Stepper(r, v, dt=0.02, limits=limits)
    q, sols = stepper.run(q0, xi)
    assert sols.n_active.max() >= 1
    Js = np.array([r.fk_jacobian(qk)[1] for qk in q[:-1]])
    np.testing.assert_allclose(sols.rho, [ref_rho(J, 0.025, 0.05) for J in Js], atol=1e-15)
    assert (sols.rho > 0).any() and (sols.rho == 0).any()
    q1, s1 = qprr.Stepper(r, v, dt=0.02, limits=limits).step(q0, xi[0])
    np.testing.assert_allclose(q1, q[1], atol=1e-14)
    assert s1.rho == sols[0].rho


def test_ik_and_compare_run_it() -> None:
    r, path, q0 = ur5e_wrist_line()
    g = path.pose(path.t_end)
    q = qprr.ik(r, g, q0, variant=qprr.AdaptiveDamped(0.025, 0.05))
    assert np.linalg.norm(qprr.lie.body_error(r.fk(q), g)) < 1e-9
    assert make("adaptive_damped", n=7, rho=0.05) == qprr.AdaptiveDamped(0.05, 0.1)
    config = CompareConfig.quick(solvers=("daqp",), variants=("adaptive_damped",),
                                 limits=("none", "tight_velocity"), levels=("accurate",),
                                 trajectory_levels=("accurate",), priority=False)
    rows = run_comparison(config)
    assert rows and {row["variant"] for row in rows} == {"adaptive_damped"}
    assert {row["record"] for row in rows} == {"qp", "trajectory"}
    assert all(row["status"] in ("solved", "infeasible") for row in rows), \
        [(row.get("case"), row["status"], row["message"][:200]) for row in rows
         if row["status"] not in ("solved", "infeasible")]


def test_bad_parameters_are_typed_errors() -> None:
    raises_input("rho_max", qprr.AdaptiveDamped, 0.0, 0.1)
    raises_input("rho_max", qprr.AdaptiveDamped, float("nan"), 0.1)
    raises_input("threshold", qprr.AdaptiveDamped, 0.05, -1.0)
    raises_input("W", qprr.AdaptiveDamped, 0.05, 0.1, W=-np.ones(3))
    with pytest.raises(TypeError):
        qprr.AdaptiveDamped(0.05, 0.1, np.eye(3))  # type: ignore[misc]  # W is keyword-only
