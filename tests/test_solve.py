"""qprr.solve (qprr/solve.py) under joint limits: bounds never exceeded, optimal answers, active
sets, infeasibility, argument errors, the cross-check policy and the Solution fields; and the
documentation's quotes of the code constants. (JointLimits itself: test_limits.py; the kernel's
failure policy: test_kernel.py.)

Optimality under bounds is verified here with the problem's own KKT conditions, written out in
this file (QP matrices, restricted solve, multiplier signs), not with qprr's cross-check code.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize
from helpers import examples, hsettings, robot, tol_for
from helpers import raises_input as _raises_input
from hypothesis import given
from hypothesis import strategies as st
from kernel_helpers import reference_bounds

import qprr
from qprr.backends import EXACT_BACKENDS

BACKENDS = qprr.installed_backends()
ITERATIVE = [b for b in BACKENDS if b not in EXACT_BACKENDS]
SHAPES = [(6, 7), (3, 5), (6, 6), (6, 3)]
KINDS = ["moore_penrose", "weighted", "damped", "damped_weighted"]


# --- random problems ----------------------------------------------------------------------


def orthogonal(rng: np.random.Generator, k: int) -> np.ndarray:
    Q, R = np.linalg.qr(rng.standard_normal((k, k)))
    return Q * np.sign(np.diag(R))


def random_jacobian(rng: np.random.Generator, m: int, n: int) -> np.ndarray:
    r = min(m, n)
    s = np.exp(rng.uniform(np.log(0.2), np.log(5.0), r))
    return orthogonal(rng, m)[:, :r] @ np.diag(s) @ orthogonal(rng, n)[:, :r].T


def random_spd(rng: np.random.Generator, n: int) -> np.ndarray:
    Q = orthogonal(rng, n)
    W = Q @ np.diag(np.exp(rng.uniform(np.log(0.2), np.log(5.0), n))) @ Q.T
    return 0.5 * (W + W.T)


def make_variant(kind: str, W: np.ndarray, rho: float) -> qprr.Variant:
    return {
        "moore_penrose": lambda: qprr.MoorePenrose(),
        "weighted": lambda: qprr.Weighted(W=W),
        "damped": lambda: qprr.Damped(rho=rho),
        "damped_weighted": lambda: qprr.DampedWeighted(W=W, rho=rho),
    }[kind]()


def qp_matrices(kind: str, J: np.ndarray, xi: np.ndarray, W: np.ndarray, rho: float):
    """(P, c, A, b) of each variant's QP, written out independently of qprr."""
    m, n = J.shape
    Wj = np.eye(n) if kind in ("moore_penrose", "damped") else W
    if kind in ("moore_penrose", "weighted"):
        if m < n:
            return Wj, np.zeros(n), J, xi
        return J.T @ J, -J.T @ xi, None, None
    return J.T @ J + rho**2 * Wj, -J.T @ xi, None, None


class Boxed:
    """A random problem with limits built so that some bounds are active at the optimum.

    Each joint's binding bound is set to a fraction of |θ̇_free| (the closed form without
    limits); half of the joints get it from their velocity limit, half from being close to a
    position limit. At least one fraction is < 1, so the free closed form violates a bound.
    """

    Q_MIN, Q_MAX = -1.0, 1.0

    def __init__(self, seed: int, shape: tuple[int, int], kind: str, rho: float) -> None:
        rng = np.random.default_rng(seed)
        m, n = shape
        self.kind, self.rho = kind, rho
        self.J = random_jacobian(rng, m, n)
        self.xi = rng.standard_normal(m)
        self.W = random_spd(rng, n)
        self.variant = make_variant(kind, self.W, rho)
        free = self.variant.closed_form(self.J, self.xi)
        self.free = free
        self.dt = float(rng.uniform(0.005, 0.05))
        self.gain = float(rng.uniform(0.3, 1.0))
        frac = rng.uniform(0.3, 1.5, n)
        frac[rng.integers(n)] = 0.5
        b = np.maximum(np.abs(free) * frac, 1e-3)
        by_position = rng.integers(0, 2, n).astype(bool)
        self.qdot_max = np.where(by_position, 10.0 * b + 1.0, b)
        d = np.minimum(b * self.dt / self.gain, 1.9)
        self.q = np.where(
            by_position,
            np.where(free > 0, self.Q_MAX - d, self.Q_MIN + d),
            rng.uniform(-0.5, 0.5, n),
        )
        self.q_min = np.full(n, self.Q_MIN)
        self.q_max = np.full(n, self.Q_MAX)
        self.limits = qprr.JointLimits(self.q_min, self.q_max, self.qdot_max, gain=self.gain)
        self.lb, self.ub = reference_bounds(
            self.q_min, self.q_max, self.qdot_max, self.gain, self.q, self.dt)

    def solve(self, backend: str, **kwargs) -> qprr.Solution:
        return qprr.solve(self.J, self.xi, self.variant, limits=self.limits, q=self.q,
                          dt=self.dt, solver=backend, **kwargs)


