"""qprr.deferred: rows solved at once through the kernel and checked a block at a time give
the answers and checks of the kernel's one-problem path, and name the first row that fails."""

from __future__ import annotations

import numpy as np
import pytest
from kernel_helpers import Perturbing

import qprr
from qprr.backends import DaqpBackend
from qprr.deferred import DeferredChecks
from qprr.kernel import Kernel, as_constraints

RHO, DT = 0.05, 0.01


@pytest.fixture(scope="module")
def rows():
    """Panda Jacobians along a short joint motion, twists, the configurations, the limits."""
    robot = qprr.Robot.load("panda")
    rng = np.random.default_rng(7)
    q = robot.home + 0.05 * np.cumsum(rng.normal(size=(12, robot.n)), axis=0)
    q = np.clip(q, robot.q_min + 0.05, robot.q_max - 0.05)
    J = np.array([robot.jacobian(qk) for qk in q])
    xi = 0.4 * rng.normal(size=(len(q), 6))
    return robot, J, xi, q, qprr.JointLimits.from_robot(robot)


def _kernel(limits, solver, n):
    return Kernel(qprr.Damped(rho=RHO), as_constraints(limits, n), solver, n)


def test_deferred_rows_are_the_kernels_checked_answers(rows) -> None:
    robot, J, xi, q, limits = rows
    deferred = DeferredChecks(_kernel(limits, DaqpBackend(), robot.n), 6, robot.n, size=len(q))
    X = np.array([deferred.solve(J[k], xi[k], q[k], DT, k) for k in range(len(q))])
    assert not deferred.room(1)
    sols, tags, failing = deferred.flush()
    assert failing is None and deferred.room(len(q))
    np.testing.assert_array_equal(tags, np.arange(len(q)))
    one = _kernel(limits, DaqpBackend(), robot.n)
    for k in range(len(q)):
        ref = one.solve_checked(J[k], xi[k], *one.box(q[k], DT))
        np.testing.assert_allclose(sols.qdot[k], ref.qdot, rtol=0, atol=1e-12)
        np.testing.assert_allclose(X[k], sols.qdot[k], rtol=0, atol=0)
        assert sols.deviation[k] <= sols.tolerance[k]
        assert sols.n_active[k] == ref.n_active
        # the row's box is the limits' own checked bounds at (q_k, Δt)
        lb, ub = limits.bounds(q[k], DT)
        np.testing.assert_allclose(sols.lb[k], lb, rtol=0, atol=0)
        np.testing.assert_allclose(sols.ub[k], ub, rtol=0, atol=0)
    assert np.count_nonzero(sols.n_active) > 0  # some rows have an active bound


def test_flush_names_the_first_row_that_fails_its_check(rows) -> None:
    """A real DAQP answer shifted by 1e-3 rad/s at row 5 (tag 50): the rows before it come
    back checked, the tag of the failing row is returned, and the block is empty again."""
    robot, J, xi, q, _ = rows
    deferred = DeferredChecks(_kernel(None, Perturbing(bad=5), robot.n), 6, robot.n, size=32)
    for k in range(len(q)):
        deferred.solve(J[k], xi[k], q[k], DT, 10 * k)
    sols, tags, failing = deferred.flush()
    assert failing == 50
    assert len(sols) == 5 and list(tags) == [0, 10, 20, 30, 40]
    np.testing.assert_allclose(sols.qdot, [qprr.Damped(rho=RHO).closed_form(J[k], xi[k])
                                           for k in range(5)], rtol=0, atol=1e-12)
    assert deferred.room(32)


