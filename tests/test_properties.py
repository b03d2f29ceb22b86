"""Property-based fuzz of qprr's one kernel: solve, Stepper, resolved_rate (public API only).

Properties (one or more tests each, named ``test_p<k>_...``):

1. no silent wrong answer (a returned qdot matches an independent reference to 1e-6 relative),
2. bounds hold, 3. every failure typed, 4. no NaN/inf outputs, 5. no solve over 2 s,
6. well-posed problems are solved by every installed backend, 7. injected backend faults end
in a correct answer or a QprrError, 8. weights and limits are frozen copies.

The references never call qprr: the QP of each variant is written out here from its textbook
objective and solved in 40-digit arithmetic (mpmath) on its KKT system, the active set coming
from SciPy (``np.linalg.lstsq`` / ``scipy.optimize.lsq_linear(method="bvls")`` on the stacked
least-squares form [L_xᵀJ; ρL_wᵀ], a large-penalty BVLS for the equality-constrained variants
with a box) and then certified by its KKT conditions (primal feasibility and multiplier signs);
a case whose active set cannot be certified is not compared (``unreliable``).

Commands::

    python -m pytest tests/test_properties.py                                   # ci profile
    QPRR_HYPOTHESIS_PROFILE=thorough python -m pytest tests/test_properties.py  # ≥ 10,000 cases
    python tests/fuzz_report.py --cases 12000                                   # tally by category

Profiles live in tests/conftest.py (``ci``: derandomized, ~60 s; ``thorough``).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field, replace
from typing import Any

import mpmath
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import note as _note
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument
from scipy.optimize import linprog, lsq_linear

import qprr
from qprr.backends import Backend, BackendResult

# --------------------------------------------------------------------------------------------
# budgets


def note(text: str) -> None:
    """hypothesis.note inside a @given test, print outside one (pytest shows it on failure)."""
    try:
        _note(text)
    except InvalidArgument:
        print(text)

BASE = settings().max_examples  # the profile's (tests/conftest.py): ci 12, thorough 700


def budget(weight: float) -> settings:
    """Settings with ``weight`` × the profile's example count (deadline off)."""
    return settings(max_examples=max(3, round(BASE * weight)), deadline=None)


BACKENDS = sorted(qprr.installed_backends())
TIME_LIMIT = 2.0  # s: "0 solves over 2 s"
REL = 1e-6
# Absolute floor of the comparison: ABS·min(1, ‖ξ‖∞/‖J‖max) (see rate_floor), i.e. 1e-11 rad/s
# on an O(1) problem and proportionally less when the natural rate scale ‖ξ‖/‖J‖ is smaller
# (so that 1e200·J, whose exact θ̇ ≈ 1e-200, is still judged relatively). 1e-11 is about 5e4 ε:
# the round-off of forming P = JᵀJ + ρ²W and Jθ̇ in double precision, and the width of the
# boxes the generators make around θ̇ = 0 when J = 0 (1e-12: any answer inside them is equally
# right to the backends' stopping rules). It never hides a 1e-6 relative error on a reference
# rate ≥ 1e-5·‖ξ‖/‖J‖ (the tiny-twist failures are 1e-2 relative at ‖ξ‖ ≈ 3e-6).
ABS = 1e-11
TINY = 1e-300

# --------------------------------------------------------------------------------------------
# timing (property 5): every solve of this file goes through timed()

TIMES: list[tuple[float, str]] = []


def timed(fn, *args, label: str = "", **kwargs):
    """fn(*args, **kwargs), its wall time recorded; returns (result or exception, seconds)."""
    t0 = time.perf_counter()
    try:
        out: Any = fn(*args, **kwargs)
    except Exception as err:  # classified by the caller
        out = err
    dt = time.perf_counter() - t0
    TIMES.append((dt, label))
    return out, dt


def assert_fast(fn, *args, label: str = "", **kwargs):
    """timed(), and if the call took > 2 s, re-time it once (the machine is loaded) and fail if
    it is still slow. Returns the result (or exception) of the first call."""
    out, dt = timed(fn, *args, label=label, **kwargs)
    if dt > TIME_LIMIT:
        _, dt2 = timed(fn, *args, label=label + " (re-timed)", **kwargs)
        assert dt2 <= TIME_LIMIT, f"solve took {dt:.2f} s and {dt2:.2f} s re-timed ({label})"
    return out


# Tests and cases that fail on the kernel of this branch's base (commit 5783495), from the ci
# profile: the specification the rewrite must meet (marked, never xfailed).
fails_today = pytest.mark.fails_today
FAILS_TODAY_CASES = frozenset({
    "test_p3_constructor_failures_typed[Damped-Wx-ragged]",
    "test_p3_constructor_failures_typed[Damped-Wx-string]",
    "test_p3_constructor_failures_typed[Damped-rho-None]",
    "test_p3_constructor_failures_typed[Damped-rho-array]",
    "test_p3_constructor_failures_typed[Damped-rho-complex]",
    "test_p3_constructor_failures_typed[Damped-rho-string]",
    "test_p3_constructor_failures_typed[JointLimits-complex]",
    "test_p3_constructor_failures_typed[JointLimits-gain-string]",
    "test_p3_constructor_failures_typed[JointLimits-qdot_max-string]",
    "test_p3_constructor_failures_typed[JointLimits-qdot_max-wrong-length]",
    "test_p3_constructor_failures_typed[JointLimits-ragged]",
    "test_p3_constructor_failures_typed[JointLimits-string]",
    "test_p3_constructor_failures_typed[MoorePenrose-rcond-None]",
    "test_p3_constructor_failures_typed[MoorePenrose-rcond-string]",
    "test_p3_constructor_failures_typed[Robot.load-None]",
    "test_p3_constructor_failures_typed[Robot.load-int]",
    "test_p3_constructor_failures_typed[Weighted-W-complex]",
    "test_p3_constructor_failures_typed[Weighted-W-empty]",
    "test_p3_constructor_failures_typed[Weighted-W-ragged]",
    "test_p3_constructor_failures_typed[Weighted-W-string]",
    "test_p3_solve_failures_typed[J-complex]",
    "test_p3_solve_failures_typed[J-object-strings]",
    "test_p3_solve_failures_typed[J-ragged]",
    "test_p3_solve_failures_typed[J-string]",
    "test_p3_solve_failures_typed[damped-rho-1e200]",
    "test_p3_solve_failures_typed[damped-rho0-singular]",
    "test_p3_solve_failures_typed[damped-rho0-zero-J]",
    "test_p3_solve_failures_typed[damped-weighted-rho-1e200]",
    "test_p3_solve_failures_typed[limits-dict]",
    "test_p3_solve_failures_typed[moore_penrose-rcond0-singular]",
    "test_p3_solve_failures_typed[q-string]",
    "test_p3_solve_failures_typed[tolerance-nan]",
    "test_p3_solve_failures_typed[tolerance-negative]",
    "test_p3_solve_failures_typed[tolerance-string]",
    "test_p3_solve_failures_typed[weighted-rcond0-singular]",
    "test_p3_solve_failures_typed[weighted-readonly-W]",
    "test_p3_solve_failures_typed[xi-complex]",
    "test_p3_solve_failures_typed[xi-ragged]",
    "test_p3_solve_failures_typed[xi-string]",
    "test_p3_stepper_failures_typed[limits-dict]",
    "test_p3_stepper_failures_typed[run-twists-ragged]",
    "test_p3_stepper_failures_typed[step-q-string]",
    "test_p3_stepper_failures_typed[step-xi-complex]",
    "test_p3_stepper_failures_typed[step-xi-ragged]",
    "test_p3_stepper_failures_typed[tolerance-nan]",
    "test_p3_stepper_failures_typed[tolerance-negative]",
})


def cases(test: str, names) -> list:
    """pytest.param per case, marked fails_today when listed in FAILS_TODAY_CASES."""
    return [pytest.param(c, id=c, marks=[fails_today] if f"{test}[{c}]" in FAILS_TODAY_CASES
                         else []) for c in names]


# --------------------------------------------------------------------------------------------
# problems


@dataclass(frozen=True)
class Params:
    """The discrete and continuous choices of one random problem (built from ``seed``)."""

    m: int = 6
    n: int = 7
    rank: str = "full"  # full | numdef (σ down to 1e-8·σ_max) | exact (σ = 0)
    vkind: str = "d"  # mp | w | d | dw
    rcond: float = 1e-6
    rho: float = 0.05
    wkind: str = "diag"  # diag | full
    wcond: float = 10.0
    wx: str = "none"  # none | diag | full
    limits: str = "none"  # none | inactive | active | tight
    xi_scale: float = 1.0
    j_scale: float = 1.0
    seed: int = 0
    solver: str | None = None


@dataclass
class Problem:
    params: Params
    J: np.ndarray
    xi: np.ndarray
    variant: qprr.Variant
    W: np.ndarray | None  # joint weight of the objective (None: identity)
    Wx: np.ndarray | None
    limits: qprr.JointLimits | None = None
    q: np.ndarray | None = None
    dt: float | None = None
    lb: np.ndarray | None = None  # the box from the JointLimits formula, computed here
    ub: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    def kwargs(self) -> dict:
        kw: dict = {"solver": self.params.solver}
        if self.limits is not None:
            kw.update(limits=self.limits, q=self.q, dt=self.dt)
        return kw


def spd(rng: np.random.Generator, n: int, kind: str, cond: float) -> np.ndarray:
    """An SPD matrix with eigenvalues log-spread over [1, cond] (diagonal or rotated)."""
    e = np.exp(rng.uniform(0.0, math.log(cond), n)) if n > 2 else np.array([1.0, cond])[:n]
    if n > 2:
        e[0], e[1] = 1.0, cond
    if kind == "diag":
        return np.diag(e)
    Q = np.linalg.qr(rng.normal(size=(n, n)))[0]
    W = (Q * e) @ Q.T
    return 0.5 * (W + W.T)


