"""qprr.Stepper (one resolved-rate step set up once) against the one-call API it must agree with.

Stepper.solve / rates / step / run / rates_at are compared with qprr.solve and a Python loop of
it (real MuJoCo models, real QP solvers); and the kernels the Stepper is built on:
JointLimits.rate_bounds against JointLimits.bounds, Robot.jacobian_into / last_pose / pickling,
Variant.closed_form_batch and cross_check_batch against their one-problem forms, and
DaqpBackend's kept buffers.
"""

from __future__ import annotations

import copy
import dataclasses
import pickle
import warnings

import numpy as np
import pytest
from helpers import hsettings, pose, robot, rot, tol_for
from hypothesis import given
from hypothesis import strategies as st

import qprr
from qprr import lie
from qprr.backends import EXACT_BACKENDS
from qprr.cross_check import cross_check
from qprr.fastpath import DaqpBackend
from qprr.stepper import Solutions, Stepper


def cross_check_batch(v, J, xi, X, LB, UB, tol):
    """(closed, deviation, tolerance, problems, active) of qprr.cross_check.cross_check."""
    c = cross_check(v, J, xi, X, LB, UB, tol)
    return c.closed, c.deviation, c.tolerance, c.problems, c.active


DT = 0.01
RHO = 0.05
INSTALLED = qprr.installed_backends()
#: Backends the Stepper is run with: daqp by name (a fresh fast-path backend), the iterative
#: ones as fast_backend instances, quadprog as the cached qpsolvers backend.
BACKENDS = [b for b in ("daqp", "proxqp", "osqp", "quadprog") if b in INSTALLED]
KINDS = ["moore_penrose", "damped", "weighted", "damped_weighted"]





def spd(n: int, seed: int = 3) -> np.ndarray:
    """A fixed SPD joint weight with eigenvalues in [0.5, 2]."""
    rng = np.random.default_rng(seed)
    Q, R = np.linalg.qr(rng.standard_normal((n, n)))
    Q = Q * np.sign(np.diag(R))
    W = Q @ np.diag(np.exp(rng.uniform(np.log(0.5), np.log(2.0), n))) @ Q.T
    return 0.5 * (W + W.T)


def make_variant(kind: str, n: int) -> qprr.Variant:
    return {
        "moore_penrose": lambda: qprr.MoorePenrose(),
        "damped": lambda: qprr.Damped(rho=RHO),
        "weighted": lambda: qprr.Weighted(W=spd(n)),
        "damped_weighted": lambda: qprr.DampedWeighted(W=spd(n), rho=2 * RHO),
    }[kind]()


def stepper_solver(name: str):
    """What the Stepper gets for a backend name (see BACKENDS)."""
    if name == "daqp":
        return "daqp"
    if name == "quadprog":
        return qprr.get_backend("quadprog")
    return qprr.fast_backend(name)


def twin_solver(name: str) -> qprr.Backend:
    """A fresh backend of the kind stepper_solver(name) gives the Stepper: fed the same problems
    in the same order, it must give the same answers."""
    if name == "quadprog":
        return qprr.get_backend("quadprog")
    return qprr.fast_backend(name)


def line_twists(r: qprr.Robot, q0: np.ndarray, dp, angle: float = 0.3,
                frame: str = "body", steps: int = 100) -> np.ndarray:
    """The K = steps twists of a straight line (quintic timing) from g(q0), sampled every DT."""
    g0 = r.fk(q0)
    g1 = pose(rot((0.3, -0.5, 1.0), angle) @ g0[:3, :3], g0[:3, 3] + np.asarray(dp))
    waypoints = qprr.StraightLine(g0, g1, duration=steps * DT).sample(DT)
    xi = waypoints.twists("log", frame)
    assert xi.shape == (steps, 6)
    return xi


