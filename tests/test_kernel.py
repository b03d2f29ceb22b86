"""qprr.kernel, the step kernel: the box (the intersection of the constraints), the QP through the
backend, the bound check of its answer, and the failure policy (the exact fallback, and the
errors raised when there is none); as_constraints and euler.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import robot
from kernel_helpers import DT, RHO, FailingBackend

import qprr
from qprr.backends import backend
from qprr.constraints import Constraint
from qprr.fastpath import DaqpBackend
from qprr.kernel import BOUND_SLACK, Kernel, as_constraints, euler

# --- backends that misbehave on purpose -----------------------------------------------------


@pytest.mark.parametrize("variant", [qprr.MoorePenrose(), qprr.Weighted()], ids=["mp", "weighted"])
def test_solver_failure_on_a_least_squares_qp_is_a_solver_error(variant):
    r = robot("planar3r")
    J = r.jacobian(r.home)
    xi = np.array([0.1, 0.2, 0.05, 0.0, 0.0, 0.3])  # v_z ≠ 0: Jθ̇ = ξ has no solution at all
    lim = qprr.JointLimits.from_robot(r)
    # The least-squares problem is perfectly solvable under these limits ...
    qprr.solve(J, xi, variant, limits=lim, q=r.home, dt=0.01)
    # ... so a failing backend must surface as the SolverError it is, not as infeasibility.
    with pytest.raises(qprr.SolverError):
        qprr.solve(J, xi, variant, limits=lim, q=r.home, dt=0.01, solver=FailingBackend(),
                   fallback=False)
    # With the default failure policy the exact fallback answers, and says so.
    sol = qprr.solve(J, xi, variant, limits=lim, q=r.home, dt=0.01, solver=FailingBackend())
    assert sol.solver == "daqp"
    assert sol.fallback.startswith("always_fails: ")


def test_solver_failure_on_an_equality_qp_that_is_feasible_is_a_solver_error():
    r = robot("panda")
    J = r.jacobian(r.home)
    lim = qprr.JointLimits.from_robot(r)
    with pytest.raises(qprr.SolverError) as info:
        qprr.solve(J, 0.01 * np.ones(6), qprr.MoorePenrose(), limits=lim, q=r.home, dt=0.01,
                   solver=FailingBackend(), fallback=False)
    assert info.value.solver == "always_fails"


class Overshooting(qprr.Backend):
    """A real DaqpBackend whose answer is pushed ``by`` beyond the upper bound of the joint with
    the largest |θ̇| (a box is required): a backend that ignores its box."""

    name = "overshoot"

    def __init__(self, by: float = 1e-3) -> None:
        self.inner = DaqpBackend()
        self.settings = self.inner.settings
        self.by = by
        self.calls = 0

    def solve(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        assert lb is not None and ub is not None
        result = self.inner.solve(P, q, A, b, lb, ub, initvals)
        self.calls += 1
        x = result.x.copy()
        j = int(np.argmax(np.abs(x)))
        x[j] = ub[j] + self.by * max(1.0, abs(ub[j]))
        return dataclasses.replace(result, x=x)


def _boxed_problem():
    """A UR5e problem under velocity limits: (J, ξ, limits)."""
    r = robot("ur5e")
    q = r.home + 0.2
    J, xi = r.jacobian(q), np.array([0.1, 0.0, -0.1, 0.2, 0.3, 0.0])
    lim = qprr.JointLimits(np.full(r.n, -np.inf), np.full(r.n, np.inf), 2.0)
    return J, xi, lim


# --- the bound check and the failure policy -------------------------------------------------


def test_an_answer_beyond_the_box_is_a_solver_error():
    J, xi, lim = _boxed_problem()
    v = qprr.Damped(rho=RHO)
    with pytest.raises(qprr.SolverError, match="beyond its bounds") as info:
        qprr.solve(J, xi, v, limits=lim, solver=Overshooting(), fallback=False)
    assert info.value.solver == "overshoot"
    # The default policy: the exact fallback (daqp) answers, and says why.
    sol = qprr.solve(J, xi, v, limits=lim, solver=Overshooting())
    ref = qprr.solve(J, xi, v, limits=lim, solver="daqp")
    assert sol.solver == "daqp"
    assert sol.fallback.startswith("overshoot: ")
    assert "beyond its bounds" in sol.fallback
    assert (sol.lb <= sol.qdot).all() and (sol.qdot <= sol.ub).all()
    # the fallback solves the equilibrated QP: the same answer to round-off
    np.testing.assert_allclose(sol.qdot, ref.qdot, rtol=0,
                               atol=1e-12 * max(1.0, float(np.abs(ref.qdot).max())))
    assert ref.fallback is None
    # The Stepper applies the same policy.
    r = robot("ur5e")
    s = qprr.Stepper(r, v, DT, limits=lim, solver=Overshooting())
    sol = s.solve(J, xi)
    assert sol.solver == "daqp" and sol.fallback.startswith("overshoot: ")


def test_an_answer_beyond_the_box_by_less_than_the_slack_is_accepted():
    J, xi, lim = _boxed_problem()
    sol = qprr.solve(J, xi, qprr.Damped(rho=RHO), limits=lim,
                     solver=Overshooting(by=0.5 * BOUND_SLACK), fallback=False,
                     cross_check="off")
    assert sol.solver == "overshoot" and sol.fallback is None
    assert sol.qdot.max() > sol.ub.max()  # beyond, by round-off


def test_kernel_solve_raises_for_an_answer_beyond_the_box():
    J, xi, lim = _boxed_problem()
    k = Kernel(qprr.Damped(rho=RHO), [lim], Overshooting(), J.shape[1])
    lb, ub = k.box(None, None)
    with pytest.raises(qprr.SolverError, match="beyond its bounds"):
        k.solve(J, xi, lb, ub)
    x = k.solve(J, xi, lb, ub, DaqpBackend()).x  # another backend, same box
    assert (lb <= x).all() and (x <= ub).all()


class Ceiling(Constraint):
    """θ̇ ≤ cap on every joint, with no lower bound (a one-sided box of the caller's)."""

    def __init__(self, n: int, cap: float) -> None:
        self._n, self.cap = n, cap

    @property
    def n(self) -> int:
        return self._n

    def rate_bounds(self, q, dt, out=None):
        lb, ub = np.full(self._n, -np.inf), np.full(self._n, self.cap)
        if out is not None:
            out[0], out[1] = lb, ub
            return out[0], out[1]
        return lb, ub


def test_a_one_sided_box_is_checked_on_its_finite_side():
    """An upper bound whose lower one is −inf is checked all the same (its slack is relative to
    |ub| alone, not to max(|lb|, |ub|) = inf)."""
    J, xi, _ = _boxed_problem()
    lim, at = Ceiling(J.shape[1], 0.05), {"q": np.zeros(J.shape[1]), "dt": DT}
    with pytest.raises(qprr.SolverError, match="beyond its bounds"):
        qprr.solve(J, xi, qprr.Damped(rho=RHO), limits=lim, solver=Overshooting(),
                   fallback=False, **at)
    sol = qprr.solve(J, xi, qprr.Damped(rho=RHO), limits=lim, solver=Overshooting(), **at)
    assert sol.solver == "daqp" and (sol.qdot <= 0.05 + 1e-12).all()


class LooseOvershooting(Overshooting):
    """Answers 1e-6 beyond the box, with a cross-check tolerance of 1e-3 (relative) that
    they pass: only the bound check can find them."""

    def __init__(self) -> None:
        super().__init__(by=1e-6)

    @property
    def tolerance(self) -> float:
        return 1e-3


def _run_setup(**kw):
    """A UR5e Stepper on LooseOvershooting, and 12 twists."""
    r = robot("ur5e")
    lim = qprr.JointLimits(np.full(r.n, -np.inf), np.full(r.n, np.inf), 0.3)
    s = qprr.Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim, solver=LooseOvershooting(),
                     **kw)
    xi = np.tile([0.1, 0.0, -0.1, 0.2, 0.3, 0.0], (12, 1))
    return r, s, xi