def jacobian(rng: np.random.Generator, m: int, n: int, rank: str) -> np.ndarray:
    k = min(m, n)
    s = np.sort(np.exp(rng.uniform(math.log(0.1), math.log(3.0), k)))[::-1]
    if rank == "numdef":
        j = int(rng.integers(1, k + 1))
        s[k - j:] = s[0] * 10.0 ** rng.uniform(-8.0, -5.0, j)
        s = np.sort(s)[::-1]
    elif rank == "exact":  # rank r in 1..k−1 (J = 0 only for k = 1)
        s[int(rng.integers(1, k)) if k > 1 else 0:] = 0.0
    U = np.linalg.qr(rng.normal(size=(m, m)))[0][:, :k]
    V = np.linalg.qr(rng.normal(size=(n, n)))[0][:, :k]
    return (U * s) @ V.T


def make_variant(p: Params, W, Wx) -> qprr.Variant:
    if p.vkind == "mp":
        return qprr.MoorePenrose(rcond=p.rcond)
    if p.vkind == "w":
        return qprr.Weighted(W=W, rcond=p.rcond)
    if p.vkind == "d":
        return qprr.Damped(rho=p.rho, Wx=Wx)
    return qprr.DampedWeighted(W=W, rho=p.rho, Wx=Wx)


def box_formula(q_min, q_max, qdot_max, gain, q, dt):
    """max(−q̇max, γ(qmin − q)/dt) ≤ θ̇ ≤ min(q̇max, γ(qmax − q)/dt), written out here."""
    with np.errstate(invalid="ignore"):
        lb = gain * (np.asarray(q_min) - q) / dt
        ub = gain * (np.asarray(q_max) - q) / dt
    if qdot_max is not None:
        lb = np.maximum(lb, -np.asarray(qdot_max))
        ub = np.minimum(ub, np.asarray(qdot_max))
    return lb, ub


def build(p: Params) -> Problem:
    rng = np.random.default_rng(p.seed)
    m, n = p.m, p.n
    J = jacobian(rng, m, n, p.rank) * p.j_scale
    xi = rng.normal(size=m)
    xi *= p.xi_scale / np.linalg.norm(xi)
    W = spd(rng, n, p.wkind, p.wcond) if p.vkind in ("w", "dw") else None
    Wx = None if p.wx == "none" or p.vkind in ("mp", "w") else spd(rng, m, p.wx, p.wcond)
    prob = Problem(p, J, xi, make_variant(p, W, Wx), W, Wx)
    if p.limits == "none":
        return prob
    x0 = reference(prob).x
    if x0 is None or not np.all(np.isfinite(x0)):
        x0 = np.linalg.lstsq(J, xi, rcond=None)[0]
    a = np.abs(x0)
    top = float(a.max()) + 1e-9
    if p.limits == "inactive":
        half = 10.0 * (a + top)
    elif p.limits == "active":
        half = 10.0 * (a + top)
        hit = rng.random(n) < 0.5
        hit[int(np.argmax(a))] = True
        half[hit] = rng.uniform(0.1, 0.9, int(hit.sum())) * a[hit]
        half = np.maximum(half, 1e-3 * top)
    else:  # tight
        half = np.full(n, 1e-3 * top)
    gain, dt = 0.95, 0.01
    q = rng.uniform(-1.0, 1.0, n)
    by_position = rng.random(n) < 0.5
    q_min = np.full(n, -np.inf)
    q_max = np.full(n, np.inf)
    qdot_max = np.where(by_position, np.inf, half)
    # position-realized bounds: asymmetric, the tighter side is `half`
    lo_half = np.where(rng.random(n) < 0.5, half, 3.0 * half)
    q_min[by_position] = (q - lo_half * dt / gain)[by_position]
    q_max[by_position] = (q + half * dt / gain)[by_position]
    use_vel = not np.all(np.isinf(qdot_max))
    limits = qprr.JointLimits(q_min, q_max, qdot_max if use_vel else None, gain=gain)
    lb, ub = box_formula(q_min, q_max, qdot_max if use_vel else None, gain, q, dt)
    return replace(prob, limits=limits, q=q, dt=dt, lb=lb, ub=ub)


# --------------------------------------------------------------------------------------------
# the independent reference (no qprr code)

mpmath.mp.dps = 40


@dataclass
class Ref:
    kind: str  # "x": compare θ̇; "task": compare Jθ̇; "unreliable"; "infeasible"
    x: np.ndarray | None = None


def _mp(a) -> mpmath.matrix:
    a = np.atleast_2d(np.asarray(a, dtype=np.float64))
    return mpmath.matrix(a.tolist())


def _np(v) -> np.ndarray:
    return np.array([float(v[i]) for i in range(v.rows)])


def _qp_data(prob: Problem):
    """The QP of the variant's textbook objective in 40-digit arithmetic: P, q, A, b (mpmath)
    with A, b None unless equality-constrained (fat J for MoorePenrose/Weighted)."""
    p, J, xi = prob.params, prob.J, prob.xi
    m, n = J.shape
    Jm, xim = _mp(J), _mp(xi).T
    if p.vkind in ("mp", "w"):
        if m < n:
            P = mpmath.eye(n) if prob.W is None else _mp(prob.W)
            return P, mpmath.zeros(n, 1), Jm, xim
        return Jm.T * Jm, -(Jm.T * xim), None, None
    Wx = mpmath.eye(m) if prob.Wx is None else _mp(prob.Wx)
    Wm = mpmath.eye(n) if prob.W is None else _mp(prob.W)
    rho2 = mpmath.mpf(p.rho) ** 2
    return Jm.T * Wx * Jm + rho2 * Wm, -(Jm.T * Wx * xim), None, None


def _kkt(P, q, A, b, lb, ub, lo: np.ndarray, hi: np.ndarray):
    """x (and the gradient of the Lagrangian) of the QP with the joints in lo/hi fixed at their
    bounds, from the KKT system in mpmath; None if that system is singular."""
    n = P.rows
    # equilibrate (the minimizer is unchanged): mpmath's LU calls a pivot below ‖K‖·ε singular
    sp = max(abs(v) for v in P) or mpmath.mpf(1)
    P, q = P / sp, q / sp
    if A is not None:
        sa = max(abs(v) for v in A) or mpmath.mpf(1)
        A, b = A / sa, b / sa
    fixed = lo | hi
    F = [i for i in range(n) if not fixed[i]]
    B = [i for i in range(n) if fixed[i]]
    xB = [mpmath.mpf(float(lb[i] if lo[i] else ub[i])) for i in B]
    me = 0 if A is None else A.rows
    k = len(F) + me
    x = mpmath.zeros(n, 1)
    for j, i in enumerate(B):
        x[i] = xB[j]
    if k:
        K = mpmath.zeros(k, k)
        r = mpmath.zeros(k, 1)
        for a, i in enumerate(F):
            for c, j in enumerate(F):
                K[a, c] = P[i, j]
            r[a] = -q[i] - mpmath.fsum(P[i, j] * x[j] for j in B)
            for e in range(me):
                K[a, len(F) + e] = A[e, i]
                K[len(F) + e, a] = A[e, i]
        for e in range(me):
            r[len(F) + e] = b[e] - mpmath.fsum(A[e, j] * x[j] for j in B)
        try:
            sol = mpmath.lu_solve(K, r)
        except ZeroDivisionError:
            return None
        if mpmath.norm(K * sol - r) > mpmath.mpf(10) ** -25 * (1 + mpmath.norm(r)):
            return None
        for a, i in enumerate(F):
            x[i] = sol[a]
        lam = sol[len(F):] if me else None
    else:
        lam = None
    g = P * x + q
    if lam is not None and me:
        g = g + A.T * lam
    return _np(x), _np(g)


def _certified(P, q, A, b, lb, ub, guess: np.ndarray,
               relative: bool = False) -> np.ndarray | None:
    """The exact minimizer from an active-set guess, after a few primal–dual corrections,
    certified by KKT (free joints within bounds, multipliers of the right sign); None if not.
    The guess's joints within 1e-9·max(1, ‖guess‖∞) of a bound start at it (``relative``:
    within 1e-9·‖guess‖∞, for boxes far below 1)."""
    n = P.rows
    Pn, qn = np.array(P.tolist(), dtype=float), _np(q)
    size = float(np.max(np.abs(guess))) if guess.size else 0.0
    scale = 1e-9 * (size if relative else max(1.0, size))
    hi = np.isfinite(ub) & (guess >= ub - scale)
    lo = np.isfinite(lb) & (guess <= lb + scale) & ~hi
    for _ in range(3 * n + 2):
        out = _kkt(P, q, A, b, lb, ub, lo, hi)
        if out is None:
            return None
        x, g = out
        s = 1e-12 * max(1.0, float(np.max(np.abs(x))))
        # multiplier slack relative to the problem's own scale (not to 1: a problem whose
        # gradient is 1e-18 at a 1e-12 box, J = 0 with small ρ, must still be judged right)
        gscale = max(float(np.max(np.abs(qn))), float(np.max(np.abs(Pn))) * float(
            np.max(np.abs(x))), TINY)
        gs = 1e-10 * gscale
        over = ~(lo | hi) & (x > ub + s)
        under = ~(lo | hi) & (x < lb - s)
        wrong_lo = lo & (g < -gs)
        wrong_hi = hi & (g > gs)
        if not (over.any() or under.any() or wrong_lo.any() or wrong_hi.any()):
            return x
        if over.any() or under.any():
            hi |= over
            lo |= under
        else:  # release the most wrong multiplier
            score = np.where(wrong_lo, -g, 0.0) + np.where(wrong_hi, g, 0.0)
            i = int(np.argmax(score))
            lo[i] = hi[i] = False
    return None


