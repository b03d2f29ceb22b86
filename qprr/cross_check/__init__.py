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
strictness and KKT signs of a block are computed for all its rows at once. The same code stays
cheap at K = 1 (one :func:`qprr.solve` or ``Stepper.step``), where numpy's per-call overhead is
the cost: no copies when one active set covers all rows, one matmul for both gradients of the
KKT test (:meth:`~qprr.variants.Variant.gradient_pair_batch`), row maxima and boolean tests
through argmax and count_nonzero rather than ufunc reductions, and no condition bound for the
active-set test unless a bound is active (:mod:`qprr.cross_check.active_set` has the rounds).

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
from dataclasses import dataclass
from types import FrameType
from typing import cast

import numpy as np

from qprr.cross_check.active_set import (
    _ANY,
    _MAX,
    SINGULAR,
    allof,
    anyof,
    certified,
    closed_forms,
    row_max,
)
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

#: How the problem of a row the check cannot decide begins.
UNDECIDED = "the check cannot decide"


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
        return over.nonzero()[0]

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
    full = x if offset is None else x + offset  # (θ̇ = u + z with a preferred rate)
    xi_max, size = row_max(xi), row_max(full)  # ‖ξ‖∞, ‖θ̇‖∞ (K,)
    j_max = row_max(J.reshape(K, J.shape[1] * J.shape[2])) if J.size else np.ones(K)
    rates = xi_max / np.where(j_max > 0.0, j_max, 1.0)  # the rate scale ‖ξ‖∞/‖J‖max (K,)
    if lb is not None and ub is not None:  # a box narrower than that scale sets the scale
        # (its largest finite edge: an infinite edge sets none, nor does a NaN, which fmin
        # passes over)
        rates = np.fmin(rates, _MAX(np.maximum(np.abs(lb), np.abs(ub)), axis=1))
    if offset is not None:  # ξ − Jz is known to the round-off of Jz
        rates = np.maximum(rates, row_max(offset))
    # ... and never above the answer's own size (a floor for answers near 0, nothing more)
    floor_abs = ATOL * np.minimum(rates, size)
    if lb is None or ub is None:  # no box: the variant's closed form is the reference
        closed = closed_forms(variant, J, xi, problems)
        active = np.zeros((K, n), dtype=bool)
    else:
        closed, active = certified(variant, J, xi, x, lb, ub, tol, problems, floor_abs,
                                    size, offset)
    deviation = row_max(x - closed)
    scale = row_max(closed if offset is None else closed + offset)
    atol = floor_abs if floor else np.zeros(K)  # a chosen tolerance is taken as is
    convex = variant.strictly_convex_batch(J)
    if not allof(convex):  # the minimizer is unique only in task space: compare Jθ̇ there
        loose = (~convex).nonzero()[0]
        Jl = J[loose]
        deviation[loose] = row_max(np.matmul(Jl, (x[loose] - closed[loose])[..., None])[..., 0])
        ref = closed[loose] if offset is None else closed[loose] + offset[loose]
        scale[loose] = row_max(np.matmul(Jl, ref[..., None])[..., 0])
        size = xi_max[loose] if offset is None else np.maximum(xi_max[loose], scale[loose])
        atol = atol.copy()
        atol[loose] = ATOL * size if floor else 0.0
    if SINGULAR in problems:
        deviation[[p == SINGULAR for p in problems]] = np.inf
    tolerance = tol * scale + atol
    over = deviation > tolerance
    if floor and anyof(over):
        over_rows = over.nonzero()[0]
        bounds = variant.condition_bound_batch(J if len(over_rows) == K else J[over_rows])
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
    if not anyof(active):
        return
    rows = _ANY(active, axis=1).nonzero()[0]
    if any(problems):
        rows = rows[[not problems[r] for r in rows]]
    if not rows.size:
        return
    bounds = variant.condition_bound_batch(J if len(rows) == len(J) else J[rows])
    rels = 10.0 * _EPS * bounds
    for row, rel in zip(rows.tolist(), rels.tolist(), strict=True):
        if rel > MAX_RELATIVE_ACTIVE:
            problems[row] = (
                f"{UNDECIDED}: a bound is active and cond(P) ≈ "
                f"{rel / (10 * _EPS):.1e}, so the multipliers that certify which joints sit "
                "at their bounds are round-off; the problem is numerically rank-deficient "
                "whatever rcond says: use qprr.Damped(rho=...) or a larger rcond")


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