@pytest.mark.parametrize("kind", ["damped", "moore_penrose", "weighted", "damped_weighted"])
def test_a_twin_row_is_the_answer_of_its_own_solve(rows, kind) -> None:
    """A row solved as the twin of the row before (the same J, q, h; another twist) keeps DAQP's
    factorization and copies the box, and gives the answer, box and check of solving it alone."""
    from kernel_helpers import make_variant

    robot, J, xi, q, limits = rows
    variant = make_variant(kind, robot.n)
    box = limits if kind == "damped" or kind == "damped_weighted" else None
    daqp = DaqpBackend()
    deferred = DeferredChecks(Kernel(variant, as_constraints(box, robot.n), daqp, robot.n),
                              6, robot.n, size=2 * len(q))
    other = 1.5 * xi[::-1]
    for k in range(len(q)):
        deferred.solve(J[k], xi[k], q[k], DT, k)
        deferred.solve(J[k], other[k], q[k], DT, k, twin=True)
    assert daqp.factorizations_kept == len(q)
    sols, _, failing = deferred.flush()
    assert failing is None
    one = Kernel(variant, as_constraints(box, robot.n), DaqpBackend(), robot.n)
    for k in range(len(q)):
        for row, twist in ((2 * k, xi[k]), (2 * k + 1, other[k])):
            ref = one.solve_checked(J[k], twist, *one.box(q[k], DT))
            np.testing.assert_allclose(sols.qdot[row], ref.qdot, rtol=0, atol=1e-12)
            assert sols.n_active[row] == ref.n_active
            if box is not None:
                np.testing.assert_array_equal(sols.lb[row], ref.lb)
                np.testing.assert_array_equal(sols.ub[row], ref.ub)
    if box is not None:
        assert np.count_nonzero(sols.n_active[1::2]) > 0  # twins with an active bound too


def test_a_twin_row_gets_its_own_box_when_the_box_reads_the_previous_rate(rows) -> None:
    """With acceleration limits the box depends on θ̇_prev: a twin with another θ̇_prev gets
    the box of that θ̇_prev, not a copy of the row before's."""
    robot, J, xi, q, _ = rows
    limits = qprr.JointLimits(robot.q_min, robot.q_max, 2.0, qddot_max=20.0)
    kernel = Kernel(qprr.Damped(rho=RHO), as_constraints(limits, robot.n), DaqpBackend(),
                    robot.n)
    deferred = DeferredChecks(kernel, 6, robot.n, size=2)
    prev_a, prev_b = np.zeros(robot.n), np.full(robot.n, 0.1)
    deferred.solve(J[0], xi[0], q[0], DT, 0, qdot_prev=prev_a)
    deferred.solve(J[0], xi[1], q[0], DT, 0, qdot_prev=prev_b, twin=True)
    sols, _, failing = deferred.flush()
    assert failing is None
    for row, prev in ((0, prev_a), (1, prev_b)):
        lb, ub = limits.bounds(q[0], DT, prev)
        np.testing.assert_array_equal(sols.lb[row], lb)
        np.testing.assert_array_equal(sols.ub[row], ub)
    assert not np.array_equal(sols.lb[0], sols.lb[1])


def test_a_twin_after_a_failed_solve_is_solved_afresh(rows) -> None:
    """DAQP drops its model after a failure: the next twin cannot keep a factorization that is
    gone, and is solved on a fresh model (a build, not a kept factorization)."""
    robot, J, xi, q, limits = rows
    daqp = DaqpBackend()
    kernel = _kernel(limits, daqp, robot.n)
    deferred = DeferredChecks(kernel, 6, robot.n, size=4)
    deferred.solve(J[0], xi[0], q[0], DT, 0)
    daqp.reset()  # (what a failed solve does)
    builds = daqp.builds
    deferred.solve(J[0], xi[1], q[0], DT, 0, twin=True)
    assert daqp.factorizations_kept == 0 and daqp.builds == builds + 1
    sols, _, failing = deferred.flush()
    assert failing is None
    ref = kernel.solve_checked(J[0], xi[1], *kernel.box(q[0], DT))
    np.testing.assert_allclose(sols.qdot[1], ref.qdot, rtol=0, atol=1e-12)