def _stacked(prob: Problem):
    """min ‖Aθ̇ − c‖² form of a damped objective: A = [L_xᵀJ; ρL_wᵀ], c = [L_xᵀξ; 0]."""
    J, xi, p = prob.J, prob.xi, prob.params
    n = J.shape[1]
    Lx = np.eye(J.shape[0]) if prob.Wx is None else np.linalg.cholesky(prob.Wx)
    Lw = np.eye(n) if prob.W is None else np.linalg.cholesky(prob.W)
    A = np.vstack([Lx.T @ J, p.rho * Lw.T])
    c = np.concatenate([Lx.T @ xi, np.zeros(n)])
    return A, c


def reference(prob: Problem) -> Ref:
    """The variant's exact θ̇ for the given data (or its task-space image when the minimizer is
    not unique), computed without qprr."""
    p, J, xi = prob.params, prob.J, prob.xi
    m, n = J.shape
    lb, ub = prob.lb, prob.ub
    boxed = lb is not None
    s = np.linalg.svd(J, compute_uv=False)
    deficient = s[-1] <= 1e-13 * max(s[0], TINY) or p.rank == "exact"
    eq = p.vkind in ("mp", "w")
    if not boxed:
        lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
    # the guess (active set) from SciPy
    if eq and m < n:
        if deficient:
            return Ref("task", np.linalg.lstsq(J, xi, rcond=1e-10)[0])
        if boxed:
            if not feasible(J, xi, lb, ub):
                return Ref("infeasible")
            Lw = np.eye(n) if prob.W is None else np.linalg.cholesky(prob.W)
            mu = 1e6 / max(float(s[-1]), 1e-12)
            A = np.vstack([Lw.T, mu * J])
            c = np.concatenate([np.zeros(n), mu * xi])
            guess = lsq_linear(A, c, bounds=(lb, ub), method="bvls", tol=1e-14).x
        else:
            guess = np.linalg.lstsq(J, xi, rcond=None)[0]
    elif eq:  # square / tall: min ½‖Jθ̇ − ξ‖² (W plays no part)
        if deficient:
            if p.vkind == "mp" and not boxed:
                return Ref("x", np.linalg.lstsq(J, xi, rcond=1e-10)[0])  # min-norm
            g = lsq_linear(J, xi, bounds=(lb, ub), method="bvls", tol=1e-14).x if boxed \
                else np.linalg.lstsq(J, xi, rcond=1e-10)[0]
            return Ref("task", g)
        guess = (lsq_linear(J, xi, bounds=(lb, ub), method="bvls", tol=1e-14).x if boxed
                 else np.linalg.lstsq(J, xi, rcond=None)[0])
    else:
        A, c = _stacked(prob)
        guess = (lsq_linear(A, c, bounds=(lb, ub), method="bvls", tol=1e-14).x if boxed
                 else np.linalg.lstsq(A, c, rcond=None)[0])
        if p.rho == 0.0 and (m < n or deficient):
            return Ref("task", guess)  # only Jθ̇ is unique
    P, q, Aeq, beq = _qp_data(prob)
    x = _certified(P, q, Aeq, beq, lb, ub, guess)
    return Ref("unreliable") if x is None else Ref("x", x)


def feasible(J, xi, lb, ub, margin: float = 0.0) -> bool:
    """{θ̇ : Jθ̇ = ξ, lb + δ ≤ θ̇ ≤ ub − δ} ≠ ∅ (LP, HiGHS), δ = margin·max(1, |bounds|)."""
    lo = np.where(np.isfinite(lb), lb + margin * np.maximum(1, np.abs(lb)), -np.inf)
    hi = np.where(np.isfinite(ub), ub - margin * np.maximum(1, np.abs(ub)), np.inf)
    if np.any(lo > hi):
        return False
    bounds = [(None if not np.isfinite(a) else a, None if not np.isfinite(b) else b)
              for a, b in zip(lo, hi, strict=True)]
    res = linprog(np.zeros(J.shape[1]), A_eq=J, b_eq=xi, bounds=bounds, method="highs")
    return bool(res.status == 0)


# --------------------------------------------------------------------------------------------
# classification of one solve (shared with tests/fuzz_report.py)


def within(x, ref, rel=REL, floor=ABS) -> tuple[bool, float]:
    err = float(np.max(np.abs(x - ref))) if x.size else 0.0
    scale = max(float(np.max(np.abs(ref))) if ref.size else 0.0, TINY)
    return err <= rel * scale + floor, err / scale


def rate_floor(J: np.ndarray, xi: np.ndarray) -> float:
    """The absolute floor ABS·min(1, ‖ξ‖∞/‖J‖max) (see ABS)."""
    jmax = float(np.max(np.abs(J))) if J.size else 0.0
    xmax = float(np.max(np.abs(xi))) if xi.size else 0.0
    return ABS * (1.0 if jmax == 0.0 else min(1.0, xmax / jmax))


def wrong_answer(prob: Problem, sol, ref: Ref | None = None) -> str:
    """"" when sol.qdot is right (or cannot be judged), else what is wrong (property 1)."""
    ref = reference(prob) if ref is None else ref
    floor = rate_floor(prob.J, prob.xi)
    x = np.asarray(sol.qdot, dtype=np.float64)
    if x.shape != (prob.J.shape[1],) or not np.all(np.isfinite(x)):
        return f"malformed qdot {x!r}"
    if ref.kind == "x":
        ok, rel = within(x, ref.x, floor=floor)
        if not ok and _better_certified(prob, x, ref.x, floor):
            return ""  # the reference was the worse of two KKT points (see _better_certified)
        return "" if ok else f"relative error {rel:.3g} vs the reference"
    if ref.kind == "task":
        ok, rel = within(prob.J @ x, prob.J @ ref.x, floor=floor * float(np.max(np.abs(prob.J))))
        return "" if ok else f"task-space relative error {rel:.3g} vs the reference"
    if ref.kind == "infeasible":
        # an LP said infeasible: a returned answer must then at least meet Jθ̇ = ξ and the box
        ok, rel = within(prob.J @ x, prob.xi)
        lb, ub = prob.lb, prob.ub
        inside = bool(np.all(x >= lb - 1e-9 * np.maximum(1, np.abs(lb)))
                      and np.all(x <= ub + 1e-9 * np.maximum(1, np.abs(ub))))
        return "" if ok and inside else "answer to an infeasible problem"
    return ""


def _better_certified(prob: Problem, x: np.ndarray, ref_x: np.ndarray, floor: float) -> bool:
    """Is qprr's x, which the reference disagrees with, itself the certified minimizer?

    The reference certifies its point by KKT with a multiplier slack (``_certified``); where
    a multiplier is of the order of round-off (a box of 1e-10 rad/s on an ill-conditioned
    objective), two points can pass that test. Then x counts as right when the same
    certification started from x's own active set gives x back and its exact objective (40
    digits, the textbook objective's data) is not above the reference's: of two feasible points
    the reference with the higher objective is not the minimizer. (The certification starts
    from the joints within 1e-9·‖x‖∞ of a bound: the reference's own start, within 1e-9 of
    one, puts a joint whose box is 1e-10 wide at both of its bounds.)"""
    lb = np.full(x.size, -np.inf) if prob.lb is None else prob.lb
    ub = np.full(x.size, np.inf) if prob.ub is None else prob.ub
    P, q, A, b = _qp_data(prob)
    mine = _certified(P, q, A, b, lb, ub, x, relative=True)
    if mine is None or not within(x, mine, floor=floor)[0]:
        return False

    def f(v: np.ndarray) -> mpmath.mpf:
        y = _mp(v).T
        return (y.T * P * y)[0] / 2 + (q.T * y)[0]

    return bool(f(mine) <= f(ref_x))


def bound_violation(lb, ub, x) -> str:
    lb, ub = np.asarray(lb, dtype=float), np.asarray(ub, dtype=float)
    lo = lb - 1e-9 * np.maximum(1.0, np.abs(lb))
    hi = ub + 1e-9 * np.maximum(1.0, np.abs(ub))
    bad = np.flatnonzero((x < lo) | (x > hi))
    if not bad.size:
        return ""
    i = int(bad[0])
    return f"joint {i}: {x[i]!r} ∉ [{lb[i]!r}, {ub[i]!r}]"


def nonfinite(sol, check_on: bool = True) -> str:
    fields = {"qdot": sol.qdot, "residual": sol.residual}
    if sol.closed_form is not None:
        fields["closed_form"] = sol.closed_form
    if check_on:
        fields["deviation"] = sol.deviation
    bad = [k for k, v in fields.items() if not np.all(np.isfinite(np.asarray(v, dtype=float)))]
    return ", ".join(bad)


def classify(prob: Problem, out, ref: Ref | None = None) -> dict[str, str]:
    """Categories violated by one outcome of qprr.solve (empty: fine)."""
    bad: dict[str, str] = {}
    if isinstance(out, BaseException):
        if not isinstance(out, qprr.QprrError):
            bad["untyped"] = f"{type(out).__name__}: {out}"
        return bad
    if msg := nonfinite(out):
        bad["nonfinite"] = msg
    if msg := wrong_answer(prob, out, ref):
        bad["wrong"] = msg
    if prob.lb is not None:
        for name, (lb, ub) in {"reported": (out.lb, out.ub), "formula": (prob.lb, prob.ub)}.items():
            if lb is None or ub is None:
                bad["bounds"] = f"no {name} box"
            elif msg := bound_violation(lb, ub, np.asarray(out.qdot)):
                bad["bounds"] = f"{name} box: {msg}"
    return bad


