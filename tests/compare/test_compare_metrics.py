"""qprr.compare.metrics: qpbenchmark's residuals and the shifted geometric mean."""

from __future__ import annotations

import numpy as np
import pytest

import qprr
from qprr import compare


def test_shifted_geometric_mean_is_qpbenchmarks() -> None:
    v = np.array([1e-5, 2e-5, 1.0])
    expected = np.exp(np.mean(np.log(v + 10.0))) - 10.0
    assert compare.shifted_geometric_mean(v) == pytest.approx(expected, rel=1e-12)
    assert compare.shifted_geometric_mean([3.0, 3.0]) == pytest.approx(3.0)
    with pytest.raises(qprr.InputError):
        compare.shifted_geometric_mean([-1.0])


def test_qp_metrics_with_and_without_solver_multipliers() -> None:
    # min ½‖x‖² s.t. x0 + x1 = 1, x0 ≤ 0.2: x = (0.2, 0.8)
    P, q = np.eye(2), np.zeros(2)
    A, b = np.array([[1.0, 1.0]]), np.array([1.0])
    lb, ub = np.array([-np.inf, -np.inf]), np.array([0.2, np.inf])
    x = np.array([0.2, 0.8])
    y, z = np.array([-0.8]), np.array([0.6, 0.0])  # qpsolvers' signs: Px + q + Aᵀy + z = 0
    primal, dual, gap, source = compare.qp_metrics(P, q, A, b, lb, ub, x, y, z)
    assert source == "solver" and max(primal, dual, gap) < 1e-15
    primal, dual, gap, source = compare.qp_metrics(P, q, A, b, lb, ub, x, None, None,
                                                   active=np.array([True, False]))
    assert source == "kkt" and max(primal, dual, gap) < 1e-14
    primal, *_ = compare.qp_metrics(P, q, A, b, lb, ub, np.array([0.3, 0.8]), y, z)
    assert primal == pytest.approx(0.1)