def assert_same(a: qprr.Solution, b: qprr.Solution, qdot_tol: float = 0.0,
                tol: float = 0.0) -> None:
    """Two Solutions agree: θ̇ within qdot_tol·max(1, ‖θ̇‖∞), the closed form, tolerance and
    residual within tol relative, the boxes bitwise, the active set exactly (tol = qdot_tol =
    0: every field bitwise but the solve time)."""
    scale = max(1.0, float(np.abs(b.qdot).max()))
    assert a.solver == b.solver
    np.testing.assert_allclose(a.qdot, b.qdot, rtol=0, atol=qdot_tol * scale)
    if b.closed_form is None:
        assert a.closed_form is None
        assert np.isnan(a.deviation) and np.isnan(b.deviation)
    else:
        cscale = max(1.0, float(np.abs(b.closed_form).max()))
        np.testing.assert_allclose(a.closed_form, b.closed_form, rtol=0, atol=tol * cscale)
        assert abs(a.deviation - b.deviation) <= qdot_tol * scale + tol * cscale
        assert a.deviation <= a.tolerance
        np.testing.assert_allclose(a.tolerance, b.tolerance, rtol=tol, atol=0)
    np.testing.assert_array_equal(a.active, b.active)
    assert a.n_active == b.n_active
    assert abs(a.residual - b.residual) <= 10 * (qdot_tol + tol) * scale
    for x, y in ((a.lb, b.lb), (a.ub, b.ub)):
        if y is None:
            assert x is None
        else:
            np.testing.assert_array_equal(x, y)


def assert_rows(sols: Solutions, refs: list[qprr.Solution], qdot_tol: float = 1e-12,
                tol: float = 1e-12) -> None:
    """Solutions row by row against a list of Solutions."""
    assert len(sols) == len(refs)
    for k, ref in enumerate(refs):
        row = sols[k]
        assert isinstance(row, qprr.Solution)
        assert_same(row, ref, qdot_tol, tol)
    np.testing.assert_array_equal(sols.n_active, [s.n_active for s in refs])