def run_solve(prob: Problem, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return assert_fast(qprr.solve, prob.J, prob.xi, prob.variant, **prob.kwargs(), **kw,
                           label=repr(prob.params))


# --------------------------------------------------------------------------------------------
# strategies


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0 ** e)


@st.composite
def params(draw, solvers=(None,), vkinds=("mp", "w", "d", "dw"),
           limits=("none", "inactive", "active", "tight"),
           ranks=("full", "full", "numdef", "exact")) -> Params:
    vkind = draw(st.sampled_from(vkinds))
    damped = vkind in ("d", "dw")
    rho = draw(st.one_of(st.just(0.0), log_uniform(1e-4, 1.0))) if damped else 0.0
    return Params(
        m=draw(st.integers(3, 6)),
        n=draw(st.integers(1, 10)),
        rank=draw(st.sampled_from(ranks)),
        vkind=vkind,
        rcond=draw(st.sampled_from([1e-6, 1e-10, 0.0])),
        rho=rho,
        wkind=draw(st.sampled_from(["diag", "full"])),
        wcond=draw(log_uniform(1.0, 1e4)),
        wx=draw(st.sampled_from(["none", "diag", "full"])) if damped else "none",
        limits=draw(st.sampled_from(limits)),
        xi_scale=draw(st.one_of(st.just(1.0), log_uniform(1e-6, 10.0))),
        j_scale=1.0,
        seed=draw(st.integers(0, 2**32 - 1)),
        solver=draw(st.sampled_from(solvers)),
    )


def random_params(rng: np.random.Generator, solvers=(None,)) -> Params:
    """The same distribution as ``params`` with numpy (for tests/fuzz_report.py)."""
    vkind = str(rng.choice(["mp", "w", "d", "dw"]))
    damped = vkind in ("d", "dw")
    rho = (0.0 if rng.random() < 0.25 else 10 ** rng.uniform(-4, 0)) if damped else 0.0
    return Params(
        m=int(rng.integers(3, 7)), n=int(rng.integers(1, 11)),
        rank=str(rng.choice(["full", "full", "numdef", "exact"])), vkind=vkind,
        rcond=float(rng.choice([1e-6, 1e-10, 0.0])), rho=float(rho),
        wkind=str(rng.choice(["diag", "full"])), wcond=float(10 ** rng.uniform(0, 4)),
        wx=str(rng.choice(["none", "diag", "full"])) if damped else "none",
        limits=str(rng.choice(["none", "inactive", "active", "tight"])),
        xi_scale=1.0 if rng.random() < 0.5 else float(10 ** rng.uniform(-6, 1)),
        seed=int(rng.integers(0, 2**32 - 1)),
        solver=solvers[int(rng.integers(len(solvers)))])


def check(prob: Problem, out, categories=("untyped", "nonfinite", "wrong", "bounds")) -> None:
    note(f"params = {prob.params!r}")
    bad = {k: v for k, v in classify(prob, out).items() if k in categories}
    if not isinstance(out, BaseException):
        note(f"qdot = {out.qdot!r}, solver = {out.solver}, "
             f"fallback = {getattr(out, 'fallback', None)!r}")
    assert not bad, bad


# --------------------------------------------------------------------------------------------
# property 1: no silent wrong answer


def _reproducer() -> tuple[np.ndarray, np.ndarray]:
    r = np.random.default_rng(0)
    U = np.linalg.qr(r.normal(size=(6, 6)))[0][:, :4]
    V = np.linalg.qr(r.normal(size=(4, 4)))[0]
    J = U @ np.diag([3, 0.07, 1.3e-7, 7.4e-8]) @ V.T
    return J, r.normal(size=6)


def _custom(J, xi, variant, vkind="mp", rho=0.0, solver=None) -> Problem:
    J = np.asarray(J, dtype=float)
    p = Params(m=J.shape[0], n=J.shape[1], vkind=vkind, rho=rho, solver=solver)
    return Problem(p, J, np.asarray(xi, dtype=float), variant, None, None)


@fails_today
def test_p1_reproducer_rank_deficient_moore_penrose() -> None:
    J, xi = _reproducer()
    prob = _custom(J, xi, qprr.MoorePenrose(rcond=1e-10))
    ref = np.linalg.lstsq(J, xi, rcond=None)[0]
    assert within(reference(prob).x, ref, rel=1e-8)[0]  # the lstsq and 40-digit references agree
    check(prob, run_solve(prob))


@fails_today
def test_p1_huge_jacobian() -> None:
    """solve(1e200·J, ξ, MoorePenrose()): θ̇ = 1e-200·J⁺ξ is representable (today: θ̇ = 0)."""
    J = np.random.default_rng(0).normal(size=(6, 7))
    prob = _custom(1e200 * J, np.ones(6), qprr.MoorePenrose())
    check(prob, run_solve(prob))


@fails_today
def test_p1_complex_jacobian_is_refused() -> None:
    J = np.eye(3, 4) * (1 + 1j)
    out = run_solve(_custom(np.eye(3, 4), np.ones(3), qprr.MoorePenrose()))
    assert not isinstance(out, BaseException)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out, _ = timed(qprr.solve, J, np.ones(3), qprr.MoorePenrose())
    assert isinstance(out, qprr.QprrError), f"complex J gave {out!r}"


@fails_today
def test_p1_huge_twist_damped() -> None:
    rng = np.random.default_rng(2)
    J = rng.normal(size=(6, 7))
    xi = 1e300 * rng.normal(size=6)
    prob = _custom(J, xi, qprr.Damped(), vkind="d", rho=0.05)
    check(prob, run_solve(prob))


TINY_TWISTS = [  # found by the fuzz: ‖ξ‖ ≤ 2e-5 with small ρ (relative errors 4e-2 … 7e-4)
    Params(m=5, n=6, vkind="d", rho=1.251820689847262e-4, wcond=459.07533015413657, wx="full",
           xi_scale=3.2024565666399067e-06, seed=2383186137, solver="clarabel"),
    Params(m=5, n=10, vkind="d", rho=4.924301342195288e-4, wcond=72.70436801882435,
           wx="diag", xi_scale=2.364807628074058e-06, seed=3692025637, solver="clarabel"),
    Params(m=3, n=7, vkind="d", rho=1.1652682258749499e-4, wcond=1.075573721147345,
           xi_scale=4.870378994238559e-06, seed=159129126, solver="clarabel"),
    Params(m=4, n=6, vkind="d", rho=1.9895893245129448e-4, wcond=699.1065996262804, wx="full",
           xi_scale=1.8239128328820067e-05, seed=2158414174, solver="piqp"),
    Params(m=4, n=7, vkind="d", rho=2.1653172631854036e-4, wcond=61.36730705198091,
           wx="diag", xi_scale=2.9772083196681437e-06, seed=967047615, solver="piqp"),
    *(Params(m=6, n=7, vkind="d", rho=0.05, xi_scale=2e-5, seed=seed, solver=solver)
      for solver in ("piqp", "clarabel") for seed in range(2)),
]


@pytest.mark.parametrize("p", [
    pytest.param(p, id=f"{p.solver}-{p.seed}", marks=[fails_today] if p.rho < 0.01 else [])
    for p in TINY_TWISTS if p.solver in BACKENDS])
def test_p1_tiny_twists(p: Params) -> None:
    prob = build(p)
    check(prob, run_solve(prob))


@fails_today
@budget(4)
@given(params())
@example(Params(m=6, n=4, rank="numdef", vkind="mp", rcond=1e-10, seed=0))
def test_p1_no_silent_wrong_answer(p: Params) -> None:
    """Default solver policy: a returned qdot matches the reference to 1e-6 relative."""
    prob = build(p)
    check(prob, run_solve(prob), ("untyped", "wrong"))


@fails_today
@budget(4)
@given(params(solvers=tuple(BACKENDS)))
@example(Params(m=6, n=7, vkind="d", rho=0.05, xi_scale=2e-5, solver="piqp"))
@example(Params(m=6, n=7, vkind="d", rho=0.05, xi_scale=2e-5, solver="clarabel"))
# The fuzz report's one wrong answer (12,000 cases): cond(P) = 1.7e15 with three bounds active;
# clarabel and daqp fail, and quadprog's active set was accepted on round-off multipliers.
@example(Params(m=6, n=6, rank="numdef", vkind="mp", rcond=1e-10, wkind="diag",
                wcond=45.71609670789063, limits="tight", xi_scale=1.0810180377535904e-06,
                seed=2671008078, solver="clarabel"))
@example(Params(m=5, n=4, rank="numdef", vkind="w", rcond=1e-10, wcond=16.323152973240145,
                xi_scale=0.018862057847841552, seed=2343973586, solver="quadprog"))  # 1.5e-3
def test_p1_no_silent_wrong_answer_any_backend(p: Params) -> None:
    prob = build(p)
    check(prob, run_solve(prob), ("untyped", "wrong"))


# --------------------------------------------------------------------------------------------
# property 2: bounds hold (the box reported in sol.lb/ub and the JointLimits formula's)


@fails_today
@budget(3)
@given(params(solvers=tuple(BACKENDS), limits=("inactive", "active", "tight")))
@example(Params(m=3, n=9, vkind="dw", rcond=0.0, rho=0.001043795210903301,
                wcond=33.35768183007405, wx="diag", limits="active",
                xi_scale=6.686194240490659e-06, seed=1978299650, solver="daqp"))
def test_p2_bounds_hold(p: Params) -> None:
    prob = build(p)
    check(prob, run_solve(prob), ("untyped", "bounds"))


# --------------------------------------------------------------------------------------------
# property 3: every failure typed

