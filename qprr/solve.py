"""One resolved-rate solve: pose θ̇ = J^† ξ as a QP, solve it, cross-check it.

:func:`solve` knows nothing of robots or paths: it takes a Jacobian J (body or spatial — ξ must
be in the same frame) and a twist ξ, a :mod:`variant <qprr.variants>`, optional
:class:`~qprr.limits.JointLimits`, and a backend. The answer is compared with the variant's
closed form on every call.
"""

from __future__ import annotations

import math
import sys
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from qprr.backends import Backend, BackendResult, get_backend
from qprr.errors import (
    CrossCheckError,
    CrossCheckWarning,
    InfeasibleError,
    InputError,
    SolverError,
)
from qprr.lie import check_positive, check_vector
from qprr.limits import JointLimits
from qprr.variants import Variant

CROSS_CHECK_POLICIES = ("raise", "warn", "off")


@dataclass(frozen=True)
class Solution:
    """A checked QP solution θ̇ = J^† ξ.

    Attributes:
        qdot: Joint rates from the QP (n,).
        closed_form: The closed form it was compared with: the variant's J^† ξ when no bound is
            active, else the closed form of the same objective on the free joints with the
            active joints at their bounds. None when the cross-check is off.
        deviation: max |qdot − closed_form| (max |J(qdot − closed_form)| when the minimizer is
            not unique, e.g. ρ = 0 on a fat J); nan when the cross-check is off.
        tolerance: The tolerance the deviation was checked against (absolute).
        active: Boolean mask (n,) of the joints at a bound.
        residual: ‖Jθ̇ − ξ‖.
        solver: Name of the backend.
        solve_time: Seconds spent in the backend.
        lb, ub: The bounds on θ̇ (None without limits).
    """

    qdot: np.ndarray
    closed_form: np.ndarray | None
    deviation: float
    tolerance: float
    active: np.ndarray
    residual: float
    solver: str
    solve_time: float
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None

    @property
    def n_active(self) -> int:
        """Number of joints at a bound."""
        return int(np.count_nonzero(self.active))


def check_jacobian(J: np.ndarray, name: str = "J") -> np.ndarray:
    """Return J as a finite float64 2-D array (m×n, m ≥ 1, n ≥ 1), or raise InputError."""
    a = np.array(J, dtype=np.float64)  # a copy: backends may need writable buffers
    if a.ndim != 2 or a.shape[0] == 0 or a.shape[1] == 0:
        raise InputError(name, f"expected a 2-D Jacobian of shape (m, n), got {a.shape}.")
    if not np.isfinite(a).all():
        raise InputError(name, "contains NaN or inf.")
    return a


def solve(
    J: np.ndarray,
    xi: np.ndarray,
    variant: Variant,
    *,
    limits: JointLimits | None = None,
    q: np.ndarray | None = None,
    dt: float | None = None,
    solver: str | Backend | None = None,
    cross_check: str = "raise",
    tolerance: float | None = None,
) -> Solution:
    """Joint rates θ̇ = J^† ξ of a variant, solved as its QP and checked against its closed form.

    Args:
        J: Jacobian (m×n), body (g⁻¹ġ = Jθ̇) or spatial (ġg⁻¹ = Jθ̇), rows (v, ω).
        xi: Twist (m,) in the same frame as J, ordered (v, ω).
        variant: A :class:`~qprr.variants.Variant` (MoorePenrose, Damped, Weighted, ...).
        limits: Optional joint limits, added to the QP as box constraints.
        q: Configuration (n,) — needed when ``limits`` has position limits.
        dt: Step (s) — needed when ``limits`` has position limits.
        solver: A name in ``qpsolvers.available_solvers``, a :class:`~qprr.backends.Backend`,
            or None for the default (daqp).
        cross_check: ``"raise"`` (default), ``"warn"`` or ``"off"``.
        tolerance: Cross-check tolerance on max |θ̇ − θ̇_closed|, relative to max(1, ‖θ̇‖∞);
            default 1e-8 for exact backends (daqp, quadprog), 1e-6 for the others, raised to
            10·ε·cond(P) (from :meth:`Variant.condition_bound`) when the QP is so ill-conditioned
            that no solver can do better; the floor is evaluated only when the base check fails.

    Returns:
        The checked :class:`Solution`.

    Raises:
        InputError: Malformed J, ξ, q, dt or weights.
        SingularJacobianError: J lost rank for MoorePenrose or Weighted.
        InfeasibleError: q outside its limits, or no θ̇ meets Jθ̇ = ξ within the bounds.
        SolverError: The backend is missing or failed.
        CrossCheckError: The QP answer disagrees with the closed form.
    """
    J = check_jacobian(J)
    m, n = J.shape
    xi = np.array(xi, dtype=np.float64)
    if xi.shape != (m,):
        raise InputError("xi", f"expected shape ({m},) to match J of shape {J.shape}, "
                               f"got {xi.shape}.")
    if not np.isfinite(xi).all():
        raise InputError("xi", "contains NaN or inf.")
    if cross_check not in CROSS_CHECK_POLICIES:
        raise InputError("cross_check",
                         f"expected one of {CROSS_CHECK_POLICIES}, got {cross_check!r}.")
    if not isinstance(variant, Variant):
        raise InputError("variant",
                         f"expected a qprr variant (e.g. qprr.Damped()), got {variant!r}.")
    if dt is not None:
        dt = check_positive(dt, "dt", "s")
    if q is not None and limits is None:  # with limits, JointLimits.bounds checks q
        q = check_vector(q, n, "q")
    variant.validate(J)
    backend = get_backend(solver)

    lb = ub = None
    if limits is not None:
        if limits.n != n:
            raise InputError("limits", f"has {limits.n} joints but J has {n} columns.")
        lb, ub = limits.bounds(q, dt)
    return checked_solve(J, xi, variant, backend, lb, ub, limits=limits,
                         cross_check=cross_check, tolerance=tolerance)


