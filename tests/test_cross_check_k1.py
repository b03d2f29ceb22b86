"""The one-problem (K = 1) cross-check is the batched one: a row checked alone gets the same
reference, deviation, tolerance, active set and verdict as inside a block of K rows; and the
pieces it is made cheap with (Variant.gradient_pair_batch, the row maxima and boolean tests of
qprr.cross_check.active_set) against their definitions."""

from __future__ import annotations

import numpy as np
import pytest
from kernel_helpers import spd

import qprr
from qprr.backends import backend
from qprr.cross_check import cross_check
from qprr.cross_check.active_set import allof, anyof, row_max
from qprr.kernel import Kernel


def _problems(rng: np.random.Generator, K: int, n: int = 7, box: float = 0.4):
    """K random 6×n problems, each with its QP solved by daqp inside a box that binds some."""
    J = rng.normal(size=(K, 6, n))
    xi = rng.normal(size=(K, 6))
    lb = -box * rng.uniform(0.5, 1.5, size=(K, n))
    ub = box * rng.uniform(0.5, 1.5, size=(K, n))
    return J, xi, lb, ub


def _solve(variant: qprr.variants.Variant, J, xi, lb, ub) -> np.ndarray:
    """The QPs through the step kernel's backend call (daqp), unchecked."""
    kernel = Kernel(variant, [], backend("daqp"), J.shape[2])
    return np.array([kernel.solve(J[k], xi[k], lb[k], ub[k]).x for k in range(len(J))])


VARIANTS = [qprr.Damped(rho=0.05), qprr.DampedWeighted(W=spd(7, seed=1),
                                                      rho=0.1),
            qprr.AdaptiveDamped(rho_max=0.1, threshold=0.5), qprr.MoorePenrose()]


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: type(v).__name__)
def test_a_row_alone_is_checked_as_in_a_block(variant: qprr.variants.Variant) -> None:
    rng = np.random.default_rng(7)
    J, xi, lb, ub = _problems(rng, 6)
    equality = any(variant.task_equality(Jk) for Jk in J)
    if equality:  # Jθ̇ = ξ: a smaller twist, for a feasible box
        xi *= 0.05
    x = _solve(variant, J, xi, lb, ub)
    x[2] += 1e-3  # one wrong answer, and one whose active set is not optimal
    x[4] = np.clip(x[4] + 0.3 * (ub[4] - lb[4]), lb[4], ub[4])
    block = cross_check(variant, J, xi, x, lb, ub, 1e-8)
    assert {2, 4} <= set(block.failed().tolist())  # (the test can fail)
    assert equality or block.active.any()
    for k in range(len(J)):
        one = cross_check(variant, J[k:k + 1], xi[k:k + 1], x[k:k + 1], lb[k:k + 1],
                          ub[k:k + 1], 1e-8)
        assert one.problems == [block.problems[k]]
        np.testing.assert_array_equal(one.active[0], block.active[k])
        np.testing.assert_allclose(one.closed[0], block.closed[k], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(one.deviation[0], block.deviation[k], rtol=1e-6,
                                   atol=1e-14)
        np.testing.assert_allclose(one.tolerance[0], block.tolerance[k], rtol=1e-12)
        assert (one.failed().size > 0) == (k in block.failed())


@pytest.mark.parametrize("variant", VARIANTS, ids=lambda v: type(v).__name__)
def test_gradient_pair_is_the_qps_gradient_and_linear_term(
        variant: qprr.variants.Variant) -> None:
    rng = np.random.default_rng(3)
    for K in (1, 4):
        J, xi = rng.normal(size=(K, 6, 7)), rng.normal(size=(K, 6))
        qdot = rng.normal(size=(K, 7))
        g, q = variant.gradient_pair_batch(J, xi, qdot)
        for k in range(K):
            qp = variant.qp(J[k], xi[k])  # ∇f(θ̇) = Pθ̇ + q, ∇f(0) = q
            np.testing.assert_allclose(g[k], qp.P @ qdot[k] + qp.q, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(q[k], qp.q, rtol=1e-12, atol=1e-12)


def test_row_max_and_boolean_tests() -> None:
    rng = np.random.default_rng(0)
    for K in (1, 3):
        a = rng.normal(size=(K, 5))
        np.testing.assert_array_equal(row_max(a), np.abs(a).max(axis=1))
        a[0, 2] = np.nan  # NaN wins, as in np.max
        assert np.isnan(row_max(a)[0])
        assert row_max(np.zeros((K, 0))).tolist() == [0.0] * K
    b = np.zeros((1, 4), dtype=bool)
    assert not anyof(b) and not allof(b)
    b[0, 3] = True
    assert anyof(b) and not allof(b)
    assert allof(np.ones((2, 3), dtype=bool))
