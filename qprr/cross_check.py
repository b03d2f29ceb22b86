"""The cross-check: every QP answer against the closed form of the same objective, K at a time.

For each of K solved QPs (K = 1 for one :func:`qprr.solve`) the reference is the variant's
closed form J^† ξ when no bound is active; with bounds, the joints the QP put at a bound are
fixed there and the reference is the closed form of the same objective on the free joints
(:meth:`~qprr.variants.Variant.closed_form_restricted`). That active set is certified by KKT —
a free joint beyond its bound joins it, a fixed joint whose multiplier has the wrong sign
leaves it — in a few rounds of a primal–dual active-set method started from the QP's own set,
so that an iterative solver stopping just short of a bound is judged against the right formula.
Rows that share an active set share one batched closed form per round
(:meth:`~qprr.variants.Variant.closed_form_restricted_batch`), and the condition bounds,
strictness and KKT signs of a block are computed for all its rows at once.

The tolerance is relative, tol·‖θ̇_closed‖∞ + :data:`ATOL` times the problem's rate scale
(‖ξ‖∞/‖J‖max, or the box's largest bound or the answer's size when smaller). When the answers
differ by more, it is raised to what round-off allows, 10·ε·cond(P) relative — but never beyond
:data:`MAX_RELATIVE` (1e-7): a problem so ill-conditioned that no backend could be verified to
that is reported as one the check cannot decide, not accepted.

A problem with a preferred rate z is checked as the problem in u = θ̇ − z it is solved as
(:func:`qprr.secondary.shifted`), with ``offset=z``: the tolerances are then relative to the size
of θ̇ = u + z, since ξ − Jz carries the round-off of Jz.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import FrameType
from typing import cast

import numpy as np

from qprr.errors import CrossCheckError, CrossCheckWarning, QprrError, SingularJacobianError
from qprr.variants import Variant

#: The tolerance's floor for answers at or near 0, relative to the problem's own rate scale:
#: ‖ξ‖∞/‖J‖max, or the box's largest finite bound or the answer's size when smaller (so that a
#: twist of 1e-5 m/s, or a box of 1e-8 rad/s, is judged as the usual ones are).
ATOL = 1e-13

#: The loosest relative tolerance the conditioning floor may reach before the check refuses to
#: decide.
MAX_RELATIVE = 1e-7

#: With a bound active, the check certifies the active set by the signs of its multipliers.
#: Beyond this relative round-off 10·ε·cond(P) (cond(P) ≳ 4.5e11) those signs are not
#: determined in double precision, so neither is the active set: the check cannot decide.
MAX_RELATIVE_ACTIVE = 1e-3

_EPS = float(np.finfo(float).eps)

# The reductions as ufunc calls: ndarray.max/any/all are these behind a Python wrapper that
# costs more than the reduction itself on the check's small arrays (K = 1 for one problem).
_MAX, _ANY, _ALL = np.maximum.reduce, np.logical_or.reduce, np.logical_and.reduce

#: How the problem of a row the check cannot decide begins.
UNDECIDED = "the check cannot decide"

#: The problem of a row whose closed form is singular (it becomes a SingularJacobianError).
SINGULAR = "the closed form is singular (the Jacobian lost rank)"


@dataclass
class Check:
    """The cross-check of K answers, one row (or entry) each.

    Attributes:
        closed: The references (K×n).
        deviation: max |θ̇ − reference| per row (task space, max |J(θ̇ − reference)|, where the
            minimizer is unique only there).
        tolerance: The absolute tolerance of each row.
        problems: Why a row failed besides its deviation ("" when it did not).
        active: The certified active set (K×n).
    """

    closed: np.ndarray
    deviation: np.ndarray
    tolerance: np.ndarray
    problems: list[str]
    active: np.ndarray

    def failed(self) -> np.ndarray:
        """Indices of the rows that fail (deviation beyond tolerance, or a problem)."""
        over = self.deviation > self.tolerance
        if any(self.problems):
            over |= np.array([bool(p) for p in self.problems], dtype=bool)
        return np.flatnonzero(over)

    def error(self, k: int, solver: str, J: np.ndarray) -> QprrError:
        """The error of row k (whose Jacobian is J): SingularJacobianError when its closed
        form is singular, else CrossCheckError."""
        if self.problems[k] == SINGULAR:
            s = np.linalg.svd(J, compute_uv=False)
            return SingularJacobianError(s[-1], np.inf if s[-1] == 0.0 else s[0] / s[-1], 0.0)
        return CrossCheckError(float(self.deviation[k]), float(self.tolerance[k]), solver,
                               self.problems[k])


def active_mask(x: np.ndarray, lb: np.ndarray | None, ub: np.ndarray | None,
                tol: float) -> np.ndarray:
    """Joints within tol·max(1, ‖x_k‖∞) of a bound, for one answer (n,) or a stack (K×n)."""
    if lb is None or ub is None:
        return np.zeros(x.shape, dtype=bool)
    scale = tol * np.maximum(1.0, _MAX(np.abs(x), axis=-1, keepdims=True))
    return cast(np.ndarray, (x <= lb + scale) | (x >= ub - scale))


def cross_check(variant: Variant, J: np.ndarray, xi: np.ndarray, x: np.ndarray,
                lb: np.ndarray | None, ub: np.ndarray | None, tol: float,
                floor: bool = True, offset: np.ndarray | None = None) -> Check:
    """Check K answers x (K×n) of the variant's QP at J (K×m×n), ξ (K×m) with boxes lb, ub
    (K×n, or None) against the closed form (see the module docstring).

    Args:
        variant: The variant all K were solved with.
        J: Jacobians (K×m×n), body or spatial.
        xi: Twists (K×m) in the same frame.
        x: The QP answers (K×n).
        lb: Lower bounds of the boxes (K×n), or None.
        ub: Upper bounds (K×n), or None.
        tol: Relative tolerance (the backend's, or the one the caller chose).
        floor: Raise a failing row's tolerance to the conditioning floor (not when the caller
            chose the tolerance).
        offset: The preferred rates z (K×n) when x, ξ and the box are those of u = θ̇ − z
            (the module docstring); None for none.
    """
    K, n = x.shape
    problems = [""] * K
    xi_max = _MAX(np.abs(xi), axis=1) if xi.shape[1] else np.zeros(K)
    j_max = _MAX(np.abs(J), axis=(1, 2)) if J.size else np.ones(K)
    rates = xi_max / np.where(j_max > 0.0, j_max, 1.0)  # the rate scale ‖ξ‖∞/‖J‖max (K,)
    if lb is not None and ub is not None:  # a box narrower than that scale sets the scale
        edges = np.maximum(np.abs(lb), np.abs(ub))
        rates = np.minimum(rates, _MAX(np.where(np.isfinite(edges), edges, np.inf), axis=1))
    if offset is not None and n:  # ξ − Jz is known to the round-off of Jz
        rates = np.maximum(rates, _MAX(np.abs(offset), axis=1))
    # ... and never above the answer's own size (a floor for answers near 0, nothing more)
    full = x if offset is None else x + offset  # (θ̇ = u + z with a preferred rate)
    floor_abs = ATOL * np.minimum(rates, _MAX(np.abs(full), axis=1) if n else 0.0)
    if lb is None or ub is None:  # no box: the variant's closed form is the reference
        closed = _closed(variant, J, xi, problems)
        active = np.zeros((K, n), dtype=bool)
    else:
        closed, active = _certified(variant, J, xi, x, lb, ub, tol, problems, floor_abs,
                                    offset)
    diff = np.abs(x - closed)
    deviation = _MAX(diff, axis=1) if n else np.zeros(K)
    scale = _MAX(np.abs(closed if offset is None else closed + offset), axis=1) if n \
        else np.zeros(K)
    atol = floor_abs.copy() if floor else np.zeros(K)  # a chosen tolerance is taken as is
    convex = variant.strictly_convex_batch(J)
    if not _ALL(convex, axis=None):  # the minimizer is unique only in task space: compare Jθ̇ there
        loose = np.flatnonzero(~convex)
        Jl = J[loose]
        deviation[loose] = np.abs(np.einsum("kij,kj->ki", Jl, x[loose] - closed[loose])).max(1)
        ref = closed[loose] if offset is None else closed[loose] + offset[loose]
        scale[loose] = np.abs(np.einsum("kij,kj->ki", Jl, ref)).max(axis=1)
        size = xi_max[loose] if offset is None else np.maximum(xi_max[loose], scale[loose])
        atol[loose] = ATOL * size if floor else 0.0
    if SINGULAR in problems:
        deviation[[p == SINGULAR for p in problems]] = np.inf
    tolerance = tol * scale + atol
    over = deviation > tolerance
    if floor and _ANY(over, axis=None):
        over_rows = np.flatnonzero(over)
        bounds = variant.condition_bound_batch(J[over_rows])
        for row, bound in zip(over_rows, bounds, strict=True):
            rel = 10.0 * _EPS * float(bound)
            if rel > tol:
                tolerance[row] = min(rel, MAX_RELATIVE) * scale[row] + atol[row]
                if rel > MAX_RELATIVE and deviation[row] > tolerance[row] and not problems[row]:
                    problems[row] = (
                        f"{UNDECIDED}: cond(P) ≈ {rel / (10 * _EPS):.1e}, so no "
                        f"backend's answer can be verified to better than {rel:.0e} relative; "
                        "the problem is numerically rank-deficient whatever rcond says: use "
                        "qprr.Damped(rho=...) or a larger rcond")
    if floor:
        _undecidable_active_sets(variant, J, active, problems)
    return Check(closed, deviation, tolerance, problems, active)


def _undecidable_active_sets(variant: Variant, J: np.ndarray, active: np.ndarray,
                             problems: list[str]) -> None:
    """Mark the rows whose active set cannot be certified: a bound is active and the QP is so
    ill-conditioned (10·ε·cond(P) > :data:`MAX_RELATIVE_ACTIVE`) that the multipliers' signs,
    and with them which joints belong at their bounds, are round-off."""
    rows = np.flatnonzero(_ANY(active, axis=1))
    if any(problems):
        rows = rows[[not problems[r] for r in rows]]
    if not rows.size:
        return
    rels = 10.0 * _EPS * variant.condition_bound_batch(J[rows])
    for row, rel in zip(rows.tolist(), rels.tolist(), strict=True):
        if rel > MAX_RELATIVE_ACTIVE:
            problems[row] = (
                f"{UNDECIDED}: a bound is active and cond(P) ≈ "
                f"{rel / (10 * _EPS):.1e}, so the multipliers that certify which joints sit "
                "at their bounds are round-off; the problem is numerically rank-deficient "
                "whatever rcond says: use qprr.Damped(rho=...) or a larger rcond")


def _closed(variant: Variant, J: np.ndarray, xi: np.ndarray, problems: list[str],
            idx: Sequence[int] | np.ndarray | None = None) -> np.ndarray:
    """The variant's closed form of every row of J, ξ; a singular one is marked in ``problems``
    (at the row's index in ``idx``, its own position by default) and set to 0."""
    try:
        if len(J) == 1:
            out = variant.closed_form(J[0], xi[0])[None]
        else:
            out = variant.closed_form_batch(J, xi)
        bad = ~_ALL(np.isfinite(out), axis=1)
    except np.linalg.LinAlgError:
        out = np.zeros((len(J), J.shape[2]))
        bad = np.ones(len(J), dtype=bool)
    if _ANY(bad, axis=None):
        for i in np.flatnonzero(bad):
            # (i, an np.intp, indexes a range or list as an int does)
            problems[i if idx is None else idx[i]] = SINGULAR  # type: ignore[call-overload]
            out[i] = 0.0
    return out


def _certified(variant: Variant, J: np.ndarray, xi: np.ndarray, x: np.ndarray,
               lb: np.ndarray, ub: np.ndarray, tol: float, problems: list[str],
               floor_abs: np.ndarray, offset: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """References and certified active sets of K answers with boxes (the module docstring's
    active-set rounds). Round one takes the QP's own active sets for all rows at once; only the
    rows it does not certify go on to the next round."""
    K, n = x.shape
    # A joint counts as at a bound within a tenth of the deviation's tolerance (the KKT rounds
    # correct a joint an iterative solver left just short of its bound).
    s = _MAX(np.abs(x if offset is None else x + offset), axis=1, keepdims=True)
    s *= 0.1 * tol
    s += floor_abs[:, None]
    at_upper = x >= ub - s
    at_lower = x <= lb + s
    at_lower &= ~at_upper
    slack = 1e-3 * s
    closed = np.empty((K, n))
    rows: np.ndarray | None = None  # None: every row (round one)
    for _ in range(2 * n + 2):
        pick: Callable[[np.ndarray], np.ndarray] = (
            (lambda a: a) if rows is None else (lambda a: a[rows]))  # noqa: B023
        lo, hi = pick(at_lower), pick(at_upper)
        act = lo | hi
        ref = _references(variant, pick(J), pick(xi), act, hi, pick(lb), pick(ub),
                          problems, rows)
        if rows is None:
            closed = ref
        else:
            closed[rows] = ref
        sl = pick(slack)
        free = ~act
        over = ref > pick(ub) + sl
        over &= free
        under = ref < pick(lb) - sl
        under &= free
        bad = over | under
        if _ANY(act, axis=None):
            wrong_lo, wrong_hi = _wrong_multipliers(variant, pick(J), pick(xi), ref, lo, hi, tol,
                                                    None if offset is None else pick(offset))
            bad |= wrong_lo | wrong_hi
            hi, lo = hi & ~wrong_hi, lo & ~wrong_lo
        failing = _ANY(bad, axis=1)
        if rows is None and not _ANY(failing, axis=None):  # the common case: certified in round one
            break
        idx = np.arange(K) if rows is None else rows
        for i in np.flatnonzero(failing):
            if problems[idx[i]] == SINGULAR:
                failing[i] = False
            else:
                problems[idx[i]] = ("the QP's active set is not optimal (joints "
                                    f"{np.flatnonzero(bad[i]).tolist()})")
        for k in idx[~failing]:
            if problems[k] != SINGULAR:
                problems[k] = ""
        if not _ANY(failing, axis=None):
            break
        at_upper[idx] = hi | over
        at_lower[idx] = lo | under
        rows = idx[failing]
    return closed, at_lower | at_upper


def _references(variant: Variant, J: np.ndarray, xi: np.ndarray, act: np.ndarray,
                at_upper: np.ndarray, lb: np.ndarray, ub: np.ndarray, problems: list[str],
                rows: np.ndarray | None) -> np.ndarray:
    """The closed form of each row (J, ξ, act, … one row per row of the subset ``rows``, None
    for all) with its active joints fixed at their bounds, one batched call per active set that
    several rows share; a singular one is marked in ``problems`` (by the row's index)."""
    idx = range(len(J)) if rows is None else rows
    if not _ANY(act, axis=None):
        return _closed(variant, J, xi, problems, idx)
    out = np.empty((len(J), J.shape[2]))
    bound = np.where(at_upper, ub, lb)  # the value of each joint at its active bound
    for pattern, local in _groups(act):
        if not _ANY(pattern, axis=None):
            out[local] = _closed(variant, J[local], xi[local], problems,
                                 [idx[i] for i in local])
            continue
        fixed = bound[local][:, pattern]
        try:
            if len(local) == 1:  # (one row: the one-problem form, as in _closed)
                ref = variant.closed_form_restricted(J[local[0]], xi[local[0]], ~pattern,
                                                     fixed[0])[None]
            else:
                ref = variant.closed_form_restricted_batch(J[local], xi[local], ~pattern, fixed)
        except np.linalg.LinAlgError:  # one row at a time, to mark only the singular ones
            ref = np.full((len(local), J.shape[2]), np.nan)
            for i, row in enumerate(local):
                try:
                    ref[i] = variant.closed_form_restricted(J[row], xi[row], ~pattern, fixed[i])
                except np.linalg.LinAlgError:
                    pass
        bad = ~_ALL(np.isfinite(ref), axis=1)
        for b in np.flatnonzero(bad):
            problems[idx[local[b]]] = SINGULAR
            ref[b] = 0.0
        out[local] = ref
    return out


def _groups(act: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """The rows of ``act`` (K×n bool) grouped by their pattern: [(pattern, rows ascending)],
    through one integer code per row (its bits; np.unique over rows for n > 62)."""
    K, n = act.shape
    if K == 1:
        return [(act[0], np.zeros(1, dtype=np.intp))]
    if n <= 62:
        codes = act.astype(np.int64) @ (np.int64(1) << np.arange(n, dtype=np.int64))
    else:
        codes = np.unique(act, axis=0, return_inverse=True)[1].reshape(-1)
    order = np.argsort(codes, kind="stable")
    ordered = codes[order]
    starts = np.flatnonzero(np.concatenate([[True], ordered[1:] != ordered[:-1]]))
    ends = np.append(starts[1:], K)
    return [(act[order[a]], order[a:b]) for a, b in zip(starts, ends, strict=True)]


def _wrong_multipliers(variant: Variant, J: np.ndarray, xi: np.ndarray, ref: np.ndarray,
                       at_lower: np.ndarray, at_upper: np.ndarray, tol: float,
                       offset: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """KKT sign check of each row: ∇f − Aᵀλ = μ ≥ 0 at lower bounds and ≤ 0 at upper bounds."""
    active = at_lower | at_upper
    wrong_lo = np.zeros_like(active)
    wrong_hi = np.zeros_like(active)
    some = np.flatnonzero(_ANY(active, axis=1))
    g = variant.gradient_batch(J[some], xi[some], ref[some])
    # The scale of the gradient's terms, |∇f(0)| = |q| and |∇f(θ̇)| (both linear in ξ), so
    # that the sign test means the same for a twist of 1 m/s and one of 1e-5 m/s.
    scale = np.maximum(_MAX(np.abs(g), axis=1, keepdims=True), _MAX(np.abs(
        variant.gradient_batch(J[some], xi[some], np.zeros_like(ref[some]))),
        axis=1, keepdims=True))
    if offset is not None:  # ... and |Pz|, the size of the terms ξ − Jz was formed from
        scale = np.maximum(scale, _MAX(np.abs(variant.gradient_batch(
            J[some], np.zeros_like(xi[some]), offset[some])), axis=1, keepdims=True))
    task = variant.task_equality_batch(J[some])  # Jθ̇ = ξ in the QP (fat J): its rows carry
    for i in np.flatnonzero(task) if _ANY(task, axis=None) else ():  # multipliers λ
        k = some[i]
        free = ~active[k]
        Jk = J[k][:, free] if free.any() else J[k]
        gk = g[i][free] if free.any() else g[i]
        g[i] = g[i] - J[k].T @ np.linalg.lstsq(Jk.T, gk, rcond=None)[0]
    slack = tol * scale + 1e-300  # (a zero gradient: any sign is right)
    wrong_lo[some] = at_lower[some] & (g < -slack)
    wrong_hi[some] = at_upper[some] & (g > slack)
    return wrong_lo, wrong_hi


def report(err: CrossCheckError, policy: str) -> None:
    """Raise ``err`` (policy ``"raise"``) or warn with its message (``"warn"``), the warning
    pointing at the first caller outside qprr."""
    if policy == "raise":
        raise err
    frame: FrameType | None
    level, frame = 1, sys._getframe()
    while frame is not None and frame.f_globals.get("__name__", "").partition(".")[0] == "qprr":
        frame, level = frame.f_back, level + 1
    warnings.warn(str(err), CrossCheckWarning, stacklevel=level)


__all__ = ["ATOL", "MAX_RELATIVE", "MAX_RELATIVE_ACTIVE", "UNDECIDED", "Check", "active_mask",
           "cross_check", "report"]