def checked_solve(
    J: np.ndarray,
    xi: np.ndarray,
    variant: Variant,
    backend: Backend,
    lb: np.ndarray | None,
    ub: np.ndarray | None,
    *,
    limits: JointLimits | None = None,
    cross_check: str = "raise",
    tolerance: float | None = None,
) -> Solution:
    """The QP of ``variant`` with the box lb ≤ θ̇ ≤ ub, solved and cross-checked, on inputs that
    are already valid: :func:`solve_qp` then :func:`check_solution`, what :func:`solve` runs
    after its checks (:class:`qprr.stepper.Stepper` calls the two halves itself, writing the QP
    in place in between).

    J (body or spatial, m×n) and ξ must be finite float64 arrays of matching shapes, the variant
    validated for J, lb ≤ ub (or both None), and ``cross_check`` one of
    :data:`CROSS_CHECK_POLICIES`; :func:`solve` checks all of that. ``limits`` (which gave the
    bounds) names the joints in an :class:`~qprr.errors.InfeasibleError` and says whether the
    box is passed to the backend at all (not when every bound is infinite).
    """
    result = solve_qp(J, xi, variant, backend, lb, ub, limits)
    return check_solution(J, xi, variant, backend, result, lb, ub, cross_check=cross_check,
                          tolerance=tolerance)


def check_solution(
    J: np.ndarray,
    xi: np.ndarray,
    variant: Variant,
    backend: Backend,
    result: BackendResult,
    lb: np.ndarray | None,
    ub: np.ndarray | None,
    *,
    cross_check: str = "raise",
    tolerance: float | None = None,
) -> Solution:
    """The cross-check of a solved QP (``result`` of :func:`solve_qp`) against the closed
    form, and its :class:`Solution` (the second half of :func:`checked_solve`)."""
    x = result.x
    closed = None
    deviation = float("nan")
    tol = backend.tolerance if tolerance is None else float(tolerance)
    if cross_check != "off":
        closed, deviation, problem, active = _cross_check(variant, J, xi, x, lb, ub, tol)
        tol_abs = tol * max(1.0, _max_abs(closed))
        if deviation > tol_abs and tolerance is None:
            tol_abs = _conditioning_floor(variant, J, closed, tol)
        if deviation > tol_abs or problem:
            report_cross_check(CrossCheckError(deviation, tol_abs, backend.name, problem),
                               cross_check)
    else:
        tol_abs = float("nan")
        active = _active_mask(x, lb, ub, tol)
    r = J.dot(x) - xi
    return Solution(
        qdot=x,
        closed_form=closed,
        deviation=deviation,
        tolerance=tol_abs,
        active=active,
        residual=math.sqrt(r.dot(r)),
        solver=backend.name,
        solve_time=result.solve_time,
        lb=lb,
        ub=ub,
    )