J34 = np.random.default_rng(5).normal(size=(3, 4))
XI3 = np.array([0.1, -0.2, 0.3])
RAISE, MAYBE = "raise", "maybe"  # must raise a QprrError / may also return a valid answer
INPUT = "input"  # must raise qprr.InputError
SINGULAR = "singular"  # SingularJacobianError or a valid answer (never LinAlgError)


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def _singular() -> np.ndarray:
    J = J34.copy()
    J[2] = J[0] + J[1]  # rank 2, exactly (to round-off)
    J[:, 3] = 0.0
    J[2, :3] = 0.0
    return J


def _spd4() -> np.ndarray:
    return np.diag([1.0, 2.0, 3.0, 4.0])


LIM4 = qprr.JointLimits(-np.ones(4), np.ones(4), 2.0)
BAD_SOLVE: dict[str, tuple[str, dict]] = {
    "J-nan": (RAISE, {"J": np.where(J34 > 0, np.nan, J34)}),
    "J-inf": (RAISE, {"J": np.where(J34 > 0, np.inf, J34)}),
    "xi-nan": (RAISE, {"xi": np.array([np.nan, 0, 0])}),
    "xi-inf": (RAISE, {"xi": np.array([np.inf, 0, 0])}),
    "J-1d": (RAISE, {"J": np.ones(4)}),
    "J-3d": (RAISE, {"J": np.ones((2, 3, 4))}),
    "J-empty": (RAISE, {"J": np.ones((0, 4))}),
    "J-scalar": (RAISE, {"J": 3.0}),
    "xi-short": (RAISE, {"xi": np.ones(2)}),
    "xi-2d": (RAISE, {"xi": np.ones((3, 1))}),
    "J-ragged": (RAISE, {"J": [[1.0, 2.0], [3.0]]}),
    "xi-ragged": (RAISE, {"xi": [1.0, [2.0, 3.0], 4.0]}),
    "J-string": (RAISE, {"J": "abc"}),
    "xi-string": (RAISE, {"xi": "abc"}),
    "J-None": (RAISE, {"J": None}),
    "xi-None": (RAISE, {"xi": None}),
    "J-complex": (RAISE, {"J": J34 * (1 + 1j)}),
    "xi-complex": (RAISE, {"xi": XI3 * 1j}),
    "J-bool": (MAYBE, {"J": np.eye(3, 4, dtype=bool)}),
    "J-object-numbers": (MAYBE, {"J": J34.astype(object)}),
    "J-object-strings": (RAISE, {"J": np.array([["a"] * 4] * 3, dtype=object)}),
    "J-list": ("work", {"J": J34.tolist()}),
    "xi-list": ("work", {"xi": XI3.tolist()}),
    "J-readonly": ("work", {"J": _ro(J34)}),
    "variant-None": (RAISE, {"variant": None}),
    "variant-string": (RAISE, {"variant": "damped"}),
    "variant-class": (RAISE, {"variant": qprr.Damped}),
    "limits-dict": (RAISE, {"limits": {"q_min": -np.ones(4), "q_max": np.ones(4)},
                            "q": np.zeros(4), "dt": 0.01}),
    "limits-wrong-n": (RAISE, {"limits": qprr.JointLimits(-np.ones(3), np.ones(3)),
                               "q": np.zeros(3), "dt": 0.01}),
    "q-missing": (RAISE, {"limits": LIM4, "dt": 0.01}),
    "dt-missing": (RAISE, {"limits": LIM4, "q": np.zeros(4)}),
    "q-nan": (RAISE, {"limits": LIM4, "q": np.array([np.nan, 0, 0, 0]), "dt": 0.01}),
    "q-short": (RAISE, {"limits": LIM4, "q": np.zeros(3), "dt": 0.01}),
    "q-string": (RAISE, {"limits": LIM4, "q": "abcd", "dt": 0.01}),
    "q-outside": (RAISE, {"limits": LIM4, "q": np.full(4, 3.0), "dt": 0.01}),
    "q-list": ("work", {"limits": LIM4, "q": [0.0] * 4, "dt": 0.01}),
    "dt-zero": (RAISE, {"limits": LIM4, "q": np.zeros(4), "dt": 0.0}),
    "dt-negative": (RAISE, {"limits": LIM4, "q": np.zeros(4), "dt": -0.01}),
    "dt-nan": (RAISE, {"limits": LIM4, "q": np.zeros(4), "dt": float("nan")}),
    "dt-string": (RAISE, {"limits": LIM4, "q": np.zeros(4), "dt": "fast"}),
    "dt-array": (RAISE, {"limits": LIM4, "q": np.zeros(4), "dt": np.ones(2)}),
    "tolerance-nan": (INPUT, {"tolerance": float("nan")}),
    "tolerance-negative": (INPUT, {"tolerance": -1e-8}),
    "tolerance-inf": (MAYBE, {"tolerance": float("inf")}),
    "tolerance-string": (RAISE, {"tolerance": "tight"}),
    "cross_check-bogus": (INPUT, {"cross_check": "bogus"}),
    "cross_check-None": (RAISE, {"cross_check": None}),
    "solver-unknown": (RAISE, {"solver": "nosuchsolver"}),
    "solver-int": (RAISE, {"solver": 3}),
    "solver-object": (RAISE, {"solver": object()}),
    "moore_penrose-rcond0-singular": (SINGULAR, {"J": _singular(),
                                              "variant": qprr.MoorePenrose(rcond=0.0)}),
    "damped-rho0-singular": (SINGULAR, {"J": _singular(), "variant": qprr.Damped(rho=0.0)}),
    "weighted-rcond0-singular": (SINGULAR, {"J": _singular(),
                                         "variant": qprr.Weighted(W=_spd4(), rcond=0.0)}),
    "damped-rho0-zero-J": (SINGULAR, {"J": np.zeros((3, 4)), "variant": qprr.Damped(rho=0.0)}),
    "moore_penrose-zero-J": (SINGULAR, {"J": np.zeros((3, 4)),
                                     "variant": qprr.MoorePenrose(rcond=0.0)}),
    "weighted-readonly-W": ("work", {"variant": qprr.Weighted(W=_ro(_spd4()))}),
    "weighted-list-W": ("work", {"variant": qprr.Weighted(W=_spd4().tolist())}),
    "weighted-W-wrong-n": (RAISE, {"variant": qprr.Weighted(W=np.eye(5))}),
    "damped-Wx-wrong-m": (RAISE, {"variant": qprr.Damped(Wx=np.eye(4))}),
    "damped-rho-1e200": (MAYBE, {"variant": ("ctor", lambda: qprr.Damped(rho=1e200))}),
    "damped-rho-1e-200": (MAYBE, {"variant": ("ctor", lambda: qprr.Damped(rho=1e-200))}),
    "damped-weighted-rho-1e200": (MAYBE, {"variant": ("ctor", lambda: qprr.DampedWeighted(
        W=_spd4(), rho=1e200))}),
}

