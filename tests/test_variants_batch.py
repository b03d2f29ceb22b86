"""The batched methods the cross-check uses (closed_form_restricted_batch,
condition_bound_batch, strictly_convex_batch, task_equality_batch) against the per-problem
methods, row by row, and the batched free-joint closed form against SciPy's least squares of
the same problem (J_F x_F ≈ ξ − J_B x_B with ρ x_F ≈ 0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import scipy.linalg
from kernel_helpers import spd
from variant_helpers import orthogonal

import qprr
from qprr.cross_check import cross_check

EPS = float(np.finfo(float).eps)


def jacobian(rng: np.random.Generator, n: int, sigma_min: float | None = None,
             hi: float = 3.0) -> np.ndarray:
    """6×n with singular values log-uniform in [0.2, hi]; the smallest set to sigma_min (a
    Jacobian near a singularity: rank 5 to round-off) when given."""
    s = np.exp(rng.uniform(np.log(0.2), np.log(hi), 6))
    if sigma_min is not None:
        s[-1] = sigma_min
    return orthogonal(rng, 6) @ np.diag(s) @ orthogonal(rng, n)[:, :6].T


def stack(rng: np.random.Generator, n: int, K: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """K Jacobians, every other one near singular (σ_min from 1e-4 down to 1e-10), and twists."""
    J = np.array([jacobian(rng, n, None if k % 2 else 10.0 ** -(4 + k % 7)) for k in range(K)])
    return J, rng.standard_normal((K, 6))


def patterns(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Free masks: none fixed, one fixed, about half fixed, all but one fixed, all fixed."""
    out = [np.ones(n, dtype=bool)]
    for n_fixed in (1, n // 2, n - 1, n):
        free = np.ones(n, dtype=bool)
        free[rng.choice(n, n_fixed, replace=False)] = False
        out.append(free)
    return out


def per_row(v: qprr.Variant, J: np.ndarray, xi: np.ndarray, free: np.ndarray,
            x_fixed: np.ndarray) -> np.ndarray:
    return np.array([v.closed_form_restricted(J[k], xi[k], free, x_fixed[k])
                     for k in range(len(J))])


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


VARIANTS = {
    "damped": lambda n: qprr.Damped(rho=0.05),
    "damped_0.2": lambda n: qprr.Damped(rho=0.2),
    "stacked": lambda n: qprr.Damped(rho=1e-4),  # ρ² < 1e-6‖J_F‖_F²: the SVD branch per row
    "rho0": lambda n: qprr.Damped(rho=0.0),
    "W": lambda n: qprr.DampedWeighted(W=spd(n), rho=0.05),
    "Wx": lambda n: qprr.Damped(rho=0.05, Wx=np.linspace(1.0, 2.0, 6)),
    "adaptive": lambda n: qprr.AdaptiveDamped(0.05, 0.1),
    "moore_penrose": lambda n: qprr.MoorePenrose(),
    "weighted": lambda n: qprr.Weighted(W=spd(n)),
}


@pytest.mark.parametrize("n", [7, 30])
@pytest.mark.parametrize("kind", list(VARIANTS))
def test_restricted_batch_equals_the_per_row_form(kind, n):
    rng = np.random.default_rng(n + len(kind))
    v = VARIANTS[kind](n)
    J, xi = stack(rng, n)
    for free in patterns(rng, n):
        x_fixed = rng.uniform(-1.0, 1.0, (len(J), int((~free).sum())))
        if kind in ("rho0", "moore_penrose", "weighted") and free.sum() < 6:
            continue  # (undamped with fewer free joints than rows: a least-squares subproblem)
        batch = v.closed_form_restricted_batch(J, xi, free, x_fixed)
        loop = per_row(v, J, xi, free, x_fixed)
        assert batch.shape == (len(J), n)
        np.testing.assert_array_equal(batch[:, ~free], x_fixed)
        assert relative(batch, loop) <= 1e-12, (kind, int(free.sum()))
    assert v.closed_form_restricted_batch(J[:0], xi[:0], free, x_fixed[:0]).shape == (0, n)


@pytest.mark.parametrize("n", [7, 30])
def test_restricted_batch_is_the_damped_least_squares_on_the_free_joints(n):
    """Independent reference: min ‖J_F x_F − (ξ − J_B x_B)‖² + ρ²‖x_F‖² as the stacked least
    squares [J_F; ρI] x_F ≈ [ξ''; 0] (SciPy), for rows of both branches in one call."""
    rng = np.random.default_rng(3 * n)
    rho = 0.05
    J, xi = stack(rng, n)
    J[::3] *= 100.0  # ρ² < 1e-6‖J_F‖_F² there: those rows take the per-row SVD branch
    v = qprr.Damped(rho=rho)
    free = patterns(rng, n)[2]
    x_fixed = rng.uniform(-1.0, 1.0, (len(J), int((~free).sum())))
    batch = v.closed_form_restricted_batch(J, xi, free, x_fixed)
    nf = int(free.sum())
    for k in range(len(J)):
        J_f = J[k][:, free]
        rhs = xi[k] - J[k][:, ~free] @ x_fixed[k]
        ref = scipy.linalg.lstsq(np.vstack([J_f, rho * np.eye(nf)]),
                                 np.concatenate([rhs, np.zeros(nf)]))[0]
        np.testing.assert_allclose(batch[k, free], ref, rtol=0,
                                   atol=1e-9 * max(1.0, np.abs(ref).max()))
    assert relative(batch, per_row(v, J, xi, free, x_fixed)) <= 1e-12


def test_restricted_batch_near_the_svd_threshold_agrees_to_round_off():
    """Just above ρ² = 1e-6‖J_F‖_F² (the batched branch at its worst conditioning) the batched
    LU and the per-row Cholesky agree to 10·ε·cond(J_FJ_Fᵀ + ρ²I), the round-off the check's
    own tolerance floor allows."""
    rng = np.random.default_rng(11)
    n = 7
    free = np.ones(n, dtype=bool)
    free[[1, 4]] = False
    J = np.array([jacobian(rng, n, 1e-6) for _ in range(6)])
    xi = rng.standard_normal((6, 6))
    x_fixed = rng.uniform(-1.0, 1.0, (6, 2))
    fro2 = float(np.einsum("kij,kij->k", J[:, :, free], J[:, :, free]).max())
    v = qprr.Damped(rho=float(np.sqrt(1.01e-6 * fro2)))
    batch = v.closed_form_restricted_batch(J, xi, free, x_fixed)
    loop = per_row(v, J, xi, free, x_fixed)
    for k in range(len(J)):
        J_f = J[k][:, free]
        cond = np.linalg.cond(J_f @ J_f.T + v.rho**2 * np.eye(6))
        assert relative(batch[k], loop[k]) <= 10.0 * EPS * cond


def test_restricted_batch_of_a_j_dependent_damping():
    """A user subclass that overrides damping(J) only (ρ from the manipulability): the batch
    uses each row's own ρ of the full J, as the per-row form does."""

    @dataclass(frozen=True, repr=False)
    class ManipulabilityDamped(qprr.Damped):
        def damping(self, J: np.ndarray) -> float:
            w = float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))
            return 0.02 + 0.1 * max(0.0, 1.0 - w / 0.5) ** 2

    rng = np.random.default_rng(5)
    J, xi = stack(rng, 7)
    v = ManipulabilityDamped()
    assert len(set(v.damping_batch(J).tolist())) > 1
    free = patterns(rng, 7)[2]
    x_fixed = rng.uniform(-1.0, 1.0, (len(J), int((~free).sum())))
    assert relative(v.closed_form_restricted_batch(J, xi, free, x_fixed),
                    per_row(v, J, xi, free, x_fixed)) <= 1e-12


