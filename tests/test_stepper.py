"""qprr.Stepper (one resolved-rate step set up once): solve / rates / step / run / rates_at
against the one-call API (qprr.solve and a Python loop of it), on real MuJoCo models and real QP
solvers. Failures, the batched cross-check and bad input: test_stepper_errors.py.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from helpers import hsettings, robot, tol_for
from hypothesis import given
from hypothesis import strategies as st
from kernel_helpers import (
    DT,
    KINDS,
    RHO,
    assert_rows,
    assert_same,
    line_twists,
    make_variant,
    normalized,
    spd,
    tight_fraction,
    tight_limits,
)

import qprr
from qprr.fastpath import DaqpBackend
from qprr.stepper import Solutions, Stepper

# --- 1. Stepper.solve is qprr.solve ---------------------------------------------------------


# One wiring case each way (the kernel under both is the same; the backends × variants × limits
# of that kernel are tested in test_solve.py, test_variants.py and test_backends.py).
@pytest.mark.parametrize(("name", "kind", "limits_kind"),
                         [("panda", "moore_penrose", "tight"), ("ur5e", "damped_weighted", "none")])
def test_solve_equals_qprr_solve(name, kind, limits_kind):
    backend = "daqp"
    r = robot(name)
    variant = make_variant(kind, r.n)
    rng = np.random.default_rng(11)
    qs = [r.random_configuration(rng, margin=0.3) for _ in range(4)]
    problems = [(q, normalized(variant, r, q, rng.standard_normal(6))) for q in qs]
    free = np.array([variant.closed_form(r.jacobian(q), xi) for q, xi in problems])
    limits = {"none": None, "robot": qprr.JointLimits.from_robot(r),
              "tight": tight_limits(r, free, tight_fraction(variant, r))}[limits_kind]
    stepper = Stepper(r, variant, DT, limits=limits, solver=backend)
    assert stepper.backend.name == backend
    twin = qprr.fast_backend(backend)
    # Same kind of backend, same sequence of problems: bitwise.
    same_tol = 0.0
    solved = active = 0
    for i, (q, xi) in enumerate(problems):
        J = r.jacobian(q)
        # The first problem passes the stepper's own Jacobian buffer, the others a copy.
        J_in = stepper.jacobian(q) if i == 0 else J.copy()
        np.testing.assert_array_equal(J_in, J)
        kwargs = {"limits": limits, "q": q, "dt": DT}
        try:
            ref = qprr.solve(J, xi, variant, solver=backend, **kwargs)
        except qprr.QprrError as err:
            # Only an equality-constrained QP on the fat Panda J can be infeasible here.
            assert isinstance(err, qprr.InfeasibleError)
            assert limits is not None and name == "panda" and variant.equality_constrained
            with pytest.raises(qprr.InfeasibleError):
                stepper.solve(J_in, xi, q, DT)
            with pytest.raises(qprr.InfeasibleError):
                qprr.solve(J, xi, variant, solver=twin, **kwargs)
            continue
        sol = stepper.solve(J_in, xi, q, DT)
        same = qprr.solve(J, xi, variant, solver=twin, **kwargs)
        # The same kernel, the same kind of backend, the same sequence of problems: the same
        # Solution, field by field.
        assert_same(sol, same, same_tol, same_tol)
        # Against the qpsolvers path of the same solver: within the backend's accuracy.
        assert_same(sol, ref, qdot_tol=tol_for(backend), tol=1e-12)
        solved += 1
        active += sol.n_active
    assert solved >= 1
    if limits_kind == "tight":
        assert active >= solved  # a bound is active in every feasible problem
    if limits_kind == "none":
        assert active == 0


def test_solve_uses_the_stepper_dt_and_settings():
    r = robot("panda")
    lim = qprr.JointLimits.from_robot(r)
    s = Stepper(r, qprr.Damped(rho=RHO), 0.02, limits=lim)
    q = r.home.copy()
    q[0] = r.q_max[0] - 0.01  # joint 1 near its upper limit: the box depends on dt
    J, xi = r.jacobian(q), np.array([0.0, 0.3, 0.0, 0.5, 0.0, 1.0])
    for dt in (None, 0.02, 0.005):
        sol = s.solve(J, xi, q, dt)
        ref = qprr.solve(J, xi, qprr.Damped(rho=RHO), limits=lim, q=q,
                         dt=0.02 if dt is None else dt, solver=qprr.fast_backend("daqp"))
        assert_same(sol, ref, qdot_tol=1e-12, tol=1e-12)
    # The policy and the tolerance of the stepper are those of qprr.solve.
    s = Stepper(r, qprr.Damped(rho=RHO), DT, cross_check="off")
    sol = s.solve(J, xi)
    assert sol.closed_form is None and np.isnan(sol.deviation) and np.isnan(sol.tolerance)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, tolerance=1e-5)
    ref = qprr.solve(J, xi, qprr.Damped(rho=RHO), tolerance=1e-5)
    assert s.solve(J, xi).tolerance == ref.tolerance == pytest.approx(
        1e-5 * np.abs(ref.closed_form).max(), rel=1e-12, abs=0)  # chosen: no ATOL


def test_a_backend_instance_is_used_as_is():
    r = robot("ur5e")
    fast = DaqpBackend()
    s = Stepper(r, qprr.Damped(rho=RHO), DT, solver=fast)
    assert s.backend is fast
    s.rates(r.home, np.ones(6) * 0.1)
    assert fast.builds + fast.updates == 1


# --- 2. step and rates ----------------------------------------------------------------------


@pytest.mark.parametrize("frame", ["body", "spatial"])
@pytest.mark.parametrize("name", ["panda", "ur5e"])
def test_step_is_euler_of_rates_at_q(name, frame):
    r = robot(name)
    lim = qprr.JointLimits.from_robot(r)
    variant = qprr.DampedWeighted(W=spd(r.n), rho=RHO)
    stepping, rating, solving = (Stepper(r, variant, DT, limits=lim, frame=frame)
                                 for _ in range(3))
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, xi = r.random_configuration(rng, margin=0.2), 0.3 * rng.standard_normal(6)
        q_next, sol = stepping.step(q, xi)
        ref = rating.rates(q, xi)
        assert_same(sol, ref)
        np.testing.assert_array_equal(q_next, q + DT * ref.qdot)
        # rates(q, ξ) is solve() with the Jacobian at q in the stepper's frame.
        J = r.jacobian(q, frame)
        assert_same(ref, solving.solve(J, xi, q))
        assert ref.residual == pytest.approx(np.linalg.norm(J @ ref.qdot - xi), rel=1e-12)
        np.testing.assert_array_equal(stepping.jacobian(q), J)
        np.testing.assert_allclose(stepping.pose(), r.fk(q), rtol=0, atol=1e-15)
    # A per-call dt gives the box of that dt and the Euler step of that dt.
    q, xi = r.home, 0.3 * rng.standard_normal(6)
    q_next, sol = stepping.step(q, xi, dt=0.03)
    lb, ub = lim.bounds(q, 0.03)
    np.testing.assert_array_equal(sol.lb, lb)
    np.testing.assert_array_equal(sol.ub, ub)
    np.testing.assert_array_equal(q_next, q + 0.03 * sol.qdot)


@pytest.mark.parametrize("name", ["panda", "ur5e"])
def test_rates_meet_the_twist_in_the_stepper_frame_only(name):
    r = robot(name)
    q = r.home + 0.1
    xi = np.array([0.05, -0.1, 0.08, 0.3, -0.2, 0.4])
    for frame, other in (("body", "spatial"), ("spatial", "body")):
        sol = Stepper(r, qprr.MoorePenrose(), DT, frame=frame).rates(q, xi)
        np.testing.assert_allclose(r.jacobian(q, frame) @ sol.qdot, xi, atol=1e-10)
        assert np.linalg.norm(r.jacobian(q, other) @ sol.qdot - xi) > 1e-3


def test_earlier_solutions_are_not_overwritten():
    """A Solution (θ̇, box) handed out is not a view of a buffer that later steps reuse."""
    r = robot("panda")
    # A long step, so that the position limits shape the box (it differs from q1 to q2).
    s = Stepper(r, qprr.Damped(rho=RHO), 0.3, limits=qprr.JointLimits.from_robot(r))
    rng = np.random.default_rng(2)
    q1, q2 = r.random_configuration(rng), r.random_configuration(rng)
    box1, box2 = s.rates(q1, np.zeros(6)), s.rates(q2, np.zeros(6))
    assert not np.array_equal([box1.lb, box1.ub], [box2.lb, box2.ub])
    xi = 0.3 * rng.standard_normal(6)
    s.rates(q2, xi)  # the backend now keeps a model (and its buffers) for the next calls
    a = s.rates(q1, xi)
    kept = copy.deepcopy(a)
    s.rates(q2, -xi)
    s.run(q2, np.tile(xi, (3, 1)))
    assert_same(a, kept)


# --- 3. run is a loop of qprr.solve and Euler ------------------------------------------------


RUNS = [
    ("panda", "damped", "body"),
    ("panda", "damped_weighted", "body"),
    ("panda", "damped", "spatial"),
    ("ur5e", "moore_penrose", "body"),
    ("ur5e", "weighted", "spatial"),
    ("ur5e", "damped", "body"),
]


@pytest.mark.parametrize(("name", "kind", "frame"), RUNS)
def test_run_equals_a_loop_of_solve(name, kind, frame):
    r = robot(name)
    variant = make_variant(kind, r.n)
    q0 = r.home + (0.0 if name == "panda" else 0.2)
    xis = line_twists(r, q0, (0.1, 0.05, -0.08), frame=frame)
    _, free = Stepper(r, variant, DT, frame=frame).run(q0, xis)
    # Velocity limits at 50 % of the unconstrained peak rates, and the position limits.
    lim = qprr.JointLimits(r.q_min, r.q_max, 0.5 * np.abs(free.qdot).max(axis=0))
    Q, sols = Stepper(r, variant, DT, limits=lim, frame=frame).run(q0, xis)
    K = len(xis)
    assert Q.shape == (K + 1, r.n) and len(sols) == K
    np.testing.assert_array_equal(Q[0], q0)
    np.testing.assert_array_equal(Q[1:], Q[:-1] + DT * sols.qdot)
    assert (sols.n_active > 0).any() and (sols.n_active == 0).any()  # limits in part of the run

    q, qs, loop = q0, [q0], []
    for xi in xis:
        sol = qprr.solve(r.jacobian(q, frame), xi, variant, limits=lim, q=q, dt=DT,
                         solver="daqp")
        q = q + DT * sol.qdot
        qs.append(q)
        loop.append(sol)
    np.testing.assert_allclose(Q, np.array(qs), rtol=0, atol=1e-9)
    assert_rows(sols, loop, qdot_tol=1e-9, tol=1e-9)

    # Stepper.step in a loop (same backend kind, same problems): the same run.
    s = Stepper(r, variant, DT, limits=lim, frame=frame)
    q, qs, steps = q0, [q0], []
    for xi in xis:
        q, sol = s.step(q, xi)
        qs.append(q)
        steps.append(sol)
    np.testing.assert_allclose(Q, np.array(qs), rtol=0, atol=1e-13)
    assert_rows(sols, steps)

    for k in (0, 1, 37, K):
        head = sols.head(k)
        assert isinstance(head, Solutions) and len(head) == k
        np.testing.assert_array_equal(head.qdot, sols.qdot[:k])
        np.testing.assert_array_equal(head.n_active, sols.n_active[:k])
        np.testing.assert_array_equal(head.lb, sols.lb[:k])
        if k:
            assert_same(head[k - 1], sols[k - 1])


def test_run_without_limits_has_no_boxes():
    r = robot("panda")
    xis = line_twists(r, r.home, (0.05, 0.0, 0.05), steps=20)
    _, sols = Stepper(r, qprr.Damped(rho=RHO), DT).run(r.home, xis)
    assert sols.lb is None and sols.ub is None and sols[3].lb is None
    assert not sols.active.any() and (sols.n_active == 0).all()
    assert sols.solver == "daqp" and sols[0].solver == "daqp"
    assert (sols.deviation <= sols.tolerance).all()


def test_run_with_a_per_call_dt():
    r = robot("ur5e")
    lim = qprr.JointLimits.from_robot(r)
    xis = line_twists(r, r.home + 0.2, (0.05, 0.05, 0.0), steps=20)
    Q, sols = Stepper(r, qprr.Damped(rho=RHO), 0.5, limits=lim).run(r.home + 0.2, xis, dt=DT)
    Q2, sols2 = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim).run(r.home + 0.2, xis)
    np.testing.assert_array_equal(Q, Q2)
    np.testing.assert_array_equal(sols.ub, sols2.ub)


def test_run_with_no_twists():
    r = robot("panda")
    Q, sols = Stepper(r, qprr.Damped(rho=RHO), DT).run(r.home, np.zeros((0, 6)))
    np.testing.assert_array_equal(Q, r.home[None])
    assert len(sols) == 0


# --- 4. rates_at ----------------------------------------------------------------------------


@hsettings(6)
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(KINDS),
       name=st.sampled_from(["panda", "ur5e"]), tight=st.booleans())
def test_rates_at_equals_solve_row_by_row(seed, kind, name, tight):
    r = robot(name)
    variant = make_variant(kind, r.n)
    rng = np.random.default_rng(seed)
    K = 6
    qs = np.array([r.random_configuration(rng, margin=0.3) for _ in range(K)])
    xis = np.array([normalized(variant, r, q, rng.standard_normal(6)) for q in qs])
    free = np.array([variant.closed_form(r.jacobian(q), xi)
                     for q, xi in zip(qs, xis, strict=True)])
    lim = (tight_limits(r, free, tight_fraction(variant, r)) if tight
           else qprr.JointLimits.from_robot(r))
    refs = []
    ref_stepper = Stepper(r, variant, DT, limits=lim)
    for q, xi in zip(qs, xis, strict=True):
        try:
            refs.append(ref_stepper.solve(r.jacobian(q), xi, q))
        except qprr.InfeasibleError:
            assert variant.equality_constrained and name == "panda"
            break
    stepper = Stepper(r, variant, DT, limits=lim)
    if not refs:
        return  # a failure in row 0: see test_failure_at_the_first_step_keeps_its_type
    if len(refs) < K:
        with pytest.raises(qprr.InfeasibleError) as info:
            stepper.rates_at(qs, xis)
        assert info.value.step == len(refs)
        assert_rows(info.value.partial, refs)
        return
    sols = stepper.rates_at(qs, xis)
    assert_rows(sols, refs)
    # A per-call dt: the box of row k is that of θ_k and dt.
    sols = stepper.rates_at(qs, xis, dt=0.002)
    for k in range(K):
        lb, ub = lim.bounds(qs[k], 0.002)
        np.testing.assert_array_equal(sols.lb[k], lb)
        np.testing.assert_array_equal(sols.ub[k], ub)
    # One step per row: the box of row k is that of θ_k and dt[k].
    steps = np.geomspace(0.001, 0.5, K)
    sols = stepper.rates_at(qs, xis, dt=steps)
    for k in range(K):
        lb, ub = lim.bounds(qs[k], steps[k])
        np.testing.assert_array_equal(sols.lb[k], lb)
        np.testing.assert_array_equal(sols.ub[k], ub)
        assert_same(sols[k], Stepper(r, variant, limits=lim).rates(qs[k], xis[k], steps[k]),
                    1e-12, 1e-12)


def test_rates_at_in_the_spatial_frame():
    r = robot("ur5e")
    rng = np.random.default_rng(4)
    qs = np.array([r.random_configuration(rng, margin=0.3) for _ in range(4)])
    xis = 0.2 * rng.standard_normal((4, 6))
    sols = Stepper(r, qprr.MoorePenrose(), DT, frame="spatial").rates_at(qs, xis)
    for k in range(4):
        np.testing.assert_allclose(r.jacobian(qs[k], "spatial") @ sols.qdot[k], xis[k],
                                   atol=1e-10)


def test_active_mask_with_cross_check_off_uses_the_tolerance():
    r = robot("panda")
    q, xi = r.home, np.array([0.2, -0.1, 0.1, 0.3, 0.1, -0.2])
    J = r.jacobian(q)
    free = qprr.Damped(rho=RHO).closed_form(J, xi)
    cap = 2.0 * np.abs(free) + 0.1
    k = int(np.argmax(np.abs(free)))
    cap[k] = np.abs(free[k]) * (1 + 1e-5)  # 1e-5 inside the bound: active for tolerance 1e-3
    lim = qprr.JointLimits(np.full(r.n, -np.inf), np.full(r.n, np.inf), cap)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim, cross_check="off", tolerance=1e-3)
    one = s.solve(J, xi)
    ref = qprr.solve(J, xi, qprr.Damped(rho=RHO), limits=lim, cross_check="off",
                     tolerance=1e-3)
    np.testing.assert_array_equal(one.active, ref.active)
    assert one.active[k]
    np.testing.assert_array_equal(s.rates_at(q[None], xi[None]).active[0], ref.active)