BAD_CTORS: dict[str, tuple[str, Any]] = {
    "Damped-rho-negative": (RAISE, lambda: qprr.Damped(rho=-0.1)),
    "Damped-rho-nan": (RAISE, lambda: qprr.Damped(rho=float("nan"))),
    "Damped-rho-inf": (RAISE, lambda: qprr.Damped(rho=float("inf"))),
    "Damped-rho-string": (RAISE, lambda: qprr.Damped(rho="big")),
    "Damped-rho-None": (RAISE, lambda: qprr.Damped(rho=None)),
    "Damped-rho-array": (RAISE, lambda: qprr.Damped(rho=np.ones(2))),
    "Damped-rho-complex": (RAISE, lambda: qprr.Damped(rho=1j)),
    "Damped-Wx-nonSPD": (RAISE, lambda: qprr.Damped(Wx=-np.eye(3))),
    "Damped-Wx-string": (RAISE, lambda: qprr.Damped(Wx="eye")),
    "Damped-Wx-ragged": (RAISE, lambda: qprr.Damped(Wx=[[1.0, 0.0], [0.0]])),
    "MoorePenrose-rcond-negative": (RAISE, lambda: qprr.MoorePenrose(rcond=-1.0)),
    "MoorePenrose-rcond-nan": (RAISE, lambda: qprr.MoorePenrose(rcond=float("nan"))),
    "MoorePenrose-rcond-string": (RAISE, lambda: qprr.MoorePenrose(rcond="small")),
    "MoorePenrose-rcond-None": (RAISE, lambda: qprr.MoorePenrose(rcond=None)),
    "Weighted-W-nonSPD": (RAISE, lambda: qprr.Weighted(W=np.diag([1.0, -1.0, 1.0, 1.0]))),
    "Weighted-W-singular": (RAISE, lambda: qprr.Weighted(W=np.diag([1.0, 0.0, 1.0, 1.0]))),
    "Weighted-W-nonsymmetric": (RAISE, lambda: qprr.Weighted(W=np.eye(4) + np.triu(
        np.ones((4, 4)), 1))),
    "Weighted-W-nan": (RAISE, lambda: qprr.Weighted(W=np.diag([1.0, np.nan, 1.0, 1.0]))),
    "Weighted-W-inf": (RAISE, lambda: qprr.Weighted(W=np.diag([1.0, np.inf, 1.0, 1.0]))),
    "Weighted-W-nonsquare": (RAISE, lambda: qprr.Weighted(W=np.ones((3, 4)))),
    "Weighted-W-3d": (RAISE, lambda: qprr.Weighted(W=np.ones((2, 2, 2)))),
    "Weighted-W-scalar": (RAISE, lambda: qprr.Weighted(W=2.0)),
    "Weighted-W-empty": (RAISE, lambda: qprr.Weighted(W=np.ones((0, 0)))),
    "Weighted-W-string": (RAISE, lambda: qprr.Weighted(W="identity")),
    "Weighted-W-ragged": (RAISE, lambda: qprr.Weighted(W=[[1.0, 0.0], [0.0]])),
    "Weighted-W-complex": (RAISE, lambda: qprr.Weighted(W=np.eye(4) * (1 + 1j))),
    "Weighted-W-object": (RAISE, lambda: qprr.Weighted(W=np.array([[None] * 2] * 2))),
    "Weighted-W-bool": (MAYBE, lambda: qprr.Weighted(W=np.eye(4, dtype=bool))),
    "DampedWeighted-W-nonSPD": (RAISE, lambda: qprr.DampedWeighted(W=-np.eye(4))),
    "DampedWeighted-rho-negative": (RAISE, lambda: qprr.DampedWeighted(W=np.eye(4), rho=-1)),
    "JointLimits-min>max": (RAISE, lambda: qprr.JointLimits(np.ones(4), -np.ones(4))),
    "JointLimits-nan": (RAISE, lambda: qprr.JointLimits(np.full(4, np.nan), np.ones(4))),
    "JointLimits-shapes": (RAISE, lambda: qprr.JointLimits(-np.ones(3), np.ones(4))),
    "JointLimits-ragged": (RAISE, lambda: qprr.JointLimits([-1.0, [-1.0]], [1.0, 1.0])),
    "JointLimits-string": (RAISE, lambda: qprr.JointLimits("low", "high")),
    "JointLimits-None": (RAISE, lambda: qprr.JointLimits(None, None)),
    "JointLimits-complex": (RAISE, lambda: qprr.JointLimits(-np.ones(4) * 1j, np.ones(4))),
    "JointLimits-2d": (RAISE, lambda: qprr.JointLimits(-np.ones((2, 2)), np.ones((2, 2)))),
    "JointLimits-qdot_max-wrong-length": (RAISE, lambda: qprr.JointLimits(
        -np.ones(4), np.ones(4), np.ones(3))),
    "JointLimits-qdot_max-zero": (RAISE, lambda: qprr.JointLimits(-np.ones(4), np.ones(4), 0.0)),
    "JointLimits-qdot_max-string": (RAISE, lambda: qprr.JointLimits(
        -np.ones(4), np.ones(4), "fast")),
    "JointLimits-gain-zero": (RAISE, lambda: qprr.JointLimits(-np.ones(4), np.ones(4), gain=0)),
    "JointLimits-gain-nan": (RAISE, lambda: qprr.JointLimits(
        -np.ones(4), np.ones(4), gain=float("nan"))),
    "JointLimits-gain-string": (RAISE, lambda: qprr.JointLimits(
        -np.ones(4), np.ones(4), gain="x")),
    "JointLimits-names-wrong-length": (RAISE, lambda: qprr.JointLimits(
        -np.ones(4), np.ones(4), names=["a"])),
    "JointLimits-lists": ("work", lambda: qprr.JointLimits([-1.0] * 4, [1.0] * 4, [2.0] * 4)),
    "JointLimits-readonly": ("work", lambda: qprr.JointLimits(
        _ro(-np.ones(4)), _ro(np.ones(4)), _ro(np.full(4, 2.0)))),
    "Robot.load-None": (RAISE, lambda: qprr.Robot.load(None)),
    "Robot.load-int": (RAISE, lambda: qprr.Robot.load(3)),
    "Robot.load-unknown": (RAISE, lambda: qprr.Robot.load("nosuchrobot")),
}


def _valid_answer(J, xi, variant_obj, sol) -> str:
    """For a MAYBE case that returned: the answer must be finite and right (task space)."""
    if msg := nonfinite(sol):
        return f"non-finite {msg}"
    Jf = np.asarray(J, dtype=float)
    ref = np.linalg.lstsq(Jf, np.asarray(xi, dtype=float), rcond=1e-10)[0]
    rho = getattr(variant_obj, "rho", 0.0)
    if rho and rho > 0:
        return ""  # damping changes the answer: finiteness is what is asked here
    ok, rel = within(Jf @ sol.qdot, Jf @ ref)
    return "" if ok else f"task-space error {rel:.3g}"


@pytest.mark.parametrize("case", cases("test_p3_solve_failures_typed", BAD_SOLVE))
def test_p3_solve_failures_typed(case: str) -> None:
    mode, kw = BAD_SOLVE[case]
    args = {"J": J34, "xi": XI3, "variant": qprr.Damped()}
    args.update(kw)
    variant = args.pop("variant")
    if isinstance(variant, tuple):  # a constructor that may itself raise
        variant, _ = timed(variant[1])
        if isinstance(variant, BaseException):
            assert isinstance(variant, qprr.QprrError), repr(variant)
            return
    J, xi = args.pop("J"), args.pop("xi")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = assert_fast(qprr.solve, J, xi, variant, **args, label=case)
    if isinstance(out, BaseException):
        assert isinstance(out, qprr.QprrError), f"untyped {type(out).__name__}: {out}"
        assert mode != "work", f"{case} must work, raised {out!r}"
        if mode == INPUT:
            assert isinstance(out, qprr.InputError), f"{case}: expected InputError, got {out!r}"
        if mode == SINGULAR:
            assert isinstance(out, qprr.SingularJacobianError), \
                f"{case}: expected SingularJacobianError (or a valid answer), got {out!r}"
        return
    assert mode not in (RAISE, INPUT), f"{case}: expected a QprrError, got a Solution {out.qdot!r}"
    if mode == "work":  # must equal the plain-array answer
        base = dict(kw)
        for k in ("J", "xi", "q"):
            if k in base:
                base[k] = np.array(base[k], dtype=float)
        if "variant" in base:
            base.pop("variant")
        plain = qprr.solve(base.pop("J", J34), base.pop("xi", XI3),
                           variant if "variant" in kw else qprr.Damped(), **base)
        np.testing.assert_allclose(out.qdot, plain.qdot, rtol=1e-12, atol=1e-15)
    else:
        msg = _valid_answer(J, xi, variant, out)
        assert not msg, msg


@pytest.mark.parametrize("case", cases("test_p3_constructor_failures_typed", BAD_CTORS))
def test_p3_constructor_failures_typed(case: str) -> None:
    mode, ctor = BAD_CTORS[case]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out, _ = timed(ctor)
    if isinstance(out, BaseException):
        assert isinstance(out, qprr.QprrError), f"untyped {type(out).__name__}: {out}"
        assert mode != "work", f"{case} must work, raised {out!r}"
        return
    assert mode != RAISE, f"{case}: expected a QprrError, got {out!r}"
    if isinstance(out, qprr.Variant):  # it must then work on a 3×4 problem
        sol = assert_fast(qprr.solve, J34, XI3, out, label=case)
        assert not isinstance(sol, BaseException) or isinstance(sol, qprr.QprrError), repr(sol)
    if isinstance(out, qprr.JointLimits):
        sol = assert_fast(qprr.solve, J34, XI3, qprr.Damped(), limits=out, q=np.zeros(4),
                          dt=0.01, label=case)
        ref = qprr.solve(J34, XI3, qprr.Damped(), limits=LIM4, q=np.zeros(4), dt=0.01)
        np.testing.assert_allclose(sol.qdot, ref.qdot, rtol=1e-12, atol=1e-15)


_GARBAGE = st.one_of(
    st.none(), st.text(max_size=3), st.booleans(), st.integers(-3, 3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.complex_numbers(max_magnitude=2.0),
    st.lists(st.one_of(st.floats(), st.lists(st.floats(), max_size=2)), max_size=5),
    st.builds(lambda s, v: np.full(s, v), st.tuples(st.integers(0, 4), st.integers(0, 5)),
              st.sampled_from([0.0, 1.0, np.nan, np.inf, -np.inf, 1e308])),
)


@fails_today
@budget(4)
@given(slot=st.sampled_from(["J", "xi", "variant", "limits", "q", "dt", "solver",
                             "cross_check", "tolerance"]), value=_GARBAGE)
def test_p3_garbage_arguments_typed(slot: str, value: Any) -> None:
    args: dict[str, Any] = {"J": J34, "xi": XI3, "variant": qprr.Damped(), "limits": LIM4,
                            "q": np.zeros(4), "dt": 0.01}
    args[slot] = value
    J, xi, variant = args.pop("J"), args.pop("xi"), args.pop("variant")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = assert_fast(qprr.solve, J, xi, variant, **args, label=f"{slot}={value!r}")
    if isinstance(out, BaseException):
        assert isinstance(out, qprr.QprrError), f"untyped {type(out).__name__}: {out}"
    else:
        assert not nonfinite(out), nonfinite(out)


@fails_today
@budget(2)
@given(rho=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.none(),
                     st.text(max_size=2)),
       ctor=st.sampled_from(["Damped", "DampedWeighted", "MoorePenrose", "Weighted"]))
def test_p3_variant_parameters_typed(rho: Any, ctor: str) -> None:
    def make():
        if ctor == "Damped":
            return qprr.Damped(rho=rho)
        if ctor == "DampedWeighted":
            return qprr.DampedWeighted(W=_spd4(), rho=rho)
        if ctor == "MoorePenrose":
            return qprr.MoorePenrose(rcond=rho)
        return qprr.Weighted(W=_spd4(), rcond=rho)

    v, _ = timed(make)
    if isinstance(v, BaseException):
        assert isinstance(v, qprr.QprrError), f"untyped {type(v).__name__}: {v}"
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = assert_fast(qprr.solve, J34, XI3, v, label=f"{ctor}({rho!r})")
    if isinstance(out, BaseException):
        assert isinstance(out, qprr.QprrError), f"untyped {type(out).__name__}: {out}"
    else:
        assert not nonfinite(out), nonfinite(out)


ROBOT_CACHE: dict[str, qprr.Robot] = {}