def lp_feasible(J: np.ndarray, xi: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> bool:
    res = scipy.optimize.linprog(np.zeros(J.shape[1]), A_eq=J, b_eq=xi,
                                 bounds=list(zip(lb, ub, strict=True)), method="highs")
    return res.status == 0


def kkt_check(p: Boxed, sol: qprr.Solution, tol: float) -> None:
    """θ̇ is optimal for the bounded QP: restricted stationarity and multiplier signs.

    KKT of min ½xᵀPx + cᵀx s.t. Ax = b, lb ≤ x ≤ ub: Px + c + Aᵀν = μ_l − μ_u with μ ≥ 0, so
    g = Px + c + Aᵀν vanishes on free joints, is ≥ 0 at lower and ≤ 0 at upper bounds.
    """
    P, c, A, b = qp_matrices(p.kind, p.J, p.xi, p.W, p.rho)
    x = sol.qdot
    act = sol.active
    free = ~act
    at_upper = act & (np.abs(x - p.ub) <= np.abs(x - p.lb))
    at_lower = act & ~at_upper
    x_fixed = np.where(at_upper, p.ub, p.lb)
    rhs = -c[free] - P[np.ix_(free, act)] @ x_fixed[act]
    check_signs = True
    if A is None:
        x_free = np.linalg.solve(P[np.ix_(free, free)], rhs)
    else:
        m = A.shape[0]
        nf = int(free.sum())
        K = np.block([[P[np.ix_(free, free)], A[:, free].T], [A[:, free], np.zeros((m, m))]])
        kkt = np.linalg.lstsq(K, np.concatenate([rhs, b - A[:, act] @ x_fixed[act]]),
                              rcond=None)[0]
        x_free, nu = kkt[:nf], kkt[nf:]
        # With fewer free joints than task rows ν is not unique (the optimum is a vertex of
        # the feasible set); the sign check needs a unique ν.
        check_signs = nf >= m and np.linalg.matrix_rank(A[:, free]) == m
    expected = x_fixed.copy()
    expected[free] = x_free
    scale = max(1.0, float(np.max(np.abs(expected))))
    # qprr's own free-joint closed form and the QP answer both match the restricted optimum.
    np.testing.assert_allclose(sol.closed_form, expected, atol=1e-9 * scale)
    np.testing.assert_allclose(x, expected, atol=tol * scale)
    g = P @ expected + c
    if A is not None:
        g = g + A.T @ nu
    gs = 1e-7 * max(1.0, float(np.max(np.abs(g))))
    np.testing.assert_allclose(g[free], 0.0, atol=gs)
    if check_signs:
        assert np.all(g[at_lower] >= -gs), ("lower-bound multipliers", g[at_lower])
        assert np.all(g[at_upper] <= gs), ("upper-bound multipliers", g[at_upper])


# --- solutions under limits: every backend --------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_limits_are_never_exceeded_and_answer_is_optimal(backend, kind):
    tol = tol_for(backend)

    @hsettings(examples(backend))
    @given(seed=st.integers(0, 2**32 - 1), shape=st.sampled_from(SHAPES),
           log_rho=st.floats(-2.0, 0.0))
    def check(seed, shape, log_rho):
        p = Boxed(seed, shape, kind, 10.0**log_rho)
        try:
            sol = p.solve(backend)
        except qprr.InfeasibleError as err:
            # Only an equality-constrained QP (fat J) can be infeasible, and then truly so.
            assert kind in ("moore_penrose", "weighted") and shape[0] < shape[1]
            assert not lp_feasible(p.J, p.xi, p.lb, p.ub)
            assert "Damped" in str(err)
            return
        np.testing.assert_allclose(sol.lb, p.lb, rtol=1e-13)
        np.testing.assert_allclose(sol.ub, p.ub, rtol=1e-13)
        scale = np.maximum(1.0, np.maximum(np.abs(p.lb), np.abs(p.ub)))
        assert np.all(sol.qdot >= p.lb - 1e-9 * scale)
        assert np.all(sol.qdot <= p.ub + 1e-9 * scale)
        q_next = p.q + p.dt * sol.qdot
        assert np.all(q_next >= p.Q_MIN - 1e-9) and np.all(q_next <= p.Q_MAX + 1e-9)
        # The free closed form violates a bound, so some bound must be active at the optimum.
        assert np.any(p.free < p.lb) or np.any(p.free > p.ub)
        assert sol.active.any()
        # The closed form qprr compared with has its active joints exactly at the bounds of the
        # QP (sol.lb/sol.ub, equal to the formula's up to round-off, checked above).
        cf, act = sol.closed_form, sol.active
        assert np.all((cf[act] == sol.lb[act]) | (cf[act] == sol.ub[act]))
        kkt_check(p, sol, tol)

    check()


@pytest.mark.parametrize("backend", BACKENDS)
def test_damped_under_tight_velocity_limits_where_moore_penrose_is_infeasible(backend):
    r = robot("panda")
    J = r.jacobian(r.home)
    xi = np.array([0.5, 0.2, -0.3, 0.4, 0.0, 0.2])
    lim = qprr.JointLimits(r.q_min, r.q_max, 1e-3, names=r.joint_names)
    for v in (qprr.MoorePenrose(), qprr.Weighted(W=np.linspace(1, 2, 7))):
        with pytest.raises(qprr.InfeasibleError) as info:
            qprr.solve(J, xi, v, limits=lim, q=r.home, dt=0.01, solver=backend)
        assert "damped" in str(info.value).lower()
        assert "Damped(rho" in str(info.value)
        assert set(info.value.joints) <= set(r.joint_names) and info.value.joints
    assert not lp_feasible(J, xi, np.full(7, -1e-3), np.full(7, 1e-3))
    for v in (qprr.Damped(rho=0.05), qprr.DampedWeighted(W=np.linspace(1, 2, 7), rho=0.05)):
        sol = qprr.solve(J, xi, v, limits=lim, q=r.home, dt=0.01, solver=backend)
        assert np.all(np.abs(sol.qdot) <= 1e-3 * (1 + 1e-9))
        assert sol.active.any()
        assert sol.residual > 0.1  # it trades task error for feasibility


def test_repeated_euler_steps_stay_within_limits():
    """Resolved rates pushing a joint into its limit: each step covers at most γ of the gap."""
    r = robot("planar3r")
    lim = qprr.JointLimits.from_robot(r, gain=0.5)
    q = np.array([2.9, 0.3, -0.2])
    dt = 0.05
    for _ in range(60):
        J = r.jacobian(q)
        xi = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 5.0])  # spin fast about z
        sol = qprr.solve(J, xi, qprr.Damped(rho=0.05), limits=lim, q=q, dt=dt)
        gap_before = r.q_max - q
        q = q + dt * sol.qdot
        assert r.within_limits(q)
        assert np.all(r.q_max - q >= (1 - lim.gain) * gap_before - 1e-12)
    assert np.pi - q.max() < 1e-3  # it did reach the limit