class Perturbing(qprr.Backend):
    """A real DaqpBackend whose answer x to call number ``bad`` (0-based) becomes
    scale·x + shift (default x + 1e-3): a wrong QP answer the cross-check must catch. (Not a
    mock: every x comes from DAQP.)"""

    name = "daqp"

    def __init__(self, bad: int, shift: float = 1e-3, scale: float = 1.0) -> None:
        self.inner = DaqpBackend()
        self.settings = self.inner.settings
        self.bad, self.shift, self.scale = bad, shift, scale
        self.calls = 0

    def solve(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        result = self.inner.solve(P, q, A, b, lb, ub, initvals)
        if self.calls == self.bad:
            result = dataclasses.replace(result, x=self.scale * result.x + self.shift)
        self.calls += 1
        return result

    def reset(self) -> None:
        self.inner.reset()


def normalized(v: qprr.Variant, r: qprr.Robot, q: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """ξ scaled so that the variant's unconstrained rates at q peak at 1 rad/s."""
    return xi / np.abs(v.closed_form(r.jacobian(q), xi)).max()


def tight_limits(r: qprr.Robot, free: np.ndarray, frac: float = 0.5) -> qprr.JointLimits:
    """The robot's position limits, and velocity limits that cap the fastest joint of each row
    of the unconstrained rates ``free`` (K×n) at ``frac`` of its rate there (so that a bound is
    active in every row), the other joints at 2·peak + 0.1."""
    a = np.abs(free)
    cap = 2.0 * a.max(axis=0) + 0.1
    for k, j in enumerate(a.argmax(axis=1)):
        cap[j] = min(cap[j], frac * a[k, j])
    return qprr.JointLimits(r.q_min, r.q_max, cap, names=list(r.joint_names))


def tight_fraction(v: qprr.Variant, r: qprr.Robot) -> float:
    """50 %, but 90 % for the equality-constrained QP of the fat Panda J (its one-dimensional
    null space cannot take more; even so some problems are infeasible)."""
    return 0.9 if v.equality_constrained and r.n > 6 else 0.5


# --- 1. Stepper.solve is qprr.solve ---------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("limits_kind", ["none", "robot", "tight"])
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", ["panda", "ur5e"])
def test_solve_equals_qprr_solve(name, kind, limits_kind, backend):
    r = robot(name)
    variant = make_variant(kind, r.n)
    rng = np.random.default_rng(11)
    qs = [r.random_configuration(rng, margin=0.3) for _ in range(4)]
    problems = [(q, normalized(variant, r, q, rng.standard_normal(6))) for q in qs]
    free = np.array([variant.closed_form(r.jacobian(q), xi) for q, xi in problems])
    limits = {"none": None, "robot": qprr.JointLimits.from_robot(r),
              "tight": tight_limits(r, free, tight_fraction(variant, r))}[limits_kind]
    stepper = Stepper(r, variant, DT, limits=limits, solver=stepper_solver(backend))
    assert stepper.backend.name == backend
    twin = twin_solver(backend)
    # Same kind of backend, same sequence of problems: bitwise for the exact ones (ProxQP and
    # OSQP are reproducible to about 1e-16 only).
    same_tol = 0.0 if backend in EXACT_BACKENDS else 1e-12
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


# --- 5. a failure mid-run keeps what was computed -------------------------------------------


def _assert_partial(err: qprr.QprrError, k: int, clean: tuple[np.ndarray, Solutions]) -> None:
    """err.partial == (q[:k+1], k solutions), equal to a run that stopped before step k."""
    assert err.step == k
    Qp, solp = err.partial
    Qc, solc = clean
    assert Qp.shape == Qc.shape == (k + 1, Qc.shape[1])
    assert isinstance(solp, Solutions) and len(solp) == k
    np.testing.assert_allclose(Qp, Qc, rtol=0, atol=1e-13)
    assert_rows(solp, [solc[i] for i in range(k)])


def test_moore_penrose_through_a_singularity():
    r = robot("ur5e")
    q_a = np.array([0.0, -1.3, 1.6, -1.8, -0.3, 0.4])  # docs/examples/singularity.py
    q_b = q_a + np.array([0.0, 0.0, 0.0, 0.0, 0.6, 0.0])  # only θ5 moves: −0.3 → 0.3
    xis = qprr.StraightLine(r.fk(q_a), r.fk(q_b), duration=1.0).sample(DT).twists("log", "body")
    with pytest.raises(qprr.SingularJacobianError) as info:
        Stepper(r, qprr.MoorePenrose(), DT).run(q_a, xis)
    err = info.value
    k = err.step
    assert k == 50  # θ5 = 0 at t = 0.5 s
    assert abs(err.partial[0][-1, 4]) < 1e-9 and err.sigma_min < 1e-6
    _assert_partial(err, k, Stepper(r, qprr.MoorePenrose(), DT).run(q_a, xis[:k]))
    # rates_at at those configurations stops at the same row.
    Qc, _ = Stepper(r, qprr.MoorePenrose(), DT).run(q_a, xis[:k])
    qs = np.vstack([Qc, Qc[-1:]])
    with pytest.raises(qprr.SingularJacobianError) as info:
        Stepper(r, qprr.MoorePenrose(), DT).rates_at(qs, xis[:k + 2])
    assert info.value.step == k and len(info.value.partial) == k
    # Damped goes through.
    Q, sols = Stepper(r, qprr.Damped(rho=RHO), DT).run(q_a, xis)
    assert len(sols) == len(xis) and np.isfinite(Q).all()


def test_infeasible_velocity_limits_mid_run():
    r = robot("panda")
    xis = line_twists(r, r.home, (0.1, 0.05, -0.08))
    _, free = Stepper(r, qprr.Damped(rho=RHO), DT).run(r.home, xis)
    lim = qprr.JointLimits(r.q_min, r.q_max, 0.2 * np.abs(free.qdot).max(),
                           names=list(r.joint_names))
    with pytest.raises(qprr.InfeasibleError) as info:
        Stepper(r, qprr.MoorePenrose(), DT, limits=lim).run(r.home, xis)
    err = info.value
    assert 0 < err.step < len(xis) and err.joints
    assert "Damped" in str(err)
    _assert_partial(err, err.step,
                    Stepper(r, qprr.MoorePenrose(), DT, limits=lim).run(r.home, xis[:err.step]))


def test_failure_at_the_first_step_keeps_its_type():
    r = robot("panda")
    q0 = r.home.copy()
    q0[3] = 0.5  # joint4 ∈ [−3.07, −0.07]
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=qprr.JointLimits.from_robot(r))
    with pytest.raises(qprr.InfeasibleError) as info:
        s.run(q0, np.full((3, 6), 0.01))
    assert info.value.step == 0
    np.testing.assert_array_equal(info.value.partial[0], q0[None])
    assert len(info.value.partial[1]) == 0
    with pytest.raises(qprr.InfeasibleError):
        s.rates_at(q0[None], np.full((1, 6), 0.01))


# --- 6. a wrong QP answer is caught by the batched cross-check -------------------------------


BAD = 7


def _perturbed_run(policy: str, limits: qprr.JointLimits | None = None):
    r = robot("panda")
    xis = line_twists(r, r.home, (0.1, 0.05, -0.08), steps=20)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=limits, solver=Perturbing(BAD), fallback=False,
                cross_check=policy)
    clean = Stepper(r, qprr.Damped(rho=RHO), DT, limits=limits).run(r.home, xis)
    return s, xis, clean