def test_stepper_run_checks_every_answers_bounds_with_its_block():
    r, s, xi = _run_setup()
    _, sols = s.run(r.home + 0.2, xi)
    assert len(sols) == 12
    assert all(f and f.startswith("overshoot: ") and "beyond its bounds" in f
               for f in sols.fallback)
    assert (sols.qdot <= sols.ub + 1e-12).all() and (sols.qdot >= sols.lb - 1e-12).all()
    # The same answers as each step solved and checked at once.
    r2, s2, _ = _run_setup()
    q2 = r2.home + 0.2
    for k in range(12):
        q2, sol = s2.step(q2, xi[k])
        np.testing.assert_allclose(sol.qdot, sols.qdot[k], rtol=0, atol=1e-12)


@pytest.mark.parametrize("policy", ["raise", "warn"])
def test_an_answer_beyond_the_box_in_a_block_is_a_solver_error_under_any_policy(policy):
    """Without the fallback, a block's answer beyond its box ends the run with the SolverError
    of a backend's failure (no cross-check policy keeps it), the steps before it kept."""
    r, s, xi = _run_setup(fallback=False, cross_check=policy)
    with pytest.raises(qprr.SolverError, match="beyond its bounds") as info:
        s.run(r.home + 0.2, xi)
    assert info.value.step == 0 and len(info.value.partial[1]) == 0