def solve_qp(J: np.ndarray, xi: np.ndarray, variant: Variant, backend: Backend,
             lb: np.ndarray | None, ub: np.ndarray | None,
             limits: JointLimits | None = None) -> BackendResult:
    """The variant's QP with the box, through the backend, unchecked (inputs as in
    :func:`checked_solve`); a solver failure on an infeasible equality-constrained problem
    becomes :class:`~qprr.errors.InfeasibleError`."""
    qp = variant.qp(J, xi)
    box = lb is not None and (limits is None or limits.bounded)
    try:
        return backend.solve_trusted(qp.P, qp.q, qp.A, qp.b, lb if box else None,
                                     ub if box else None)
    except SolverError:
        if qp.A is not None and lb is not None and not _feasible(J, xi, lb, ub):
            raise _infeasible(J, xi, lb, ub, limits) from None
        raise


def report_cross_check(err: CrossCheckError, cross_check: str) -> None:
    """Raise ``err`` (policy ``"raise"``) or warn with its message (``"warn"``), the warning
    pointing at the first caller outside qprr (whichever entry point it came through)."""
    if cross_check == "raise":
        raise err
    level, frame = 1, sys._getframe()
    while frame is not None and frame.f_globals.get("__name__", "").partition(".")[0] == "qprr":
        frame, level = frame.f_back, level + 1
    warnings.warn(str(err), CrossCheckWarning, stacklevel=level)


def _conditioning_floor(variant: Variant, J: np.ndarray, closed: np.ndarray,
                        tol: float) -> float:
    """The cross-check tolerance raised to 10·ε·cond(P): any backward-stable solver may be off
    by ~cond(P)·ε relative, so never ask for less (evaluated only when the base check fails,
    off the common path)."""
    scale = max(1.0, _max_abs(closed))
    return scale * max(tol, 10.0 * np.finfo(float).eps * variant.condition_bound(J))


def cross_check_batch(
    variant: Variant,
    J: np.ndarray,
    xi: np.ndarray,
    x: np.ndarray,
    lb: np.ndarray | None,
    ub: np.ndarray | None,
    tol: float,
    floor: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str], np.ndarray]:
    """The cross-check of :func:`checked_solve` over a stack of K solved QPs.

    Args:
        variant: The variant all K were solved with.
        J: Jacobians (K×m×n), body or spatial.
        xi: Twists (K×m) in the same frame.
        x: QP answers (K×n).
        lb: Lower bounds of the boxes (K×n), or None.
        ub: Upper bounds (K×n), or None.
        tol: Relative tolerance (the backend's, or the one the caller chose).
        floor: Raise a failing row's tolerance to 10·ε·cond(P) (as :func:`checked_solve`
            does when no tolerance was given).

    Returns:
        ``(closed_form, deviation, tolerance, problems, active)`` with one row (or entry) per
        QP, each what :func:`checked_solve` computes for it: the rows without an active bound
        are compared with one batched closed form (:meth:`Variant.closed_form_batch`), the
        others, and any row whose deviation exceeds its tolerance, by the one-problem check.
    """
    K, n = x.shape
    closed = np.empty((K, n))
    deviation = np.empty(K)
    active = np.zeros((K, n), dtype=bool)
    problems = [""] * K
    scale = tol * np.maximum(1.0, np.abs(x).max(axis=1))
    if lb is None or ub is None:
        free = np.ones(K, dtype=bool)
    else:
        free = np.minimum((x - lb).min(axis=1), (ub - x).min(axis=1)) > scale
    rows = np.flatnonzero(free)
    if rows.size:
        ref = variant.closed_form_batch(J[rows], xi[rows])
        diff = x[rows] - ref
        for i, k in enumerate(rows):
            if not variant.strictly_convex(J[k]):
                diff[i] = J[k] @ diff[i]  # the minimizer is unique only in task space
        closed[rows] = ref
        deviation[rows] = np.abs(diff).max(axis=1)
        free[rows] = deviation[rows] <= scale[rows]  # beyond that, the one-problem check
    if lb is not None and ub is not None and not variant.equality_constrained \
            and getattr(variant, "W", None) is None:
        # Rows with active bounds, grouped by active set: the first round of _cross_check's
        # certification (free-joint closed form, bounds, multiplier signs), batched. A row that
        # does not pass it at once goes to the one-problem check below, which iterates.
        free |= _certify_active_rows(variant, J, xi, x, lb, ub, tol, scale, ~free, closed,
                                     deviation, active)
    for k in np.flatnonzero(~free):
        closed[k], deviation[k], problems[k], active[k] = _cross_check(
            variant, J[k], xi[k], x[k], None if lb is None else lb[k],
            None if ub is None else ub[k], tol)
    tolerance = tol * np.maximum(1.0, np.abs(closed).max(axis=1))
    if floor:
        for k in np.flatnonzero(deviation > tolerance):
            tolerance[k] = _conditioning_floor(variant, J[k], closed[k], tol)
    return closed, deviation, tolerance, problems, active