@pytest.mark.parametrize("with_limits", [False, True])
def test_run_cross_check_raise(with_limits):
    lim = qprr.JointLimits.from_robot(robot("panda")) if with_limits else None
    s, xis, clean = _perturbed_run("raise", lim)
    # A wrong answer fails its check, or (pushed beyond an active bound) the bound check.
    with pytest.raises((qprr.CrossCheckError, qprr.SolverError)) as info:
        s.run(robot("panda").home, xis)
    if isinstance(info.value, qprr.CrossCheckError):
        assert info.value.deviation > info.value.tolerance
    else:
        assert "beyond its bounds" in str(info.value)
    _assert_partial(info.value, BAD, (clean[0][:BAD + 1], clean[1].head(BAD)))


def test_run_cross_check_warn_and_off():
    s, xis, clean = _perturbed_run("warn")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Q, sols = s.run(robot("panda").home, xis)
    assert [w.category for w in caught] == [qprr.CrossCheckWarning]
    assert caught[0].filename == __file__  # the warning points at the caller, not at qprr
    assert len(sols) == len(xis) and Q.shape == (len(xis) + 1, 7)
    bad = sols.deviation > sols.tolerance
    assert np.flatnonzero(bad).tolist() == [BAD]
    np.testing.assert_allclose(sols.qdot[BAD], sols.closed_form[BAD] + 1e-3, atol=1e-9)
    np.testing.assert_allclose(Q[:BAD + 1], clean[0][:BAD + 1], atol=1e-13)

    s, xis, _ = _perturbed_run("off")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Q, sols = s.run(robot("panda").home, xis)
    assert len(sols) == len(xis) and sols.closed_form is None
    assert np.isnan(sols.deviation).all() and sols[BAD].closed_form is None


def test_rates_at_cross_check():
    r = robot("panda")
    rng = np.random.default_rng(8)
    qs = np.array([r.random_configuration(rng, margin=0.3) for _ in range(5)])
    xis = 0.3 * rng.standard_normal((5, 6))
    with pytest.raises(qprr.CrossCheckError) as info:
        Stepper(r, qprr.Damped(rho=RHO), DT, solver=Perturbing(3), fallback=False).rates_at(qs, xis)
    assert info.value.step == 3
    assert_rows(info.value.partial,
                [Stepper(r, qprr.Damped(rho=RHO), DT).solve(r.jacobian(q), xi)
                 for q, xi in zip(qs[:3], xis[:3], strict=True)])


def test_single_step_cross_check():
    r = robot("ur5e")
    J, xi = r.jacobian(r.home + 0.2), np.array([0.1, 0.0, -0.1, 0.2, 0.3, 0.0])
    s = Stepper(r, qprr.Damped(rho=RHO), DT, solver=Perturbing(1), fallback=False)
    s.solve(J, xi)
    with pytest.raises(qprr.CrossCheckError):
        s.solve(J, xi)
    s.solve(J, xi)  # a good answer again

    s = Stepper(r, qprr.Damped(rho=RHO), DT, solver=Perturbing(0), fallback=False,
                cross_check="warn")
    with pytest.warns(qprr.CrossCheckWarning) as record:
        sol = s.solve(J, xi)
    assert len(record) == 1 and sol.deviation > sol.tolerance
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s.solve(J, xi)

    s = Stepper(r, qprr.Damped(rho=RHO), DT, solver=Perturbing(0), fallback=False,
                cross_check="off")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, sol = s.step(r.home + 0.2, xi)
    assert sol.closed_form is None and np.isnan(sol.deviation)


# --- 7. bad input gets typed errors ---------------------------------------------------------


def raises_input(argument: str, fn, *args, **kwargs) -> qprr.InputError:
    with pytest.raises(qprr.InputError) as info:
        fn(*args, **kwargs)
    assert isinstance(info.value, ValueError)
    assert info.value.argument == argument, info.value
    return info.value