def test_batches_follow_a_subclass_that_overrides_the_per_problem_methods():
    """A Damped subclass with its own closed_form_restricted, condition_bound and
    strictly_convex: the batched forms give its answers, not Damped's."""

    @dataclass(frozen=True, repr=False)
    class Shifted(qprr.Damped):
        def closed_form_restricted(self, J, xi, free, x_fixed):
            return super().closed_form_restricted(J, xi, free, x_fixed) + 1.0

        def condition_bound(self, J):
            return 2.0 * super().condition_bound(J)

        def strictly_convex(self, J):
            return False

    rng = np.random.default_rng(8)
    J, xi = stack(rng, 7, K=4)
    v, base = Shifted(rho=0.05), qprr.Damped(rho=0.05)
    free = patterns(rng, 7)[2]
    x_fixed = rng.uniform(-1.0, 1.0, (len(J), int((~free).sum())))
    np.testing.assert_array_equal(v.closed_form_restricted_batch(J, xi, free, x_fixed),
                                  per_row(v, J, xi, free, x_fixed))
    np.testing.assert_allclose(v.closed_form_restricted_batch(J, xi, free, x_fixed),
                               base.closed_form_restricted_batch(J, xi, free, x_fixed) + 1.0,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(v.condition_bound_batch(J), 2.0 * base.condition_bound_batch(J),
                               rtol=1e-15)
    assert not v.strictly_convex_batch(J).any() and base.strictly_convex_batch(J).all()


SHAPED = {  # (variant, Jacobian shapes)
    "damped": (lambda n: qprr.Damped(rho=0.05), [(6, 7), (6, 30), (6, 3)]),
    "W_Wx": (lambda n: qprr.DampedWeighted(W=spd(n), rho=0.05, Wx=np.linspace(1, 2, 6)),
             [(6, 7), (6, 3)]),
    "rho0": (lambda n: qprr.Damped(rho=0.0), [(6, 7), (6, 6), (6, 3)]),
    "adaptive": (lambda n: qprr.AdaptiveDamped(0.05, 0.5), [(6, 7), (6, 3)]),
    "moore_penrose": (lambda n: qprr.MoorePenrose(), [(6, 7), (6, 6), (6, 3)]),
    "weighted": (lambda n: qprr.Weighted(W=spd(n)), [(6, 7), (6, 6), (6, 3)]),
}


@pytest.mark.parametrize("kind", list(SHAPED))
def test_condition_strictness_and_task_equality_batches_equal_the_per_row_methods(kind):
    factory, shapes = SHAPED[kind]
    rng = np.random.default_rng(len(kind))
    for m, n in shapes:
        v = factory(n)
        r = min(m, n)
        s = np.exp(rng.uniform(np.log(0.05), np.log(3.0), (6, r)))
        s[0, -1] = 0.0  # an exactly singular J (cond = ∞ for the undamped variants)
        s[1, -1] = 1e-3  # one near a singularity (damped by AdaptiveDamped)
        J = np.array([orthogonal(rng, m)[:, :r] @ np.diag(sk) @ orthogonal(rng, n)[:, :r].T
                      for sk in s])
        bound = v.condition_bound_batch(J)
        expected = np.array([v.condition_bound(Jk) for Jk in J])
        finite = np.isfinite(expected)
        np.testing.assert_array_equal(np.isfinite(bound), finite)
        np.testing.assert_allclose(bound[finite], expected[finite], rtol=1e-14)
        np.testing.assert_array_equal(v.strictly_convex_batch(J),
                                      [v.strictly_convex(Jk) for Jk in J])
        np.testing.assert_array_equal(v.task_equality_batch(J),
                                      [v.task_equality(Jk) for Jk in J])
        assert v.condition_bound_batch(J[:0]).shape == (0,)
        assert v.strictly_convex_batch(J[:0]).shape == (0,)


def test_damped_batches_need_no_per_row_call():
    """Damped with ρ > 0: strictly convex everywhere and its condition bound (‖J‖_F² + ρ²)/ρ²,
    computed here independently."""
    rng = np.random.default_rng(2)
    J, _ = stack(rng, 7)
    v = qprr.Damped(rho=0.05)
    assert v.strictly_convex_batch(J).all()
    np.testing.assert_allclose(v.condition_bound_batch(J),
                               (np.linalg.norm(J, axis=(1, 2)) ** 2 + 0.05**2) / 0.05**2,
                               rtol=1e-13)
    # and the bound holds: cond(JᵀJ + ρ²I) ≤ it
    cond = np.array([np.linalg.cond(Jk.T @ Jk + 0.05**2 * np.eye(7)) for Jk in J])
    assert (cond <= v.condition_bound_batch(J) * (1 + 1e-9)).all()


def test_a_singular_free_joint_problem_is_marked_in_its_row_only():
    """Damped(ρ = 0) on square J (P = JᵀJ) with joints 0 and 1 at their upper bounds and ξ
    reachable with the others (so that the bounded optimum is X itself): on row 2 the free
    columns are rank deficient (a zero column) and its closed form raises; that row alone
    becomes a SingularJacobianError, the other rows of the same active set are certified
    against their closed forms."""
    rng = np.random.default_rng(4)
    n, K = 6, 4
    J = np.array([jacobian(rng, n) for _ in range(K)])
    J[2][:, 3] = 0.0
    ub = np.full((K, n), 10.0)
    ub[:, :2] = 0.01
    X = np.concatenate([ub[:, :2], rng.uniform(-1.0, 1.0, (K, n - 2))], axis=1)
    xi = np.einsum("kij,kj->ki", J, X)
    chk = cross_check(qprr.Damped(rho=0.0), J, xi, X, -ub, ub, 1e-9)
    assert isinstance(chk.error(2, "daqp", J[2]), qprr.SingularJacobianError)
    assert chk.failed().tolist() == [2]
    for k in (0, 1, 3):
        np.testing.assert_array_equal(chk.active[k], np.arange(n) < 2)
        np.testing.assert_allclose(chk.closed[k], X[k], rtol=0, atol=1e-12)
