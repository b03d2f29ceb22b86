"""The pseudo-inverse variants' closed forms against the least-squares problems they claim to
solve (SciPy / NumPy code written in the tests, never qprr's own formulas): the objectives, the
damped bound ‖θ̇‖ ≤ ‖ξ‖/(2ρ), the course-notes pairing, rank-deficient J and the robots'
singularities, and closed_form_batch against the one-problem closed form. (QP answers against
the closed forms: test_variants.py.)
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from helpers import hsettings, robot, tol_for
from hypothesis import given
from hypothesis import strategies as st
from kernel_helpers import spd
from variant_helpers import (
    BACKENDS,
    SHAPES,
    Problem,
    close,
    orthogonal,
    random_jacobian,
    random_spd,
    ref_damped_weighted,
    ref_moore_penrose,
    sqrtm_spd,
)

import qprr

# --- each closed form minimizes its stated objective (independent checks) -----------------

closed_args = dict(
    seed=st.integers(0, 2**32 - 1),
    shape=st.sampled_from(SHAPES),
    log_rho=st.floats(-3.0, 0.0),
)


@hsettings(40)
@given(**closed_args)
def test_moore_penrose_closed_form(seed, shape, log_rho):
    p = Problem(seed, shape, 10.0**log_rho)
    J, xi = p.J, p.xi
    m, n = shape
    x = qprr.MoorePenrose().closed_form(J, xi)
    if m < n:
        # min ½‖x‖² s.t. Jx = ξ: the KKT system [[I, Jᵀ], [J, 0]].
        K = np.block([[np.eye(n), J.T], [J, np.zeros((m, m))]])
        expected = np.linalg.solve(K, np.concatenate([np.zeros(n), xi]))[:n]
        np.testing.assert_allclose(J @ x, xi, atol=1e-10)
        assert qprr.Weighted.inverse_kind(J) == "right"
    elif m == n:
        expected = scipy.linalg.solve(J, xi)
        assert qprr.Weighted.inverse_kind(J) == "inverse"
    else:
        expected = scipy.linalg.lstsq(J, xi)[0]
        assert qprr.Weighted.inverse_kind(J) == "left"
    np.testing.assert_allclose(x, expected, atol=1e-10 * max(1.0, np.abs(expected).max()))
    np.testing.assert_allclose(x, np.linalg.pinv(J) @ xi, atol=1e-10)


@hsettings(40)
@given(**closed_args)
def test_damped_closed_form_is_stacked_lstsq(seed, shape, log_rho):
    p = Problem(seed, shape, 10.0**log_rho)
    J, xi, rho = p.J, p.xi, p.rho
    n = shape[1]
    x = qprr.Damped(rho=rho).closed_form(J, xi)
    A = np.vstack([J, rho * np.eye(n)])
    expected = scipy.linalg.lstsq(A, np.concatenate([xi, np.zeros(n)]))[0]
    np.testing.assert_allclose(x, expected, atol=1e-9 * max(1.0, np.abs(expected).max()))


@hsettings(40)
@given(**closed_args)
def test_weighted_closed_form_is_w_orthogonal_to_null_space(seed, shape, log_rho):
    p = Problem(seed, shape, 10.0**log_rho)
    J, xi, W = p.J, p.xi, p.W
    m, n = shape
    x = qprr.Weighted(W=W).closed_form(J, xi)
    if m < n:
        np.testing.assert_allclose(J @ x, xi, atol=1e-10)
        N = scipy.linalg.null_space(J)
        assert N.shape == (n, n - m)
        # First-order optimality of min ½xᵀWx on {Jx = ξ}: Wx ⊥ null(J).
        np.testing.assert_allclose(N.T @ W @ x, 0.0, atol=1e-10)
        # And it is strictly better than any other feasible point.
        z = N @ np.random.default_rng(seed).standard_normal(n - m)
        assert (x + z) @ W @ (x + z) > x @ W @ x
    else:
        # Square/tall: W plays no part, the least-squares solution.
        np.testing.assert_allclose(x, scipy.linalg.lstsq(J, xi)[0], atol=1e-10)


@hsettings(40)
@given(**closed_args)
def test_damped_weighted_closed_form_is_stacked_lstsq(seed, shape, log_rho):
    p = Problem(seed, shape, 10.0**log_rho)
    J, xi, W, rho = p.J, p.xi, p.W, p.rho
    n = shape[1]
    x = qprr.DampedWeighted(W=W, rho=rho).closed_form(J, xi)
    A = np.vstack([J, rho * sqrtm_spd(W)])
    expected = scipy.linalg.lstsq(A, np.concatenate([xi, np.zeros(n)]))[0]
    np.testing.assert_allclose(x, expected, atol=1e-9 * max(1.0, np.abs(expected).max()))


@hsettings(40)
@given(**closed_args)
def test_task_weight_closed_form_is_stacked_lstsq(seed, shape, log_rho):
    p = Problem(seed, shape, 10.0**log_rho)
    J, xi, W, Wx, rho = p.J, p.xi, p.W, p.Wx, p.rho
    n = shape[1]
    Sx = sqrtm_spd(Wx)
    b = np.concatenate([Sx @ xi, np.zeros(n)])
    # Damped with W_x: [Wx^{1/2} J; ρI].
    x = qprr.Damped(rho=rho, Wx=Wx).closed_form(J, xi)
    expected = scipy.linalg.lstsq(np.vstack([Sx @ J, rho * np.eye(n)]), b)[0]
    np.testing.assert_allclose(x, expected, atol=1e-9 * max(1.0, np.abs(expected).max()))
    # DampedWeighted with W_x: [Wx^{1/2} J; ρ W^{1/2}].
    x = qprr.DampedWeighted(W=W, rho=rho, Wx=Wx).closed_form(J, xi)
    expected = scipy.linalg.lstsq(np.vstack([Sx @ J, rho * sqrtm_spd(W)]), b)[0]
    np.testing.assert_allclose(x, expected, atol=1e-9 * max(1.0, np.abs(expected).max()))


def test_objective_values_are_the_stated_objectives():
    p = Problem(11, (6, 7), 0.2)
    J, xi, W, Wx, rho = p.J, p.xi, p.W, p.Wx, p.rho
    x = np.random.default_rng(0).standard_normal(7)
    r = xi - J @ x
    assert qprr.MoorePenrose().objective(J, xi, x) == pytest.approx(0.5 * x @ x)
    assert qprr.Weighted(W=W).objective(J, xi, x) == pytest.approx(0.5 * x @ W @ x)
    assert qprr.Damped(rho=rho).objective(J, xi, x) == pytest.approx(
        0.5 * r @ r + 0.5 * rho**2 * x @ x)
    assert qprr.DampedWeighted(W=W, rho=rho, Wx=Wx).objective(J, xi, x) == pytest.approx(
        0.5 * r @ Wx @ r + 0.5 * rho**2 * x @ W @ x)


# --- the damped bound ‖θ̇‖ ≤ ‖ξ‖/(2ρ) ------------------------------------------------------


def singular_jacobians(rng: np.random.Generator) -> list[np.ndarray]:
    """Exactly singular Jacobians: zero rows, repeated columns, rank 1, all zero."""
    out = []
    for m, n in SHAPES:
        J = random_jacobian(rng, m, n)
        J[0] = 0.0
        out.append(J)
        J = random_jacobian(rng, m, n)
        J[:, 1] = J[:, 0]
        out.append(J)
        out.append(np.outer(rng.standard_normal(m), rng.standard_normal(n)))
    out.append(np.zeros((6, 7)))
    return out


@hsettings(60)
@given(seed=st.integers(0, 2**32 - 1), shape=st.sampled_from(SHAPES), log_rho=st.floats(-3, 0))
def test_damped_bound_holds(seed, shape, log_rho):
    rng = np.random.default_rng(seed)
    rho = 10.0**log_rho
    # Singular values spread around ρ, so that some σ ≈ ρ where the bound is nearly tight.
    m, n = shape
    Js = [random_jacobian(rng, m, n, lo=rho / 10, hi=10 * rho), *singular_jacobians(rng)]
    for J in Js:
        xi = rng.standard_normal(J.shape[0])
        bound = np.linalg.norm(xi) / (2 * rho)
        v = qprr.Damped(rho=rho)
        x = v.closed_form(J, xi)
        assert np.all(np.isfinite(x))
        assert np.linalg.norm(x) <= bound * (1 + 1e-12)
        assert v.rate_bound(float(np.linalg.norm(xi))) == pytest.approx(bound)
        # Damped weighted: the bound holds in the W-norm.
        W = random_spd(rng, J.shape[1])
        xw = qprr.DampedWeighted(W=W, rho=rho).closed_form(J, xi)
        assert np.linalg.norm(sqrtm_spd(W) @ xw) <= bound * (1 + 1e-10)
        # With a task weight: ‖W^{1/2}θ̇‖ ≤ ‖Wx^{1/2}ξ‖/(2ρ).
        Wx = random_spd(rng, J.shape[0])
        xwx = qprr.DampedWeighted(W=W, rho=rho, Wx=Wx).closed_form(J, xi)
        bound_x = np.linalg.norm(sqrtm_spd(Wx) @ xi) / (2 * rho)
        assert np.linalg.norm(sqrtm_spd(W) @ xwx) <= bound_x * (1 + 1e-10)


@pytest.mark.parametrize("rho", [1e-3, 0.05, 1.0])
def test_damped_bound_is_tight_at_sigma_equal_rho(rho):
    # σ/(σ² + ρ²) reaches 1/(2ρ) exactly at σ = ρ: ξ along that singular direction attains it.
    rng = np.random.default_rng(5)
    U, V = orthogonal(rng, 6), orthogonal(rng, 7)
    s = np.array([rho, 2.0, 1.5, 1.0, 0.7, 0.3])
    J = U[:, :6] @ np.diag(s) @ V[:, :6].T
    xi = 0.3 * U[:, 0]
    x = qprr.Damped(rho=rho).closed_form(J, xi)
    assert np.linalg.norm(x) == pytest.approx(np.linalg.norm(xi) / (2 * rho), rel=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_damped_qp_obeys_bound_at_singular_jacobians(backend):
    rng = np.random.default_rng(17)
    rho = 0.05
    for J in singular_jacobians(rng):
        xi = rng.standard_normal(J.shape[0])
        sol = qprr.solve(J, xi, qprr.Damped(rho=rho), solver=backend)
        assert np.all(np.isfinite(sol.qdot))
        assert np.linalg.norm(sol.qdot) <= np.linalg.norm(xi) / (2 * rho) * (1 + 1e-6)
        ref = ref_damped_weighted(J, xi, rho, np.eye(J.shape[1]), np.eye(J.shape[0]))
        assert close(sol.qdot, ref, tol_for(backend))


# --- the course-notes pairing -------------------------------------------------------------


@hsettings(15)
@given(seed=st.integers(0, 2**32 - 1), shape=st.sampled_from([(6, 7), (3, 5), (6, 6)]))
def test_course_notes_objective_is_damped_weighted_with_rho_one(seed, shape):
    """½‖ξ − Jθ̇‖² + ½‖θ̇‖²_W is minimized by DampedWeighted(W, rho=1), not by Weighted(W)."""
    p = Problem(seed, shape, 1.0)
    J, xi, W = p.J, p.xi, p.W

    def f(x):
        r = xi - J @ x
        return 0.5 * r @ r + 0.5 * x @ W @ x

    def grad(x):
        return -J.T @ (xi - J @ x) + W @ x

    res = scipy.optimize.minimize(f, np.zeros(shape[1]), jac=grad, method="BFGS",
                                  options={"gtol": 1e-12, "maxiter": 10_000})
    # Normal equations (JᵀJ + W)x = Jᵀξ, solved directly.
    normal = scipy.linalg.solve(J.T @ J + W, J.T @ xi, assume_a="pos")
    dw = qprr.DampedWeighted(W=W, rho=1.0).closed_form(J, xi)
    weighted = qprr.Weighted(W=W).closed_form(J, xi)
    np.testing.assert_allclose(res.x, normal, atol=1e-6)
    np.testing.assert_allclose(dw, normal, atol=1e-10)
    # Weighted(W) solves a different problem: it meets Jθ̇ = ξ exactly and is not the minimizer.
    assert np.max(np.abs(weighted - normal)) > 1e-3
    assert f(weighted) > f(dw) + 1e-6
    np.testing.assert_allclose(J @ weighted, xi, atol=1e-10)
    assert np.linalg.norm(J @ dw - xi) > 1e-3


# --- rank-deficient J ---------------------------------------------------------------------


def rank_deficient(shape: tuple[int, int], seed: int = 0) -> np.ndarray:
    """A zero row for fat and square J; two identical columns for the tall case."""
    rng = np.random.default_rng(seed)
    m, n = shape
    J = random_jacobian(rng, m, n)
    if m > n:
        J[:, 2] = J[:, 0]
    else:
        J[-1] = 0.0
    return J


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("kind", ["moore_penrose", "weighted_identity", "weighted_spd"])
def test_rank_deficient_raises_singular_jacobian_error(shape, kind):
    J = rank_deficient(shape)
    xi = np.ones(shape[0])
    v = {
        "moore_penrose": lambda: qprr.MoorePenrose(),
        "weighted_identity": lambda: qprr.Weighted(),
        "weighted_spd": lambda: qprr.Weighted(W=random_spd(np.random.default_rng(1), shape[1])),
    }[kind]()
    with pytest.raises(qprr.SingularJacobianError) as info:
        qprr.solve(J, xi, v)
    err = info.value
    assert isinstance(err, qprr.QprrError)
    assert err.sigma_min == pytest.approx(0.0, abs=1e-12)
    assert err.condition > 1e10
    assert err.threshold == pytest.approx(1e-6)
    assert "Damped" in str(err)
    with pytest.raises(qprr.SingularJacobianError):
        v.validate(J)


def test_singular_threshold_is_relative_and_settable():
    rng = np.random.default_rng(2)
    U, V = orthogonal(rng, 6), orthogonal(rng, 7)
    J = U @ np.diag([3.0, 2.0, 1.0, 1.0, 0.5, 3e-3]) @ V[:, :6].T  # σ_min/σ_max = 1e-3
    xi = rng.standard_normal(6)
    sol = qprr.solve(J, xi, qprr.MoorePenrose())  # default rcond 1e-6: full rank
    assert close(sol.qdot, ref_moore_penrose(J, xi), 1e-8)
    with pytest.raises(qprr.SingularJacobianError) as info:
        qprr.solve(J, xi, qprr.MoorePenrose(rcond=1e-2))
    assert info.value.sigma_min == pytest.approx(3e-3, rel=1e-9)
    assert info.value.condition == pytest.approx(1e3, rel=1e-9)
    assert info.value.threshold == 1e-2
    with pytest.raises(qprr.SingularJacobianError):
        qprr.solve(J, xi, qprr.Weighted(W=np.eye(7), rcond=1e-2))
    # The same J scaled by 1e-3 is just as (un)singular: the test is relative.
    qprr.solve(1e-3 * J, xi, qprr.MoorePenrose())


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("backend", BACKENDS)
def test_rank_deficient_damped_stays_bounded(shape, backend):
    J = rank_deficient(shape)
    rng = np.random.default_rng(4)
    for rho in (0.05, 0.5):
        xi = rng.standard_normal(shape[0])
        for v in (qprr.Damped(rho=rho), qprr.DampedWeighted(W=random_spd(rng, shape[1]), rho=rho)):
            sol = qprr.solve(J, xi, v, solver=backend)
            assert np.all(np.isfinite(sol.qdot))
            if isinstance(v, qprr.Damped):
                assert np.linalg.norm(sol.qdot) <= np.linalg.norm(xi) / (2 * rho) * (1 + 1e-6)
            W = np.eye(shape[1]) if v.W is None else v.W
            ref = ref_damped_weighted(J, xi, rho, W, np.eye(shape[0]))
            assert close(sol.qdot, ref, tol_for(backend))


# --- kinematic singularities of the shipped robots ----------------------------------------

SINGULAR_CONFIGURATIONS = {
    "ur5e zero (stretched out)": ("ur5e", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    "ur5e wrist (wrist_2 = 0)": ("ur5e", [0.0, -1.2, 1.5, -1.0, 0.0, 0.3]),
    "ur5e elbow (elbow = 0)": ("ur5e", [0.0, -1.2, 0.0, -1.0, 1.2, 0.3]),
    "planar3r stretched out": ("planar3r", [0.0, 0.0, 0.0]),
}


@pytest.mark.parametrize("case", SINGULAR_CONFIGURATIONS)
def test_robot_singularities(case):
    name, q = SINGULAR_CONFIGURATIONS[case]
    J = robot(name).jacobian(np.array(q))
    xi = np.array([0.1, -0.05, 0.02, 0.1, 0.0, -0.1])
    for v in (qprr.MoorePenrose(), qprr.Weighted(W=np.linspace(1.0, 2.0, J.shape[1]))):
        with pytest.raises(qprr.SingularJacobianError) as info:
            qprr.solve(J, xi, v)
        assert info.value.sigma_min < 1e-6 * np.linalg.norm(J, 2)
    sol = qprr.solve(J, xi, qprr.Damped(rho=0.05))
    assert np.linalg.norm(sol.qdot) <= np.linalg.norm(xi) / (2 * 0.05) * (1 + 1e-9)


# --- closed_form_batch: K problems at a time equal the one-problem closed form ------------


def _stack(rng: np.random.Generator, K: int, m: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    J = rng.standard_normal((K, m, n))
    return J, rng.standard_normal((K, m))


BATCH_VARIANTS = [
    ("mp", lambda n: qprr.MoorePenrose(), [(6, 7), (6, 6), (6, 3)]),
    ("weighted", lambda n: qprr.Weighted(W=spd(n)), [(6, 7), (6, 6), (6, 3)]),
    ("damped", lambda n: qprr.Damped(rho=0.1), [(6, 7), (6, 6), (6, 3)]),
    ("damped_wx", lambda n: qprr.Damped(rho=0.1, Wx=np.linspace(1, 2, 6)), [(6, 7), (6, 3)]),
    ("damped_weighted", lambda n: qprr.DampedWeighted(W=spd(n), rho=0.2), [(6, 7), (6, 3)]),
    ("damped_rho0", lambda n: qprr.Damped(rho=0.0), [(6, 7)]),
]


@pytest.mark.parametrize(("label", "factory", "shapes"), BATCH_VARIANTS,
                         ids=[b[0] for b in BATCH_VARIANTS])
def test_closed_form_batch_equals_the_loop(label, factory, shapes):
    rng = np.random.default_rng(len(label))
    for m, n in shapes:
        v = factory(n)
        J, xi = _stack(rng, 5, m, n)
        batch = v.closed_form_batch(J, xi)
        loop = np.array([v.closed_form(J[k], xi[k]) for k in range(5)])
        assert batch.shape == (5, n)
        np.testing.assert_allclose(batch, loop, rtol=0, atol=1e-12 * max(1, np.abs(loop).max()))
        assert v.closed_form_batch(J[:0], xi[:0]).shape == (0, n)


def test_damped_rho_zero_on_a_tall_jacobian():
    r = robot("planar3r")
    J = r.jacobian(r.home + 0.3)
    assert J.shape == (6, 3)
    xi = J @ np.array([0.1, -0.2, 0.3]) + 0.01
    lsq = np.linalg.lstsq(J, xi, rcond=None)[0]
    v = qprr.Damped(rho=0.0)
    batch = v.closed_form_batch(np.stack([J, J]), np.stack([xi, -xi]))
    np.testing.assert_allclose(batch, [lsq, -lsq], atol=1e-12)
    np.testing.assert_allclose(v.closed_form(J, xi), lsq, atol=1e-12)
    np.testing.assert_allclose(qprr.solve(J, xi, v).qdot, lsq, atol=1e-9)


@pytest.mark.parametrize(("label", "factory", "shapes"), [
    *BATCH_VARIANTS, ("adaptive", lambda n: qprr.AdaptiveDamped(0.05, 0.1), [(6, 7), (6, 3)])],
    ids=[*(b[0] for b in BATCH_VARIANTS), "adaptive"])
def test_qp_into_writes_the_qp_of_qp(label, factory, shapes):
    """The kernel's per-step qp_into (into its buffers, over stale contents) poses qp()'s QP."""
    rng = np.random.default_rng(len(label) + 1)
    for m, n in shapes:
        v = factory(n)
        J, xi = _stack(rng, 1, m, n)
        P, q = np.full((n, n), np.nan), np.full(n, np.nan)  # (stale contents)
        into, ref = v.qp_into(J[0], xi[0], P, q), v.qp(J[0], xi[0])
        assert into.P is P and into.q is q
        np.testing.assert_allclose(P, ref.P, rtol=0, atol=1e-14)
        np.testing.assert_allclose(q, ref.q, rtol=0, atol=1e-14)
        assert (into.A is None) == (ref.A is None)
        if ref.A is not None:
            np.testing.assert_array_equal(into.A, ref.A)
            np.testing.assert_array_equal(into.b, ref.b)


@pytest.mark.parametrize("base", [qprr.Weighted, qprr.Damped], ids=["weighted", "damped"])
def test_a_subclass_qp_is_the_one_the_kernel_solves(base):
    """A subclass that poses its own qp() (here the objective doubled: the same minimizer) is
    what the kernel's qp_into writes, not its base's; one that also defines qp_into keeps it,
    and either calling its base's methods does not recurse. Neither is posed in residual form."""
    class Scaled(base):
        def qp(self, J, xi):
            qp = super().qp(J, xi)
            return qprr.variants.QP(2.0 * qp.P, 2.0 * qp.q, qp.A, qp.b)

    class Both(Scaled):
        def qp_into(self, J, xi, P, q):
            return super().qp_into(J, xi, P, q)

    rng = np.random.default_rng(5)
    J, xi = _stack(rng, 1, 6, 7)
    ref = base().qp(J[0], xi[0])
    P, q = np.empty((7, 7)), np.empty(7)
    Scaled().qp_into(J[0], xi[0], P, q)
    np.testing.assert_allclose(P, 2.0 * ref.P, rtol=1e-15)
    np.testing.assert_allclose(q, 2.0 * ref.q, rtol=1e-15)
    Both().qp_into(J[0], xi[0], P, q)  # (its own qp_into: the base's QP)
    np.testing.assert_allclose(P, ref.P, rtol=1e-15)
    np.testing.assert_allclose(Both().qp(J[0], xi[0]).P, 2.0 * ref.P, rtol=1e-15)
    sol = qprr.solve(J[0], xi[0], Scaled())  # (checked against the same closed form)
    np.testing.assert_allclose(sol.qdot, base().closed_form(J[0], xi[0]), atol=1e-9)
    assert qprr.residual.ResidualForm.of(Scaled(), 30) is None