def test_constructor_errors():
    r = robot("panda")
    v = qprr.Damped(rho=RHO)
    raises_input("variant", Stepper, r, "damped", DT)
    raises_input("frame", Stepper, r, v, DT, frame="world")
    raises_input("cross_check", Stepper, r, v, DT, cross_check="maybe")
    raises_input("limits", Stepper, r, v, DT, limits=qprr.JointLimits.from_robot(robot("ur5e")))
    for dt in (0.0, -0.01, np.nan, np.inf, "fast"):
        raises_input("dt", Stepper, r, v, dt)
    raises_input("W", Stepper, r, qprr.DampedWeighted(W=np.eye(5)), DT)
    raises_input("Wx", Stepper, r, qprr.Damped(rho=RHO, Wx=np.eye(3)), DT)
    raises_input("W", Stepper, r, qprr.Weighted(W=np.eye(5)), DT)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_inputs(bad):
    r = robot("panda")
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=qprr.JointLimits.from_robot(r))
    q, xi, J = r.home, np.full(6, 0.1), r.jacobian(r.home)
    q_bad, xi_bad, J_bad = q.copy(), xi.copy(), J.copy()
    q_bad[2], xi_bad[4], J_bad[3, 1] = bad, bad, bad
    for method in (s.rates, s.step):
        raises_input("q", method, q_bad, xi)
        raises_input("xi", method, q, xi_bad)
    raises_input("q", s.jacobian, q_bad)
    raises_input("q", s.solve, J, xi, q_bad)
    raises_input("xi", s.solve, J, xi_bad, q)
    raises_input("J", s.solve, J_bad, xi, q)
    xis = np.full((4, 6), 0.01)
    xis_bad = xis.copy()
    xis_bad[2, 1] = bad
    raises_input("q0", s.run, q_bad, xis)
    raises_input("xi", s.run, q, xis_bad)
    qs = np.tile(q, (4, 1))
    qs_bad = qs.copy()
    qs_bad[1, 0] = bad
    raises_input("q", s.rates_at, qs_bad, xis)
    raises_input("xi", s.rates_at, qs, xis_bad)


def test_wrong_shapes():
    r = robot("panda")
    s = Stepper(r, qprr.Damped(rho=RHO), DT)
    q, xi, J = r.home, np.full(6, 0.1), r.jacobian(r.home)
    for q_bad in (np.zeros(6), np.zeros(8), np.zeros((1, 7)), 0.0):
        raises_input("q", s.rates, q_bad, xi)
        raises_input("q", s.step, q_bad, xi)
        raises_input("q0", s.run, q_bad, np.zeros((2, 6)))
    for xi_bad in (np.zeros(5), np.zeros(7), np.zeros((6, 1)), np.zeros((1, 6))):
        raises_input("xi", s.rates, q, xi_bad)
        raises_input("xi", s.solve, J, xi_bad)
    for J_bad in (np.zeros((6, 6)), np.zeros((5, 7)), J.T, J[None]):
        raises_input("J", s.solve, J_bad, xi)
    for xis_bad in (np.zeros(6), np.zeros((3, 5)), np.zeros((3, 6, 1))):
        raises_input("xi", s.run, q, xis_bad)
    raises_input("q", s.rates_at, np.zeros((3, 7)), np.zeros((2, 6)))
    raises_input("q", s.rates_at, np.zeros((2, 6)), np.zeros((2, 6)))
    raises_input("q", s.rates_at, np.zeros(7), np.zeros((1, 6)))


def test_dt_errors():
    r = robot("panda")
    lim = qprr.JointLimits.from_robot(r)
    q, xi = r.home, np.full(6, 0.1)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim)
    for dt in (0.0, -0.01, np.nan, -np.inf, "x"):
        raises_input("dt", s.step, q, xi, dt)
        raises_input("dt", s.rates, q, xi, dt)
        raises_input("dt", s.run, q, np.zeros((2, 6)), dt)
        raises_input("dt", s.solve, r.jacobian(q), xi, q, dt)
    qs, xis = np.tile(q, (2, 1)), np.zeros((2, 6))
    for steps in ([0.01, 0.0], [0.01, -0.01], [0.01, np.nan], [0.01, np.inf], [0.01],
                  [0.01, 0.01, 0.01]):
        raises_input("dt", s.rates_at, qs, xis, np.array(steps))
    no_dt = Stepper(r, qprr.Damped(rho=RHO), limits=lim)
    raises_input("dt", no_dt.step, q, xi)
    raises_input("dt", no_dt.run, q, np.zeros((2, 6)))
    raises_input("q/dt", no_dt.rates, q, xi)  # position limits need dt
    raises_input("q/dt", s.solve, r.jacobian(q), xi)  # ... and q
    # Without position limits neither is needed.
    vel = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), 1.0)
    free = Stepper(r, qprr.Damped(rho=RHO), limits=vel)
    assert free.rates(q, xi).ub.tolist() == [1.0] * 7
    assert free.solve(r.jacobian(q), xi).lb.tolist() == [-1.0] * 7
    Stepper(r, qprr.Damped(rho=RHO)).rates(q, xi)