# --- regressions: inputs on which the core once failed --------------------------------------

# (seed, shape, kind, ρ) of Boxed problems found by a seed search. In the first, every
# iterative backend's answer is within 1e-7 of daqp's, but it stops a few 1e-9 away from an
# active bound: qprr's first active-set test (|θ̇ − bound| ≤ 1e-9·max(1, |θ̇|)) called the
# joint free, compared with the wrong closed form (off by ~1e-2) and raised CrossCheckError.
# (Fixed in the core by the KKT-certified active set.)
NEAR_BOUND = (19, (3, 5), "damped_weighted", 0.003)
# OSQP's polished answer was off by 7e-4 with active bounds and λ_min(P) ≈ ρ² ≈ 1e-5 (polishing
# regularized by sigma = 1e-6 with 3 refinement steps).
OSQP_POLISH = (5, (3, 5), "damped", 0.003)


@pytest.mark.parametrize(
    ("case", "backend"),
    [pytest.param(NEAR_BOUND, b, id=f"near_bound-{b}") for b in ("clarabel", "piqp", "proxqp")]
    + [pytest.param(OSQP_POLISH, "osqp", id="osqp_polish")],
)
def test_iterative_backend_regressions_with_limits(case, backend):
    if backend not in BACKENDS:
        pytest.skip(f"{backend} not installed")
    p = Boxed(*case)
    exact = p.solve("daqp")
    sol = p.solve(backend)
    np.testing.assert_allclose(sol.qdot, exact.qdot, atol=1e-6)
    np.testing.assert_array_equal(sol.active, exact.active)