def _certify_active_rows(
    variant: Variant,
    J: np.ndarray,
    xi: np.ndarray,
    x: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    tol: float,
    scale: np.ndarray,
    rows: np.ndarray,
    closed: np.ndarray,
    deviation: np.ndarray,
    active: np.ndarray,
) -> np.ndarray:
    """For the rows (mask) of a stack, the active set the QP put each at, certified in one
    round as in :func:`_cross_check` (for a variant with W = I and no equality rows): the
    free-joint closed form with the active joints at their bounds must keep the free joints
    within theirs, and the gradient must point out of every active bound. Fills closed,
    deviation and active of the rows that pass, and returns their mask."""
    ok = np.zeros(len(x), dtype=bool)
    idx = np.flatnonzero(rows)
    if not idx.size:
        return ok
    s = scale[idx, None]
    at_upper = x[idx] >= ub[idx] - s
    at_lower = (x[idx] <= lb[idx] + s) & ~at_upper
    act = at_upper | at_lower
    patterns, group = np.unique(act, axis=0, return_inverse=True)
    ref = np.empty((len(idx), x.shape[1]))
    for p, pattern in enumerate(patterns):
        members = np.flatnonzero(group.reshape(-1) == p)
        k = idx[members]
        fixed = np.where(at_upper[members], ub[k], lb[k])[:, pattern]  # x_B at its bounds
        xi_free = xi[k] - np.einsum("kij,kj->ki", J[k][:, :, pattern], fixed)
        ref[members[:, None], ~pattern] = variant.closed_form_batch(J[k][:, :, ~pattern],
                                                                    xi_free)
        ref[members[:, None], pattern] = fixed
    slack = 1e-3 * s
    out_of_bounds = ((ref > ub[idx] + slack) | (ref < lb[idx] - slack)) & ~act
    g = variant.gradient_batch(J[idx], xi[idx], ref)
    g_slack = tol * np.maximum(1.0, np.abs(g).max(axis=1, keepdims=True))
    wrong = (at_lower & (g < -g_slack)) | (at_upper & (g > g_slack))
    passed = ~(out_of_bounds | wrong).any(axis=1)
    for i in np.flatnonzero(passed):
        if not variant.strictly_convex(J[idx[i]]):
            passed[i] = False  # the task-space deviation: leave it to the one-problem check
    k = idx[passed]
    closed[k] = ref[passed]
    deviation[k] = np.abs(x[k] - ref[passed]).max(axis=1)
    active[k] = act[passed]
    ok[k] = True
    return ok


def _max_abs(v: np.ndarray) -> float:
    """‖v‖∞ of a short finite vector (cheaper than np.abs(v).max() at n ≤ 10)."""
    return float(max(map(abs, v.tolist()))) if v.size else 0.0


def _active_mask(x: np.ndarray, lb: np.ndarray | None, ub: np.ndarray | None,
                 tol: float) -> np.ndarray:
    """Joints within tol·max(1, ‖x‖∞) of a bound."""
    if lb is None or ub is None:
        return np.zeros(x.size, dtype=bool)
    scale = tol * max(1.0, _max_abs(x))
    return (x <= lb + scale) | (x >= ub - scale)