def test_infinite_dt_per_call():
    r = robot("panda")
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=qprr.JointLimits.from_robot(r))
    raises_input("dt", s.step, r.home, np.full(6, 0.1), float("inf"))


def test_configuration_outside_the_limits():
    r = robot("panda")
    lim = qprr.JointLimits.from_robot(r)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim)
    xi = np.full(6, 0.1)
    q = r.home.copy()
    q[3], q[5] = 0.5, -1.0  # joint4 ∈ [−3.07, −0.07], joint6 ∈ [−0.02, 3.75]
    for call in (lambda: s.rates(q, xi), lambda: s.step(q, xi),
                 lambda: s.solve(r.jacobian(r.home), xi, q)):
        with pytest.raises(qprr.InfeasibleError) as info:
            call()
        assert info.value.joints == ["joint4", "joint6"]
        np.testing.assert_array_equal(info.value.values, [0.5, -1.0])
    # Beyond a limit by round-off: clipped, as JointLimits.bounds does.
    for j, side in ((0, 1), (4, -1)):
        q = r.home.copy()
        q[j] = (r.q_max[j] + 1e-12) if side > 0 else (r.q_min[j] - 1e-12)
        lb, ub = lim.bounds(q, DT)
        assert (ub[j] if side > 0 else lb[j]) == 0.0
        sol = s.rates(q, xi)
        np.testing.assert_array_equal(sol.lb, lb)
        np.testing.assert_array_equal(sol.ub, ub)
        ref = qprr.solve(r.jacobian(q), xi, qprr.Damped(rho=RHO), limits=lim, q=q, dt=DT,
                         solver=qprr.fast_backend("daqp"))
        assert_same(sol, ref)
        # In a run too: the first step from there is that one.
        _, sols = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim).run(q, xi[None])
        assert_same(sols[0], ref, qdot_tol=1e-13, tol=1e-12)


# --- 8. JointLimits.rate_bounds is JointLimits.bounds ---------------------------------------


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()


@hsettings(60)
@given(
    name=st.sampled_from(["panda", "ur5e", "planar3r"]),
    seed=st.integers(0, 2**32 - 1),
    dt=st.floats(1e-4, 0.1),
    gain=st.floats(0.01, 1.0),
    kind=st.sampled_from(["position", "velocity", "both"]),
    use_out=st.booleans(),
)
def test_rate_bounds_is_bounds_bitwise(name, seed, dt, gain, kind, use_out):
    r = robot(name)
    rng = np.random.default_rng(seed)
    n = r.n
    qd = rng.uniform(0.2, 3.0, n)
    lim = {
        "position": qprr.JointLimits(r.q_min, r.q_max, None, gain=gain),
        "velocity": qprr.JointLimits(np.full(n, -np.inf), np.full(n, np.inf), qd, gain=gain),
        "both": qprr.JointLimits(r.q_min, r.q_max, qd, gain=gain),
    }[kind]
    q = r.random_configuration(rng)
    j = int(rng.integers(n))
    q[j] = r.q_max[j] if rng.random() < 0.5 else r.q_min[j]  # a joint exactly at a limit
    cases = [q]
    off = q.copy()
    off[(j + 1) % n] = r.q_max[(j + 1) % n] + 1e-12  # beyond a limit by round-off
    cases.append(off)
    vel = np.full(n, np.inf) if kind == "position" else qd
    for qq in cases:
        lb, ub = lim.bounds(qq, dt)
        # max(−q̇max, γ(q_min − q)/dt) ≤ θ̇ ≤ min(q̇max, γ(q_max − q)/dt), q clipped first
        qc = qq if kind == "velocity" else np.clip(qq, r.q_min, r.q_max)
        pos = kind != "velocity"
        np.testing.assert_allclose(
            lb, np.maximum(-vel, gain * (r.q_min - qc) / dt) if pos else -vel, rtol=1e-14, atol=0)
        np.testing.assert_allclose(
            ub, np.minimum(vel, gain * (r.q_max - qc) / dt) if pos else vel, rtol=1e-14, atol=0)
        out = np.full((2, n), np.nan) if use_out else None
        lb2, ub2 = lim.rate_bounds(qq, dt, out=out)
        assert _bits(lb2) == _bits(lb) and _bits(ub2) == _bits(ub)
        assert lb2.shape == ub2.shape == (n,)
        if use_out:
            assert np.shares_memory(lb2, out) and np.shares_memory(ub2, out)
            assert _bits(out[0]) == _bits(lb) and _bits(out[1]) == _bits(ub)
    if kind != "velocity":
        far = q.copy()
        far[j] = r.q_min[j] - 1e-3
        with pytest.raises(qprr.InfeasibleError):
            lim.bounds(far, dt)
        with pytest.raises(qprr.InfeasibleError) as info:
            lim.rate_bounds(far, dt, out=np.empty((2, n)) if use_out else None)
        assert info.value.joints == [lim.joint_name(j)]