def test_resolved_rate_checks_every_answers_bounds():
    r = robot("ur5e")
    lim = qprr.JointLimits(np.full(r.n, -np.inf), np.full(r.n, np.inf), 0.3)
    g0 = r.fk(r.home + 0.2)
    g1 = g0.copy()
    g1[:3, 3] += [0.05, 0.0, -0.05]
    path = qprr.StraightLine(g0, g1, duration=0.05)
    for step in ("euler", "rk4"):
        traj = qprr.resolved_rate(r, path, r.home + 0.2, qprr.Damped(rho=RHO), dt=0.01,
                                  limits=lim, solver=LooseOvershooting(), integrator=step)
        assert (np.abs(traj.qdot) <= 0.3 + 1e-12).all()
        with pytest.raises(qprr.SolverError, match="beyond its bounds") as info:
            qprr.resolved_rate(r, path, r.home + 0.2, qprr.Damped(rho=RHO), dt=0.01,
                               limits=lim, solver=LooseOvershooting(), fallback=False,
                               integrator=step)
        assert info.value.step == 0


# --- the box: the intersection of every constraint ------------------------------------------


class Floor(Constraint):
    """θ̇_j ≥ low on one joint (a constraint of the caller's, not a JointLimits)."""

    def __init__(self, n: int, j: int, low: float) -> None:
        self._n, self.j, self.low = n, j, low

    @property
    def n(self) -> int:
        return self._n

    def rate_bounds(self, q, dt, out=None):
        lb, ub = np.full(self._n, -np.inf), np.full(self._n, np.inf)
        lb[self.j] = self.low
        if out is not None:
            out[0], out[1] = lb, ub
            return out[0], out[1]
        return lb, ub