# --- errors ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("kwargs", "argument"), [
    ({"dt": -0.01}, "dt"), ({"dt": 0.0}, "dt"), ({"dt": np.nan}, "dt"),
    ({"q": np.full(7, np.nan)}, "q"), ({"q": np.zeros(3)}, "q"),
], ids=["dt<0", "dt=0", "dt=nan", "q=nan", "q-shape"])
def test_dt_and_q_are_checked_even_without_limits(kwargs, argument):
    J = random_jacobian(np.random.default_rng(0), 6, 7)
    with pytest.raises(qprr.InputError) as info:
        qprr.solve(J, np.ones(6), qprr.Damped(), **kwargs)
    assert info.value.argument == argument



# --- bad input to qprr.solve (moved from test_variants.py) ----------------------------------


def _fat():
    rng = np.random.default_rng(3)
    return random_jacobian(rng, 6, 7), rng.standard_normal(6)




@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_jacobian(bad):
    J, xi = _fat()
    J = J.copy()
    J[2, 3] = bad
    _raises_input("J", qprr.solve, J, xi, qprr.Damped())


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nonfinite_twist(bad):
    J, xi = _fat()
    xi = xi.copy()
    xi[4] = bad
    _raises_input("xi", qprr.solve, J, xi, qprr.Damped())


@pytest.mark.parametrize("shape", [(5,), (7,), (6, 1), (1, 6), ()])
def test_wrong_twist_shape(shape):
    J, _ = _fat()
    err = _raises_input("xi", qprr.solve, J, np.zeros(shape), qprr.MoorePenrose())
    assert "(6,)" in str(err)


@pytest.mark.parametrize(
    "J", [np.zeros(6), np.zeros((6, 7, 1)), np.zeros((0, 7)), np.zeros((6, 0))])
def test_wrong_jacobian_shape(J):
    _raises_input("J", qprr.solve, J, np.zeros(6), qprr.Damped())


@pytest.mark.parametrize("dt", [0.0, -0.01, np.nan, np.inf])
def test_bad_dt(dt):
    r = qprr.Robot.load("panda")
    limits = qprr.JointLimits.from_robot(r)
    J = r.jacobian(r.home)
    _raises_input("dt", qprr.solve, J, np.zeros(6), qprr.Damped(), limits=limits, q=r.home, dt=dt)


def test_bad_variant_and_policy():
    J, xi = _fat()
    _raises_input("variant", qprr.solve, J, xi, "damped")
    _raises_input("cross_check", qprr.solve, J, xi, qprr.Damped(), cross_check="maybe")


def test_unknown_solver_raises_solver_error():
    J = random_jacobian(np.random.default_rng(0), 6, 7)
    with pytest.raises(qprr.SolverError) as info:
        qprr.solve(J, np.ones(6), qprr.Damped(), solver="no_such_solver")
    err = info.value
    assert err.solver == "no_such_solver"
    assert "no_such_solver" in str(err)
    for name in BACKENDS:
        assert name in str(err)
    assert isinstance(err, qprr.QprrError)