def test_rate_bounds_returns_fresh_rows_without_out():
    lim = qprr.JointLimits.from_robot(robot("ur5e"))
    q = robot("ur5e").home
    a = lim.rate_bounds(q, DT)
    b = lim.rate_bounds(q, DT)
    assert not np.shares_memory(a[0], b[0])
    a[0][:] = 123.0  # the caller owns them: the limits' cache is untouched
    assert _bits(lim.rate_bounds(q, DT)[0]) == _bits(lim.bounds(q, DT)[0])
    vel = qprr.JointLimits(np.full(3, -np.inf), np.full(3, np.inf), [1.0, 2.0, 3.0])
    lb, _ = vel.rate_bounds(np.zeros(3), DT)
    lb[:] = 0.0
    assert vel.bounds()[0].tolist() == [-1.0, -2.0, -3.0]


# --- 9. Robot: jacobian_into, last_pose, pickling -------------------------------------------


@pytest.mark.parametrize("name", ["panda", "ur5e", "planar3r"])
def test_jacobian_into_and_last_pose(name):
    r = robot(name)
    rng = np.random.default_rng(1)
    out = np.full((6, r.n), np.nan)
    for _ in range(3):
        q = r.random_configuration(rng)
        g = r.fk(q)
        for frame in ("body", "spatial"):
            r.jacobian_into(q, out, frame)
            np.testing.assert_array_equal(out, r.jacobian(q, frame))
            np.testing.assert_array_equal(r.last_pose(), g)
        Jb, Js = r.jacobian(q, "body"), r.jacobian(q, "spatial")
        np.testing.assert_allclose(Js, lie.adjoint(g) @ Jb, atol=1e-12)
        # Central differences of g(q): g⁻¹ ∂g/∂θ_i = [J^b_i].
        h = 1e-6
        for i in range(r.n):
            e = np.zeros(r.n)
            e[i] = h
            d = lie.log(lie.inverse(r.fk(q - e)) @ r.fk(q + e)) / (2 * h)
            np.testing.assert_allclose(d, Jb[:, i], atol=1e-6)
        r.fk(q + 0.1)
        np.testing.assert_array_equal(r.last_pose(), r.fk(q + 0.1))


def test_pickled_robot_has_its_own_data():
    r = qprr.Robot.load("panda")
    rng = np.random.default_rng(6)
    q1, q2 = r.random_configuration(rng), r.random_configuration(rng)
    J1, g1 = r.jacobian(q1, "spatial"), r.fk(q1)
    for clone in (pickle.loads(pickle.dumps(r)), copy.deepcopy(r)):
        assert clone.data is not r.data and clone.n == r.n
        np.testing.assert_array_equal(clone.jacobian(q1, "spatial"), J1)
        np.testing.assert_array_equal(clone.last_pose(), g1)
        # The clone's kernel writes into its own data, not the original's, and vice versa.
        r.fk(q1)
        out = np.empty((6, r.n))
        clone.jacobian_into(q2, out, "body")
        np.testing.assert_array_equal(out, r.jacobian(q2, "body"))
        r.fk(q1)
        np.testing.assert_array_equal(clone.last_pose(), r.fk(q2))
        r.fk(q1)
        np.testing.assert_array_equal(r.last_pose(), g1)
        np.testing.assert_array_equal(clone.data.qpos, q2)
        # A Stepper on the clone gives the original's answers.
        xi = np.array([0.1, 0.0, 0.05, 0.0, 0.2, -0.1])
        lim = qprr.JointLimits.from_robot(r)
        assert_same(Stepper(clone, qprr.Damped(rho=RHO), DT, limits=lim).rates(q1, xi),
                    Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim).rates(q1, xi))