def test_box_intersects_several_constraints():
    r = robot("panda")
    n = r.n
    q = r.home.copy()
    q[0] = r.q_max[0] - 0.002  # joint 1 near its upper position limit
    a = qprr.JointLimits.from_robot(r)
    caps = np.linspace(0.5, 2.0, n)
    b = qprr.JointLimits(np.full(n, -np.inf), np.full(n, np.inf), caps)
    c = Floor(n, 3, -0.25)
    k = Kernel(qprr.Damped(rho=RHO), [a, b, c], backend("daqp"), n)
    lb, ub = k.box(q, DT)
    boxes = [x.bounds(q, DT) for x in (a, b, c)]
    np.testing.assert_array_equal(lb, np.max([x[0] for x in boxes], axis=0))
    np.testing.assert_array_equal(ub, np.min([x[1] for x in boxes], axis=0))
    assert lb[3] == -0.25 and ub[0] < caps[0]  # each constraint shapes part of the box
    out = np.full((2, n), np.nan)
    lb2, ub2 = k.box(q, DT, out=out)
    assert np.shares_memory(lb2, out) and np.shares_memory(ub2, out)
    np.testing.assert_array_equal(out, [lb, ub])
    # Velocity-only constraints need neither q nor dt.
    vel = Kernel(qprr.Damped(rho=RHO), [b, qprr.JointLimits(np.full(n, -np.inf),
                                                            np.full(n, np.inf), 1.0)],
                 backend("daqp"), n)
    lb, ub = vel.box(None, None)
    np.testing.assert_array_equal(ub, np.minimum(caps, 1.0))
    np.testing.assert_array_equal(lb, -np.minimum(caps, 1.0))
    # No constraints: no box.
    assert Kernel(qprr.Damped(), [], backend("daqp"), n).box(q, DT) == (None, None)
    # qprr.solve passes the intersection to the backend and reports it.
    J, xi = r.jacobian(q), np.array([0.1, 0.0, 0.05, 0.0, 0.2, -0.1])
    sol = qprr.solve(J, xi, qprr.Damped(rho=RHO), limits=[a, b, c], q=q, dt=DT)
    lb, ub = k.box(q, DT)
    np.testing.assert_array_equal(sol.lb, lb)
    np.testing.assert_array_equal(sol.ub, ub)
    assert (lb - 1e-12 <= sol.qdot).all() and (sol.qdot <= ub + 1e-12).all()


def test_an_empty_intersection_is_infeasible_naming_the_joints():
    r = robot("panda")
    n = r.n
    lim = qprr.JointLimits(np.full(n, -np.inf), np.full(n, np.inf), 0.2, names=list(r.joint_names))
    k = Kernel(qprr.Damped(rho=RHO), [lim, Floor(n, 4, 0.5)], backend("daqp"), n)
    with pytest.raises(qprr.InfeasibleError, match="no feasible rate") as info:
        k.box(r.home, DT)
    assert info.value.joints == [r.joint_names[4]]
    np.testing.assert_array_equal(info.value.values, [[0.5, 0.2]])
    assert r.joint_names[4] in str(info.value)
    with pytest.raises(qprr.InfeasibleError) as info:
        qprr.solve(r.jacobian(r.home), np.zeros(6), qprr.Damped(rho=RHO),
                   limits=[lim, Floor(n, 4, 0.5)], q=r.home, dt=DT)
    assert info.value.joints == [r.joint_names[4]]


# --- as_constraints, euler ------------------------------------------------------------------


def test_as_constraints():
    lim = qprr.JointLimits(-np.ones(3), np.ones(3), 1.0)
    other = Floor(3, 0, -1.0)
    assert as_constraints(None, 3) == []
    assert as_constraints(lim, 3) == [lim]
    assert as_constraints([lim, other], 3) == [lim, other]
    assert as_constraints((other,), 3) == [other]
    assert as_constraints([], 3) == []


@pytest.mark.parametrize("bad", [{"qdot_max": 1.0}, "limits", 3, np.ones(3), object()])
def test_as_constraints_refuses_what_is_not_a_constraint(bad):
    lim = qprr.JointLimits(-np.ones(3), np.ones(3), 1.0)
    for limits in (bad, [bad], [lim, bad]):
        with pytest.raises(qprr.InputError, match="Constraint") as info:
            as_constraints(limits, 3)
        assert info.value.argument == "limits"


def test_as_constraints_refuses_the_wrong_number_of_joints():
    with pytest.raises(qprr.InputError, match="has 3 joints but the problem has 7") as info:
        as_constraints([qprr.JointLimits(-np.ones(3), np.ones(3))], 7)
    assert info.value.argument == "limits"


def test_euler():
    q = np.array([0.1, -0.2, 0.3])
    qdot = np.array([1.0, 2.0, -4.0])
    q_next = euler(q, 0.01, qdot)
    np.testing.assert_array_equal(q_next, q + 0.01 * qdot)
    np.testing.assert_array_equal(q, [0.1, -0.2, 0.3])  # a new array, q untouched
    assert q_next is not q
    np.testing.assert_array_equal(euler(q, 0.0, qdot), q)