def _cross_check_problem():
    rng = np.random.default_rng(21)
    J = random_jacobian(rng, 6, 7)
    xi = rng.standard_normal(6)
    return J, xi, qprr.Damped(rho=0.1)


@pytest.mark.parametrize("backend", [b for b in ("osqp", "proxqp") if b in BACKENDS])
def test_cross_check_policy(backend):
    J, xi, v = _cross_check_problem()
    with pytest.raises(qprr.CrossCheckError) as info:
        qprr.solve(J, xi, v, solver=backend, tolerance=1e-30)
    err = info.value
    assert err.deviation > err.tolerance
    assert err.tolerance == pytest.approx(1e-30 * max(1.0, np.abs(v.closed_form(J, xi)).max()))
    assert err.solver == backend
    assert backend in str(err)

    with pytest.warns(qprr.CrossCheckWarning) as record:
        sol = qprr.solve(J, xi, v, solver=backend, tolerance=1e-30, cross_check="warn")
    assert len(record) == 1
    assert record[0].filename == __file__  # the warning points at the caller, not at qprr
    assert sol.deviation > sol.tolerance
    np.testing.assert_allclose(sol.qdot, v.closed_form(J, xi), atol=1e-6)

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = qprr.solve(J, xi, v, solver=backend, tolerance=1e-30, cross_check="off")
    assert sol.closed_form is None
    assert np.isnan(sol.deviation)
    np.testing.assert_allclose(sol.qdot, v.closed_form(J, xi), atol=1e-6)

    # With the default tolerance the same solve passes silently.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = qprr.solve(J, xi, v, solver=backend)
    assert sol.deviation <= sol.tolerance


def test_cross_check_with_active_bounds_raises_at_impossible_tolerance():
    p = Boxed(3, (6, 7), "damped", 0.1)
    with pytest.raises(qprr.CrossCheckError):
        p.solve("osqp", tolerance=1e-30)
    sol = p.solve("osqp")
    assert sol.active.any()


# --- Solution fields ------------------------------------------------------------------------


def test_solution_fields_with_limits():
    p = Boxed(5, (6, 7), "damped", 0.1)
    sol = p.solve(None)
    n = 7
    assert sol.solver == qprr.default_backend() == "daqp"
    assert sol.qdot.shape == (n,) and sol.qdot.dtype == np.float64
    assert sol.active.shape == (n,) and sol.active.dtype == bool
    mine = (np.abs(sol.qdot - p.lb) <= 1e-9 * np.maximum(1, np.abs(sol.qdot))) | (
        np.abs(sol.qdot - p.ub) <= 1e-9 * np.maximum(1, np.abs(sol.qdot)))
    np.testing.assert_array_equal(sol.active, mine)
    assert sol.n_active == int(mine.sum()) > 0
    assert sol.deviation == pytest.approx(np.max(np.abs(sol.qdot - sol.closed_form)), abs=1e-18)
    assert sol.tolerance == pytest.approx(1e-8 * max(1.0, np.abs(sol.closed_form).max()))
    assert sol.residual == pytest.approx(np.linalg.norm(p.J @ sol.qdot - p.xi), rel=1e-12)
    np.testing.assert_allclose(sol.lb, p.lb, rtol=1e-13)
    np.testing.assert_allclose(sol.ub, p.ub, rtol=1e-13)
    assert sol.solve_time > 0
    with pytest.raises(AttributeError):
        sol.qdot = np.zeros(n)  # type: ignore[misc]


@pytest.mark.parametrize("backend", BACKENDS)
def test_solution_fields_without_limits(backend):
    rng = np.random.default_rng(8)
    J = random_jacobian(rng, 6, 7)
    xi = rng.standard_normal(6)
    v = qprr.Damped(rho=0.2)
    sol = qprr.solve(J, xi, v, solver=backend)
    assert sol.solver == backend
    assert sol.lb is None and sol.ub is None
    assert not sol.active.any() and sol.n_active == 0
    np.testing.assert_allclose(sol.closed_form, v.closed_form(J, xi), atol=1e-15)
    assert sol.deviation == pytest.approx(np.max(np.abs(sol.qdot - sol.closed_form)), abs=1e-18)
    assert sol.deviation <= sol.tolerance
    assert sol.residual == pytest.approx(np.linalg.norm(J @ sol.qdot - xi))