def ur5e() -> qprr.Robot:
    if "ur5e" not in ROBOT_CACHE:
        ROBOT_CACHE["ur5e"] = qprr.Robot.load("ur5e")
    return ROBOT_CACHE["ur5e"]


STEPPER_BAD: dict[str, tuple[str, Any]] = {
    "variant-None": (RAISE, lambda r: qprr.Stepper(r, None, 0.01)),
    "dt-negative": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), -0.01)),
    "dt-nan": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), float("nan"))),
    "dt-string": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), "fast")),
    "limits-wrong-n": (RAISE, lambda r: qprr.Stepper(
        r, qprr.Damped(), 0.01, limits=qprr.JointLimits(-np.ones(3), np.ones(3)))),
    "limits-dict": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01, limits={})),
    "solver-unknown": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01, solver="nope")),
    "cross_check-bogus": (INPUT, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01,
                                                        cross_check="bogus")),
    "tolerance-nan": (INPUT, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01,
                                                    tolerance=float("nan"))),
    "tolerance-negative": (INPUT, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01,
                                                         tolerance=-1.0)),
    "W-wrong-n": (RAISE, lambda r: qprr.Stepper(r, qprr.Weighted(W=np.eye(3)), 0.01)),
    "step-q-nan": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).step(
        np.full(r.n, np.nan), np.zeros(6))),
    "step-q-short": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).step(
        np.zeros(2), np.zeros(6))),
    "step-q-string": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).step(
        "home", np.zeros(6))),
    "step-xi-nan": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).step(
        r.home, np.full(6, np.nan))),
    "step-xi-ragged": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).step(
        r.home, [1.0, [2.0]])),
    "step-xi-complex": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).step(
        r.home, np.ones(6) * 1j)),
    "step-no-dt": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped()).step(r.home, np.zeros(6))),
    "step-lists": ("work", lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).step(
        r.home.tolist(), [0.01] * 6)),
    "run-twists-1d": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).run(
        r.home, np.zeros(6))),
    "run-twists-ragged": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).run(
        r.home, [[0.0] * 6, [0.0] * 5])),
    "run-twists-nan": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).run(
        r.home, np.full((3, 6), np.nan))),
    "run-twists-None": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).run(
        r.home, None)),
    "run-q0-inf": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).run(
        np.full(r.n, np.inf), np.zeros((3, 6)))),
    "run-lists": ("work", lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).run(
        r.home.tolist(), [[0.01] * 6] * 3)),
    "run-dt-zero": (RAISE, lambda r: qprr.Stepper(r, qprr.Damped(), 0.01).run(
        r.home, np.zeros((3, 6)), dt=0.0)),
}


@pytest.mark.parametrize("case", cases("test_p3_stepper_failures_typed", STEPPER_BAD))
def test_p3_stepper_failures_typed(case: str) -> None:
    mode, fn = STEPPER_BAD[case]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = assert_fast(fn, ur5e(), label=case)
    if isinstance(out, BaseException):
        assert isinstance(out, qprr.QprrError), f"untyped {type(out).__name__}: {out}"
        assert mode != "work", f"{case} must work, raised {out!r}"
        if mode == INPUT:
            assert isinstance(out, qprr.InputError), f"{case}: expected InputError, got {out!r}"
    else:
        assert mode not in (RAISE, INPUT), f"{case}: expected a QprrError, got {out!r}"


# --------------------------------------------------------------------------------------------
# property 4: no NaN/inf outputs


@fails_today
@budget(3)
@given(params(solvers=tuple(BACKENDS)),
       st.sampled_from([1e-150, 1e-8, 1e8, 1e150]), st.sampled_from([1e-150, 1e-6, 1e6, 1e150]))
@example(Params(m=6, n=7, vkind="d", rho=0.05, seed=2), 1.0, 1e300)
@example(Params(m=4, n=4, vkind="mp"), 1e200, 1.0)
def test_p4_no_nonfinite_outputs(p: Params, j_scale: float, xi_scale: float) -> None:
    prob = build(replace(p, limits="none"))
    prob = replace(prob, J=prob.J * j_scale, xi=prob.xi * xi_scale)
    out = run_solve(prob)
    note(f"params = {p!r}, J×{j_scale}, ξ×{xi_scale}")
    if isinstance(out, BaseException):
        assert isinstance(out, qprr.QprrError), f"untyped {type(out).__name__}: {out}"
    else:
        assert not nonfinite(out), f"non-finite {nonfinite(out)}: {out!r}"


# --------------------------------------------------------------------------------------------
# property 5: bounded time (the ProxQP hang: 6×6 damped, ρ ≈ 0.01)


SLOW_PROXQP = Params(m=6, n=6, rank="numdef", vkind="d", rho=0.003862476497838585,
                     wcond=5518.155947479853, wx="diag", xi_scale=7.1057788592156506,
                     seed=2149146438, solver="proxqp")  # 2.6–3.2 s, then PROXQP_MAX_ITER_REACHED


@fails_today
@budget(3)
@given(rho=log_uniform(1e-3, 1e-1), seed=st.integers(0, 2**32 - 1),
       limits=st.sampled_from(["none", "inactive", "active"]),
       rank=st.sampled_from(["full", "numdef", "exact"]), wx=st.sampled_from(["none", "diag"]),
       wcond=log_uniform(1.0, 1e4), xi_scale=log_uniform(1e-6, 10.0),
       solver=st.sampled_from(["proxqp", "proxqp", *BACKENDS]))
@example(rho=SLOW_PROXQP.rho, seed=SLOW_PROXQP.seed, limits="none", rank="numdef", wx="diag",
         wcond=SLOW_PROXQP.wcond, xi_scale=SLOW_PROXQP.xi_scale, solver="proxqp")
def test_p5_bounded_time(rho: float, seed: int, limits: str, rank: str, wx: str, wcond: float,
                         xi_scale: float, solver: str) -> None:
    """6×6 damped problems, ρ ∈ [1e-3, 1e-1] (the ProxQP hang): no solve over 2 s."""
    prob = build(Params(m=6, n=6, rank=rank, vkind="d", rho=rho, wx=wx, wcond=wcond,
                        limits=limits, xi_scale=xi_scale, seed=seed, solver=solver))
    out = run_solve(prob)  # asserts < 2 s (re-timed once)
    assert isinstance(out, qprr.Solution | qprr.QprrError), repr(out)


@fails_today
def test_p5_bounded_time_infeasible_equality_proxqp() -> None:
    """Found by the fuzz: ProxQP on a tight (infeasible) box, Moore–Penrose, 11–16 s."""
    prob = build(Params(m=5, n=7, rank="numdef", vkind="mp", rcond=1e-10, wkind="full",
                        wcond=502.5862933251574, limits="tight",
                        xi_scale=0.00010783450710186065, seed=501047159, solver="proxqp"))
    out = run_solve(prob)
    assert isinstance(out, qprr.Solution | qprr.QprrError), repr(out)


# --------------------------------------------------------------------------------------------
# property 6: well-posed problems are solved by every backend


def own_condition(prob: Problem) -> float:
    """cond of the QP computed here: of P = JᵀW_xJ + ρ²W for the damped variants and for a
    square/tall J (P = JᵀJ), cond(J)·cond(W) for the equality form (fat J)."""
    J, p = prob.J, prob.params
    m, n = J.shape
    if p.vkind in ("mp", "w") and m < n:
        s = np.linalg.svd(J, compute_uv=False)
        cw = 1.0 if prob.W is None else float(np.linalg.cond(prob.W))
        return math.inf if s[-1] == 0 else float(s[0] / s[-1]) * cw
    if p.vkind in ("mp", "w"):
        P = J.T @ J
    else:
        Wx = np.eye(m) if prob.Wx is None else prob.Wx
        W = np.eye(n) if prob.W is None else prob.W
        P = J.T @ Wx @ J + p.rho**2 * W
    e = np.linalg.eigvalsh(P)
    return math.inf if e[0] <= 0 else float(e[-1] / e[0])


def well_posed(prob: Problem) -> bool:
    """condition_bound(J) < 1e6 (the issue's criterion) and, since Damped.condition_bound is 1
    for ρ = 0 whatever J, the condition computed here < 1e6 too; feasible with a margin."""
    if prob.variant.condition_bound(prob.J) >= 1e6 or own_condition(prob) >= 1e6:
        return False
    if prob.params.vkind in ("mp", "w"):
        try:
            prob.variant.validate(prob.J)
        except qprr.QprrError:
            return False  # rank below rcond: the variant's own refusal, not the backend's
        if prob.lb is not None and prob.J.shape[0] < prob.J.shape[1]:
            return feasible(prob.J, prob.xi, prob.lb, prob.ub, margin=1e-6)
    return True


FALLBACKS: list[Any] = []


@fails_today
@budget(2)
@given(params(solvers=(None,)))
def test_p6_well_posed_problems_are_solved(p: Params) -> None:
    prob = build(p)
    if not well_posed(prob):
        return
    refused = {}
    for name in BACKENDS:
        out = run_solve(replace(prob, params=replace(p, solver=name)))
        if isinstance(out, BaseException):
            refused[name] = f"{type(out).__name__}: {out}"
        else:
            FALLBACKS.append(getattr(out, "fallback", None))
    note(f"params = {p!r}, condition bound {prob.variant.condition_bound(prob.J):.3g}")
    assert not refused, refused


# --------------------------------------------------------------------------------------------
# property 7: injected backend faults


MODES = ("raise", "none", "x_none", "nan", "inf", "shape", "beyond", "off")