# --- 10. closed_form_batch and cross_check_batch ---------------------------------------------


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


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("boxes", ["none", "loose", "mixed"])
def test_cross_check_batch_equals_checked_solve(kind, boxes):
    r = robot("panda")
    v = make_variant(kind, r.n)
    rng = np.random.default_rng(9)
    K = 6
    Js, xis, sols, lims = [], [], [], []
    for k in range(K):
        q = r.random_configuration(rng, margin=0.3)
        J, xi = r.jacobian(q), normalized(v, r, q, rng.standard_normal(6))
        free = np.abs(v.closed_form(J, xi))
        lim = None
        if boxes != "none":
            cap = 3.0 * free + 0.1
            if boxes == "mixed" and k % 2:
                cap[np.argmax(free)] = tight_fraction(v, r) * free.max()
            lim = qprr.JointLimits(np.full(r.n, -np.inf), np.full(r.n, np.inf), cap)
        try:
            sol = qprr.solve(J, xi, v, limits=lim, solver="daqp", cross_check="raise")
        except qprr.InfeasibleError:
            continue
        Js.append(J)
        xis.append(xi)
        sols.append(sol)
        lims.append(lim)
    assert len(sols) >= 3
    J, xi = np.array(Js), np.array(xis)
    X = np.array([s.qdot for s in sols])
    LB = None if boxes == "none" else np.array([s.lb for s in sols])
    UB = None if boxes == "none" else np.array([s.ub for s in sols])
    closed, dev, tol, problems, active = cross_check_batch(v, J, xi, X, LB, UB, 1e-8)
    for k, s in enumerate(sols):
        scale = max(1.0, float(np.abs(s.closed_form).max()))
        np.testing.assert_allclose(closed[k], s.closed_form, rtol=0, atol=1e-12 * scale)
        assert abs(dev[k] - s.deviation) <= 1e-12 * scale
        assert tol[k] == pytest.approx(s.tolerance, rel=1e-12)
        np.testing.assert_array_equal(active[k], s.active)
        assert problems[k] == ""
    if boxes == "mixed":
        assert active.any(axis=1).sum() >= 1
    else:
        assert not active.any()
    # A wrong answer in one row is flagged in that row only.
    X_bad = X.copy()
    X_bad[1] += 1e-3
    _, dev, tol, problems, _ = cross_check_batch(v, J, xi, X_bad, LB, UB, 1e-8)
    flagged = (dev > tol) | np.array([bool(p) for p in problems])
    assert np.flatnonzero(flagged).tolist() == [1]
    if boxes == "mixed":
        # A row whose answer lies inside its box although a bound is active at the optimum:
        # flagged with the problem the one-problem check names.
        k = int(np.flatnonzero(active.any(axis=1))[0])
        X_bad = X.copy()
        X_bad[k] *= 0.5
        _, dev, tol, problems, _ = cross_check_batch(v, J, xi, X_bad, LB, UB, 1e-8)
        with pytest.raises(qprr.CrossCheckError, match="deviates from the closed form") as info:
            qprr.solve(J[k], xi[k], v, limits=lims[k], solver=Perturbing(0, 0.0, 0.5),
                       fallback=False)
        assert dev[k] == pytest.approx(info.value.deviation, rel=1e-12)
        flagged = (dev > tol) | np.array([bool(p) for p in problems])
        assert flagged.tolist() == [i == k for i in range(len(sols))]


@pytest.mark.parametrize("chunk", [3, 5, 7, 8, 64])
def test_runs_are_checked_chunk_by_chunk(monkeypatch: pytest.MonkeyPatch, chunk: int):
    """With the checks done every `chunk` steps, a run equals the one-chunk run, and a wrong
    answer in a later chunk (step BAD = 7) still ends the run at that step."""
    import qprr.stepper

    lim = qprr.JointLimits.from_robot(robot("panda"))
    _, xis, clean = _perturbed_run("raise", lim)
    monkeypatch.setattr(qprr.stepper, "CHECK_CHUNK", chunk)
    r = robot("panda")
    Q, sols = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim).run(r.home, xis)
    np.testing.assert_array_equal(Q, clean[0])
    assert_rows(sols, [clean[1][i] for i in range(len(xis))])
    rates = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim).rates_at(clean[0][:-1], xis)
    np.testing.assert_array_equal(rates.qdot, clean[1].qdot)
    s = Stepper(r, qprr.Damped(rho=RHO), DT, limits=lim, solver=Perturbing(BAD), fallback=False)
    with pytest.raises((qprr.CrossCheckError, qprr.SolverError)) as info:
        s.run(r.home, xis)
    _assert_partial(info.value, BAD, (clean[0][:BAD + 1], clean[1].head(BAD)))