def _cross_check(
    variant: Variant,
    J: np.ndarray,
    xi: np.ndarray,
    x: np.ndarray,
    lb: np.ndarray | None,
    ub: np.ndarray | None,
    tol: float,
) -> tuple[np.ndarray, float, str, np.ndarray]:
    """Reference closed form, deviation, KKT problem (or ""), and the certified active set.

    Without active bounds the reference is the variant's closed form. With bounds, the joints
    the QP put at a bound are fixed there and the closed form of the same objective is taken on
    the free joints; the active set is then certified by KKT: a free joint beyond its bound
    joins the active set, a fixed joint whose multiplier has the wrong sign leaves it (a few
    rounds of a primal–dual active-set method, started from the QP's own active set, so that an
    iterative solver stopping 1e-8 short of a bound is still judged against the right formula).
    """
    n = x.size
    if lb is None or ub is None:
        ref = variant.closed_form(J, xi)
        return ref, _deviation(variant, J, x, ref), "", np.zeros(n, dtype=bool)
    scale = tol * max(1.0, _max_abs(x))
    if (x - lb).min() > scale and (ub - x).min() > scale:  # an infinite bound is never close
        # The common case: no bound active. Compare with the closed form, which must then
        # satisfy the bounds itself (else the QP missed an active bound). Within `scale` of x,
        # which lies farther than `scale` inside every bound, it does: test only beyond that.
        ref = variant.closed_form(J, xi)
        deviation = _deviation(variant, J, x, ref)
        problem = ""
        slack = 1e-3 * scale
        if deviation > scale and ((ref > ub + slack).any() or (ref < lb - slack).any()):
            problem = "the QP reports no active bound but the closed form violates one"
        return ref, deviation, problem, np.zeros(n, dtype=bool)
    at_upper = x >= ub - scale
    at_lower = (x <= lb + scale) & ~at_upper
    slack = scale * 1e-3
    problem = ""
    for _ in range(2 * n + 1):
        active = at_lower | at_upper
        free = ~active
        some_active = bool(active.any())
        if some_active:
            try:
                ref = variant.closed_form_restricted(J, xi, free,
                                                     np.where(at_upper, ub, lb)[active])
            except np.linalg.LinAlgError:
                return x, float("inf"), "the free-joint closed form is singular", active
        else:
            ref = variant.closed_form(J, xi)
        over = (ref > ub + slack) & free
        under = (ref < lb - slack) & free
        if some_active:
            wrong_lo, wrong_hi = _wrong_multipliers(variant, J, xi, ref, active, at_lower,
                                                    at_upper, tol)
            bad = over | under | wrong_lo | wrong_hi
        else:
            wrong_lo = wrong_hi = active  # no bound to leave
            bad = over | under
        if not bad.any():
            problem = ""
            break
        problem = f"the QP's active set is not optimal (joints {np.flatnonzero(bad).tolist()})"
        at_upper = (at_upper & ~wrong_hi) | over
        at_lower = (at_lower & ~wrong_lo) | under
    return ref, _deviation(variant, J, x, ref), problem, at_lower | at_upper


def _deviation(variant: Variant, J: np.ndarray, x: np.ndarray, ref: np.ndarray) -> float:
    diff = x - ref
    if not variant.strictly_convex(J):
        diff = J @ diff  # the minimizer is unique only in task space
    return _max_abs(diff)


def _wrong_multipliers(
    variant: Variant,
    J: np.ndarray,
    xi: np.ndarray,
    ref: np.ndarray,
    active: np.ndarray,
    at_lower: np.ndarray,
    at_upper: np.ndarray,
    tol: float,
) -> tuple[np.ndarray, np.ndarray]:
    """KKT sign check: ∇f − Aᵀλ = μ ≥ 0 at lower bounds and ≤ 0 at upper bounds (some joint
    active)."""
    free = ~active
    g = variant.gradient(J, xi, ref)
    if variant.equality_constrained and J.shape[0] < J.shape[1]:
        lam = (np.linalg.lstsq(J[:, free].T, g[free], rcond=None)[0] if free.any()
               else np.linalg.lstsq(J.T, g, rcond=None)[0])
        g = g - J.T @ lam
    slack = tol * max(1.0, _max_abs(g))
    return at_lower & (g < -slack), at_upper & (g > slack)


def _feasible(J: np.ndarray, xi: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> bool:
    """Is {θ̇ : Jθ̇ = ξ, lb ≤ θ̇ ≤ ub} non-empty? (an LP feasibility problem)."""
    bounds = [(None if not np.isfinite(a) else a, None if not np.isfinite(b) else b)
              for a, b in zip(lb, ub, strict=True)]
    res = linprog(np.zeros(J.shape[1]), A_eq=J, b_eq=xi, bounds=bounds, method="highs")
    return bool(res.status == 0)


def _infeasible(
    J: np.ndarray, xi: np.ndarray, lb: np.ndarray, ub: np.ndarray, limits: JointLimits | None
) -> InfeasibleError:
    n = J.shape[1]
    names = [limits.joint_name(i) if limits is not None else f"joint {i}" for i in range(n)]
    tight = [i for i in range(n) if lb[i] >= -1e-12 or ub[i] <= 1e-12]
    focus = tight or list(range(n))
    detail = ", ".join(f"{names[i]} ∈ [{lb[i]:.4g}, {ub[i]:.4g}]" for i in focus)
    return InfeasibleError(
        f"no joint rates satisfy Jθ̇ = ξ within the limits ({detail} rad/s). The task is "
        "infeasible for an equality-constrained variant here; use a damped variant "
        "(qprr.Damped(rho=...)), which trades task error for feasibility.",
        [names[i] for i in focus],
        np.stack([lb[focus], ub[focus]], axis=1),
    )