def test_velocity_limits_that_do_not_bind_leave_the_answer_unchanged():
    rng = np.random.default_rng(9)
    J = random_jacobian(rng, 6, 7)
    xi = rng.standard_normal(6)
    v = qprr.MoorePenrose()
    free = qprr.solve(J, xi, v)
    lim = qprr.JointLimits(np.full(7, -np.inf), np.full(7, np.inf), 10 * np.abs(free.qdot).max())
    boxed = qprr.solve(J, xi, v, limits=lim)
    assert not boxed.active.any()
    np.testing.assert_allclose(boxed.qdot, free.qdot, atol=1e-12)


# --- the documentation quotes the code ----------------------------------------------------

DOCS = Path(__file__).resolve().parent.parent / "docs"


@pytest.mark.skipif(not (DOCS / "solvers.md").exists(), reason="docs not present")
def test_docs_quote_the_code():
    """Numbers in the docs are code constants: the settings table and the defaults."""
    import ast

    from qprr.backends import ACCURATE_SETTINGS, PREFERENCE, QpsolversBackend
    from qprr.limits import POSITION_SLACK
    from qprr.variants import DEFAULT_RCOND

    solvers = (DOCS / "solvers.md").read_text()
    rows = {}
    for line in solvers.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[1] in ("exact", "iterative"):
            name = cells[0].strip("`")
            settings_ = {} if cells[2] == "defaults" else dict(
                (k, ast.literal_eval(v)) for k, v in
                (item.strip().strip("`").split("=", 1) for item in cells[2].split(",")))
            rows[name] = (cells[1], settings_)
    assert set(rows) == set(ACCURATE_SETTINGS)
    for name, (kind, documented) in rows.items():
        assert documented == ACCURATE_SETTINGS[name], name
        assert kind == ("exact" if name in EXACT_BACKENDS else "iterative"), name
    assert "(" + ", ".join(f'"{b}"' for b in PREFERENCE) + ")" in solvers
    for name in BACKENDS:
        b = QpsolversBackend(name)
        assert b.tolerance == (1e-8 if name in EXACT_BACKENDS else 1e-7)
    assert "`1e-8`" in solvers and "`1e-7`" in solvers

    variants_md = (DOCS / "theory" / "variants.md").read_text()
    assert DEFAULT_RCOND == 1e-6 and "rcond=1e-6" in variants_md
    assert "DEFAULT_RCOND` \\(= 10^{-6}\\)" in variants_md
    limits_md = (DOCS / "theory" / "limits.md").read_text()
    assert POSITION_SLACK == 1e-9 and "\\(= 10^{-9}\\)" in limits_md
    assert qprr.JointLimits(np.zeros(1), np.ones(1)).gain == 0.95 and "gain=0.95" in limits_md


def test_solve_keeps_one_native_backend_per_name_and_refuses_other_solvers() -> None:
    """Two solve() calls with the same solver name update one kept native model (its
    ``updates`` count grows), and its answers stay the closed form's; a solver that is neither
    a name nor a Backend is a typed error."""
    from qprr.solve import shared_backend

    rng = np.random.default_rng(11)
    backend = shared_backend("daqp")
    assert shared_backend("daqp") is backend and shared_backend(backend) is backend
    before = backend.builds + backend.updates
    for _ in range(3):
        J, xi = rng.normal(size=(6, 7)), rng.normal(size=6)
        sol = qprr.solve(J, xi, qprr.Damped(rho=0.1), solver="daqp")
        np.testing.assert_allclose(sol.qdot, qprr.Damped(rho=0.1).closed_form(J, xi), atol=1e-12)
    assert backend.builds + backend.updates == before + 3 and backend.updates >= 2
    with pytest.raises(qprr.SolverError):
        qprr.solve(np.eye(6, 7), np.ones(6), qprr.Damped(), solver=["daqp"])
