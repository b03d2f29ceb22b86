"""The pseudo-inverse variants through qprr.solve: QP answers against closed forms computed here
independently (``np.linalg.pinv``, stacked ``lstsq``, KKT solves) on every installed backend, the
QP matrices as documented, the robots' Jacobians, bad weights and parameters, and regressions.

That each closed form minimizes its stated objective (SciPy / NumPy code written in the tests,
never qprr's own formulas) is checked in test_variants_closed_form.py; the two kinds of check are
kept apart on purpose.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import examples, hsettings, robot, tol_for
from helpers import raises_input as _raises_input
from hypothesis import given
from hypothesis import strategies as st
from variant_helpers import (
    BACKENDS,
    KINDS,
    SHAPES,
    Problem,
    close,
    orthogonal,
    ref_damped_weighted,
    ref_moore_penrose,
    ref_weighted,
)

import qprr

# --- QP answer == closed form, every backend ----------------------------------------------

problem_args = dict(
    seed=st.integers(0, 2**32 - 1),
    shape=st.sampled_from(SHAPES),
    log_rho=st.floats(-3.0, 0.0),
)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_qp_answer_equals_closed_form(backend, kind):
    tol = tol_for(backend)

    @hsettings(examples(backend))
    @given(**problem_args)
    def check(seed, shape, log_rho):
        p = Problem(seed, shape, 10.0**log_rho)
        v = p.variant(kind)
        ref = p.reference(kind)
        sol = qprr.solve(p.J, p.xi, v, solver=backend)
        assert sol.solver == backend
        assert sol.qdot.shape == (shape[1],)
        assert close(sol.qdot, ref, tol), (sol.qdot - ref, tol)
        # The closed form qprr compared with is the same one.
        assert close(sol.closed_form, ref, 1e-9)
        assert close(v.closed_form(p.J, p.xi), ref, 1e-9)
        assert sol.deviation <= sol.tolerance

    check()


# --- the QP matrices are the documented ones ----------------------------------------------


@pytest.mark.parametrize("shape", SHAPES)
def test_qp_matrices_are_as_documented(shape):
    p = Problem(7, shape, 0.3)
    J, xi, W, Wx, rho = p.J, p.xi, p.W, p.Wx, p.rho
    m, n = shape
    fat = m < n

    for v, Wj in ((qprr.MoorePenrose(), np.eye(n)), (qprr.Weighted(W=W), W)):
        qp = v.qp(J, xi)
        if fat:
            np.testing.assert_array_equal(qp.P, Wj)
            np.testing.assert_array_equal(qp.q, np.zeros(n))
            np.testing.assert_array_equal(qp.A, J)
            np.testing.assert_array_equal(qp.b, xi)
        else:
            np.testing.assert_allclose(qp.P, J.T @ J, atol=1e-14)
            np.testing.assert_allclose(qp.q, -J.T @ xi, atol=1e-14)
            assert qp.A is None and qp.b is None

    cases = [
        (qprr.Damped(rho=rho), np.eye(n), np.eye(m)),
        (qprr.Damped(rho=rho, Wx=Wx), np.eye(n), Wx),
        (qprr.DampedWeighted(W=W, rho=rho), W, np.eye(m)),
        (qprr.DampedWeighted(W=W, rho=rho, Wx=Wx), W, Wx),
    ]
    for v, Wj, Wt in cases:
        qp = v.qp(J, xi)
        np.testing.assert_allclose(qp.P, J.T @ Wt @ J + rho**2 * Wj, atol=1e-13)
        np.testing.assert_allclose(qp.q, -J.T @ Wt @ xi, atol=1e-13)
        assert qp.A is None and qp.b is None


# --- the robots' Jacobians through every variant and backend ------------------------------

def robot_cases() -> list[tuple[str, int]]:
    return [(name, k) for name in ("panda", "ur5e", "planar3r") for k in range(3)]


def robot_problem(name: str, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r = robot(name)
    rng = np.random.default_rng(100 + k)
    q = r.home if k == 0 else r.random_configuration(rng, margin=0.1)
    J = r.jacobian(q)
    xi = 0.1 * rng.standard_normal(6)
    W = np.diag(np.linspace(1.0, 3.0, r.n))
    return J, xi, W


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("name", "k"), robot_cases())
def test_robot_jacobians_every_variant(name, k, backend):
    J, xi, W = robot_problem(name, k)
    m, n = J.shape
    Wx = np.diag([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
    cases = [
        (qprr.MoorePenrose(), ref_moore_penrose(J, xi)),
        (qprr.Weighted(W=W), ref_weighted(J, xi, W)),
        (qprr.Damped(rho=0.05), ref_damped_weighted(J, xi, 0.05, np.eye(n), np.eye(m))),
        (qprr.Damped(rho=0.05, Wx=Wx), ref_damped_weighted(J, xi, 0.05, np.eye(n), Wx)),
        (qprr.DampedWeighted(W=W, rho=0.1), ref_damped_weighted(J, xi, 0.1, W, np.eye(m))),
    ]
    for v, ref in cases:
        sol = qprr.solve(J, xi, v, solver=backend)
        assert close(sol.qdot, ref, tol_for(backend)), (v, sol.qdot - ref)
        if isinstance(v, qprr.Weighted) and m < n:
            np.testing.assert_allclose(J @ sol.qdot, xi, atol=1e-8)


# --- bad input ----------------------------------------------------------------------------


def _fat():
    p = Problem(3, (6, 7), 0.1)
    return p.J, p.xi




def test_non_spd_weights():
    n = 7
    indefinite = np.diag([1.0, 1.0, 1.0, -1.0, 1.0, 1.0, 1.0])
    singular = np.diag([1.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0])
    for W in (indefinite, singular, np.zeros((n, n)), -np.eye(n), np.full(n, -1.0)):
        err = _raises_input("W", qprr.Weighted, W=W)
        assert "positive definite" in str(err)
        _raises_input("W", qprr.DampedWeighted, W=W, rho=0.1)
    _raises_input("Wx", qprr.Damped, rho=0.1, Wx=-np.eye(6))
    _raises_input("Wx", qprr.DampedWeighted, W=np.eye(n), rho=0.1, Wx=np.diag([1, 1, 1, 1, 1, 0]))


def test_non_symmetric_weights():
    W = np.eye(7)
    W[0, 1] = 0.5  # W + Wᵀ is SPD, but W itself is not symmetric
    err = _raises_input("W", qprr.Weighted, W=W)
    assert "symmetric" in str(err)
    _raises_input("W", qprr.DampedWeighted, W=W, rho=0.1)
    Wx = np.eye(6)
    Wx[2, 0] = 0.1
    _raises_input("Wx", qprr.Damped, rho=0.1, Wx=Wx)


def test_nonfinite_weights():
    W = np.eye(7)
    W[3, 3] = np.nan
    _raises_input("W", qprr.Weighted, W=W)
    _raises_input("W", qprr.DampedWeighted, W=W)


def test_weight_of_the_wrong_size():
    J, xi = _fat()
    for v in (qprr.Weighted(W=np.eye(5)), qprr.DampedWeighted(W=np.eye(6), rho=0.1),
              qprr.Weighted(W=np.ones(8))):
        err = _raises_input("W", qprr.solve, J, xi, v)
        assert "(7, 7)" in str(err)
    err = _raises_input("Wx", qprr.solve, J, xi, qprr.Damped(rho=0.1, Wx=np.eye(3)))
    assert "(6, 6)" in str(err)
    _raises_input("W", qprr.Weighted, W=np.ones((7, 6)))
    _raises_input("W", qprr.Weighted, W=np.float64(2.0))


def test_diagonal_weight_vector_is_accepted():
    J, xi = _fat()
    d = np.linspace(1.0, 4.0, 7)
    a = qprr.solve(J, xi, qprr.Weighted(W=d)).qdot
    b = qprr.solve(J, xi, qprr.Weighted(W=np.diag(d))).qdot
    np.testing.assert_allclose(a, b, atol=1e-14)
    np.testing.assert_allclose(a, ref_weighted(J, xi, np.diag(d)), atol=1e-10)


@pytest.mark.parametrize("rho", [-1e-9, -0.1, np.nan, np.inf, -np.inf])
def test_bad_rho(rho):
    _raises_input("rho", qprr.Damped, rho=rho)
    _raises_input("rho", qprr.DampedWeighted, W=np.eye(3), rho=rho)


def test_rho_zero_is_allowed():
    J, xi = _fat()
    sol = qprr.solve(J, xi, qprr.Damped(rho=0.0))
    # ρ = 0 on a fat J: the minimizer is unique only in task space; any one meets Jθ̇ = ξ.
    np.testing.assert_allclose(J @ sol.qdot, xi, atol=1e-8)


@pytest.mark.parametrize("rcond", [-1.0, np.nan, np.inf])
def test_bad_rcond(rcond):
    _raises_input("rcond", qprr.MoorePenrose, rcond=rcond)


def test_variants_are_immutable():
    v = qprr.Damped(rho=0.1)
    with pytest.raises(AttributeError):
        v.rho = 0.2  # type: ignore[misc]
    assert qprr.Damped(0.1).rho == 0.1
    assert qprr.DampedWeighted(np.eye(3), 0.2).rho == 0.2


# --- regressions: inputs on which the core once failed ------------------------------------

# Robot configurations (rounded to 4 decimals) at which an iterative backend reported failure on
# a plain, well-conditioned problem (condition number of J below 500): OSQP 'solved inaccurate'
# on the Panda's equality-constrained QP; ProxQP 'dual infeasible' on the unconstrained
# least-squares QPs of the UR5e (square) and the planar 3R arm (tall).
ROBOT_REGRESSIONS = {
    "panda": ([-2.0916, 0.0208, 1.6234, -2.1657, 1.5305, 1.9616, -1.9985],
              [-0.1159, 0.0833, -0.059, -0.1056, -0.09, -0.0391]),
    "ur5e": ([-1.6837, 0.2104, 3.4266, 3.5837, 4.0886, -2.6224],
             [-0.1504, 0.0089, 0.0372, 0.0727, -0.1828, 0.0784]),
    "planar3r": ([-0.8786, -0.0311, -1.1052],
                 [0.0742, -0.195, 0.0807, 0.1494, 0.1216, 0.0789]),
}


@pytest.mark.parametrize("name", ROBOT_REGRESSIONS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_robot_regression_configurations(backend, name):
    q, xi = (np.array(a) for a in ROBOT_REGRESSIONS[name])
    J = robot(name).jacobian(q)
    assert np.linalg.cond(J) < 500
    W = np.diag(np.linspace(1.0, 3.0, J.shape[1]))
    for v, ref in ((qprr.MoorePenrose(), ref_moore_penrose(J, xi)),
                   (qprr.Weighted(W=W), ref_weighted(J, xi, W))):
        sol = qprr.solve(J, xi, v, solver=backend)
        assert close(sol.qdot, ref, tol_for(backend))


def test_proxqp_unconstrained_damped_problem():
    """Hypothesis' falsifying example for proxqp: an unconstrained QP with λ_min(P) ≈ ρ²·λ_min(W)
    on which ProxQP reported dual infeasibility."""
    if "proxqp" not in BACKENDS:
        pytest.skip("proxqp not installed")
    p = Problem(0, (6, 7), 0.01)
    sol = qprr.solve(p.J, p.xi, p.variant("damped_weighted_wx"), solver="proxqp")
    assert close(sol.qdot, p.reference("damped_weighted_wx"), 1e-6)


def test_cross_check_is_accurate_below_the_rank_threshold():
    """σ_min/σ_max = 1e-5 is full rank for the default rcond = 1e-6, and daqp's QP answer is right
    to ~1e-13. The closed form evaluated as Jᵀ(JJᵀ)⁻¹ξ squares the condition number and was off
    by ~2e-7 (relative), so the cross-check blamed the exact QP answer."""
    rng = np.random.default_rng(2)
    U, V = orthogonal(rng, 6), orthogonal(rng, 7)
    J = U @ np.diag([3.0, 2.0, 1.0, 1.0, 0.5, 3e-5]) @ V[:, :6].T
    xi = rng.standard_normal(6)
    ref = np.linalg.pinv(J) @ xi  # SVD-based; agrees with a 50-digit mpmath solve to 3e-12
    x = qprr.MoorePenrose().closed_form(J, xi)
    assert close(x, ref, 1e-9)
    sol = qprr.solve(J, xi, qprr.MoorePenrose(), solver="daqp")
    assert close(sol.qdot, ref, 1e-8)