class FaultyBackend(Backend):
    """A real backend (default daqp through qpsolvers) that misbehaves on scheduled calls.

    ``schedule`` maps call indices (0-based, counting calls to solve/solve_trusted) to a mode;
    ``persistent`` makes the fault repeat on every call from the first scheduled one on.
    """

    def __init__(self, schedule: dict[int, str], inner: Backend | None = None,
                 persistent: bool = False) -> None:
        self.inner = qprr.get_backend("daqp") if inner is None else inner
        self.name = self.inner.name
        self.settings = dict(getattr(self.inner, "settings", {}))
        self.schedule = dict(schedule)
        self.persistent = persistent
        self.calls = 0
        self.faults = 0

    @property
    def tolerance(self) -> float:
        return self.inner.tolerance

    def _mode(self) -> str | None:
        k = self.calls
        self.calls += 1
        if self.persistent and self.schedule and k >= min(self.schedule):
            return self.schedule[min(self.schedule)]
        return self.schedule.get(k)

    def solve(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        return self._do(self.inner.solve, P, q, A, b, lb, ub, initvals)

    def solve_trusted(self, P, q, A, b, lb, ub, initvals=None):  # type: ignore[override]
        return self._do(self.inner.solve_trusted, P, q, A, b, lb, ub, initvals)

    def _do(self, fn, P, q, A, b, lb, ub, initvals):
        mode = self._mode()
        if mode is None:
            return fn(P, q, A, b, lb, ub, initvals)
        self.faults += 1
        if mode == "raise":
            raise RuntimeError("injected backend crash")
        if mode == "none":
            return None
        res = fn(P, q, A, b, lb, ub, initvals)
        x = np.array(res.x, dtype=float)
        if mode == "x_none":
            x = None
        elif mode == "nan":
            x[0] = np.nan
        elif mode == "inf":
            x[-1] = np.inf
        elif mode == "shape":
            x = np.append(x, 0.0)
        elif mode == "beyond":
            i = 0
            if ub is not None and np.isfinite(ub).any():
                i = int(np.flatnonzero(np.isfinite(ub))[0])
                x[i] = ub[i] + 0.5 * (1.0 + abs(ub[i]))
            else:
                x[i] += 0.5 * (1.0 + abs(x[i]))
        elif mode == "off":
            x[0] += 1e-3 * max(1.0, float(np.max(np.abs(x))))
        return BackendResult(x=x, status=res.status, solve_time=res.solve_time,
                             extras=dict(res.extras))

    def reset(self) -> None:
        self.inner.reset()


@fails_today
@budget(3)
@given(params(solvers=(None,), vkinds=("mp", "d", "dw"), ranks=("full",),
              limits=("none", "inactive", "active")),
       st.sampled_from(MODES), st.booleans())
def test_p7_faulty_backend_solve(p: Params, mode: str, persistent: bool) -> None:
    p = replace(p, rho=max(p.rho, 1e-3), rcond=1e-6)  # strictly convex: the answer is unique
    prob = build(p)
    fb = FaultyBackend({0: mode}, persistent=persistent)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = assert_fast(qprr.solve, prob.J, prob.xi, prob.variant, solver=fb,
                          **{k: v for k, v in prob.kwargs().items() if k != "solver"},
                          label=f"{mode} {p!r}")
    note(f"params = {p!r}, mode = {mode}, persistent = {persistent}, calls = {fb.calls}")
    check(prob, out)


def _twists(K: int, seed: int) -> np.ndarray:
    return 0.05 * np.random.default_rng(seed).normal(size=(K, 6))


@fails_today
@budget(2)
@given(mode=st.sampled_from(MODES), k=st.integers(0, 5), seed=st.integers(0, 1000),
       limited=st.booleans())
def test_p7_faulty_backend_stepper_run(mode: str, k: int, seed: int, limited: bool) -> None:
    robot = ur5e()
    K = 6
    xi = _twists(K, seed)
    limits = qprr.JointLimits.from_robot(robot) if limited else None
    variant = qprr.Damped(rho=0.05)
    q0 = robot.home + 0.1
    clean = qprr.Stepper(robot, variant, 0.01, limits=limits, solver=qprr.get_backend("daqp"))
    q_ref, _ = clean.run(q0, xi)
    stepper = qprr.Stepper(robot, variant, 0.01, limits=limits,
                           solver=FaultyBackend({k: mode}))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = assert_fast(stepper.run, q0, xi, label=f"run {mode}@{k}")
    if isinstance(out, BaseException):
        assert isinstance(out, qprr.QprrError), f"untyped {type(out).__name__}: {out}"
        assert out.step == k, f"err.step = {out.step}, fault at {k}"
        q_part, sols_part = out.partial
        assert q_part.shape == (k + 1, robot.n) and len(sols_part) == k
        np.testing.assert_allclose(q_part, q_ref[:k + 1], rtol=0, atol=1e-9)
    else:
        q, _ = out
        np.testing.assert_allclose(q, q_ref, rtol=0, atol=1e-9)


@fails_today
@budget(1)
@given(mode=st.sampled_from(MODES), k=st.integers(0, 7))
def test_p7_faulty_backend_resolved_rate(mode: str, k: int) -> None:
    robot = ur5e()
    q0 = robot.home + 0.1
    g0 = robot.fk(q0)
    g1 = g0.copy()
    g1[:3, 3] += [0.02, -0.01, 0.015]
    path = qprr.StraightLine(g0, g1, 0.08)
    variant = qprr.Damped(rho=0.05)
    ref = qprr.resolved_rate(robot, path, q0, variant, dt=0.01, solver=qprr.get_backend("daqp"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = assert_fast(qprr.resolved_rate, robot, path, q0, variant, dt=0.01,
                          solver=FaultyBackend({k: mode}), label=f"resolved_rate {mode}@{k}")
    if isinstance(out, BaseException):
        assert isinstance(out, qprr.QprrError), f"untyped {type(out).__name__}: {out}"
        assert out.step == k, f"err.step = {out.step}, fault at {k}"
        assert isinstance(out.partial, qprr.JointTrajectory)
        assert len(out.partial.t) == k + 1
        np.testing.assert_allclose(out.partial.q, ref.q[:k + 1], rtol=0, atol=1e-9)
    else:
        np.testing.assert_allclose(out.q, ref.q, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------------------------
# property 8: frozen copies


@fails_today
def test_p8_weighted_keeps_its_own_W() -> None:
    W = np.diag([1.0, 2.0, 3.0, 4.0])
    v = qprr.Weighted(W=W)
    before = qprr.solve(J34, XI3, v).qdot
    W[...] = np.diag([9.0, 1.0, 5.0, 0.5])
    after, _ = timed(qprr.solve, J34, XI3, v)
    assert not isinstance(after, BaseException), repr(after)
    np.testing.assert_allclose(after.qdot, before, rtol=1e-12, atol=1e-15)


@fails_today
def test_p8_damped_weighted_keeps_its_own_W_and_Wx() -> None:
    W = np.diag([1.0, 2.0, 3.0, 4.0])
    Wx = np.diag([1.0, 5.0, 2.0])
    v = qprr.DampedWeighted(W=W, rho=0.3, Wx=Wx)
    before = qprr.solve(J34, XI3, v).qdot
    W[...] = np.diag([9.0, 1.0, 5.0, 0.5])
    Wx[...] = np.eye(3) * 7.0
    after, _ = timed(qprr.solve, J34, XI3, v)
    assert not isinstance(after, BaseException), repr(after)
    np.testing.assert_allclose(after.qdot, before, rtol=1e-12, atol=1e-15)


@fails_today
@pytest.mark.parametrize("solve_first", [False, True])
def test_p8_joint_limits_keep_their_own_arrays(solve_first: bool) -> None:
    q_min, q_max, qd = -np.ones(4), np.ones(4), np.full(4, 0.05)
    lim = qprr.JointLimits(q_min, q_max, qd)
    fresh = qprr.JointLimits(q_min.copy(), q_max.copy(), qd.copy())
    q = np.zeros(4)
    if solve_first:
        qprr.solve(J34, XI3, qprr.Damped(), limits=lim, q=q, dt=0.01)
    q_min[...] = -1e-4
    q_max[...] = 1e-4
    qd[...] = 1e-3
    out, _ = timed(qprr.solve, J34, XI3, qprr.Damped(), limits=lim, q=q, dt=0.01)
    ref = qprr.solve(J34, XI3, qprr.Damped(), limits=fresh, q=q, dt=0.01)
    assert not isinstance(out, BaseException), repr(out)
    np.testing.assert_allclose(out.qdot, ref.qdot, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(lim.q_min, -np.ones(4))


def test_the_reference_is_not_fooled_by_a_box_at_round_off_scale():
    """fuzz_report seed 3 found a DampedWeighted problem (ρ = 1.4e-4, cond(P) ≈ 7e8) whose
    joint 8 has the box ±2.8e-10 rad/s: the reference put that joint at its upper bound (its
    start counts joints within 1e-9 of a bound as at it) and passed its multiplier test within
    slack, while qprr's answer, at the lower bound, is the exact KKT point with the lower
    40-digit objective. qprr's answer is judged right; an answer moved off its optimum is
    still wrong."""
    p = Params(m=4, n=8, rank="exact", vkind="dw", rcond=0.0, rho=0.0001374049297467447,
               wkind="diag", wcond=21.756961803895532, wx="full", limits="active",
               xi_scale=2.9968890461576815e-06, j_scale=1.0, seed=2011760812, solver=None)
    prob = build(p)
    sol = run_solve(prob)
    ref = reference(prob)
    assert not within(sol.qdot, ref.x, floor=rate_floor(prob.J, prob.xi))[0]  # they differ
    assert classify(prob, sol, ref) == {}
    off = sol.qdot.copy()
    off[7] = 0.0  # inside its box, off the optimum
    assert wrong_answer(prob, replace(sol, qdot=off), ref)
