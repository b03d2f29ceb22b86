"""The cross-check's active-set rounds (:mod:`qprr.cross_check`): the references of K answers
with boxes — the variant's closed form with the active joints fixed at their bounds — and the
KKT certificate of each active set, for all rows at once (one batched closed form per active
set that several rows share; at K = 1 the one row itself, without copies).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import cast

import numpy as np

from qprr.variants import Variant

# The reductions as ufunc calls: ndarray.max/any/all are these behind a Python wrapper that
# costs more than the reduction itself on the check's small arrays (K = 1 for one problem).
_MAX, _ANY, _ALL = np.maximum.reduce, np.logical_or.reduce, np.logical_and.reduce


def row_max(a: np.ndarray) -> np.ndarray:
    """max_j |a_kj| of each row of a (K×n) → (K,), 0 for rows without entries (at K = 1 through
    argmax, a C method that costs half the ufunc reduction there; NaN wins in both)."""
    if not a.shape[1]:
        return np.zeros(len(a))
    A = np.abs(a)
    return cast(np.ndarray, A.ravel()[A.argmax(), None] if len(A) == 1 else _MAX(A, axis=1))


def anyof(a: np.ndarray) -> bool:
    """Any of a boolean array (count_nonzero: cheaper than a reduction on small arrays)."""
    return bool(np.count_nonzero(a) > 0)


def allof(a: np.ndarray) -> bool:
    """All of a boolean array."""
    return bool(np.count_nonzero(a) == a.size)


#: The problem of a row whose closed form is singular (it becomes a SingularJacobianError).
SINGULAR = "the closed form is singular (the Jacobian lost rank)"


def closed_forms(variant: Variant, J: np.ndarray, xi: np.ndarray, problems: list[str],
                 idx: Sequence[int] | np.ndarray | None = None) -> np.ndarray:
    """The variant's closed form of every row of J, ξ; a singular one is marked in ``problems``
    (at the row's index in ``idx``, its own position by default) and set to 0."""
    try:
        if len(J) == 1:
            out = variant.closed_form(J[0], xi[0])[None]
        else:
            out = variant.closed_form_batch(J, xi)
    except np.linalg.LinAlgError:
        out = np.full((len(J), J.shape[2]), np.nan)
    return zero_singular(out, problems, idx)


def zero_singular(out: np.ndarray, problems: list[str],
                  idx: Sequence[int] | np.ndarray | None) -> np.ndarray:
    """``out`` with its rows that are not finite set to 0 and marked singular in ``problems``
    (at the row's index in ``idx``, its own position when None)."""
    finite = np.isfinite(out)
    if allof(finite):
        return out
    for i in (~_ALL(finite, axis=1)).nonzero()[0].tolist():
        problems[i if idx is None else int(idx[i])] = SINGULAR
        out[i] = 0.0
    return out


def certified(variant: Variant, J: np.ndarray, xi: np.ndarray, x: np.ndarray,
              lb: np.ndarray, ub: np.ndarray, tol: float, problems: list[str],
              floor_abs: np.ndarray, size: np.ndarray, offset: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """References and certified active sets of K answers with boxes (the module docstring's
    active-set rounds; ``size``: ‖θ̇‖∞ per row). Round one takes the QP's own active sets for
    all rows at once; only the rows it does not certify go on to the next round."""
    K, n = x.shape
    # A joint counts as at a bound within a tenth of the deviation's tolerance (the KKT rounds
    # correct a joint an iterative solver left just short of its bound).
    s = (size * (0.1 * tol) + floor_abs)[:, None]
    at_upper = x >= ub - s
    at_lower = np.greater(x <= lb + s, at_upper)  # (a > b: a and not b, for booleans)
    slack = 1e-3 * s
    closed: np.ndarray  # (round one's references, then updated row by row)
    rows: np.ndarray | None = None  # None: every row (round one)
    for _ in range(2 * n + 2):
        pick: Callable[[np.ndarray], np.ndarray] = (
            (lambda a: a) if rows is None else (lambda a: a[rows]))  # noqa: B023
        lo, hi = pick(at_lower), pick(at_upper)
        act = lo | hi
        J_r, xi_r, lb_r, ub_r = pick(J), pick(xi), pick(lb), pick(ub)
        some = anyof(act)
        ref = _references(variant, J_r, xi_r, act, hi, lb_r, ub_r, problems, rows, some)
        sl = pick(slack)
        over, under = ref > ub_r + sl, ref < lb_r - sl
        bad = np.greater(over | under, act)  # a free joint beyond its bound
        wrong: tuple[np.ndarray, np.ndarray] | None = None
        if some:
            wrong = _wrong_multipliers(variant, J_r, xi_r, ref, lo, hi, act, tol,
                                       None if offset is None else pick(offset))
            bad |= wrong[0]
            bad |= wrong[1]
        if rows is None and not anyof(bad):  # the common case: certified in round one
            return ref, act
        if rows is None:
            closed = ref
        else:
            closed[rows] = ref
        failing = _ANY(bad, axis=1)
        idx = np.arange(K) if rows is None else rows
        for i in failing.nonzero()[0]:
            if problems[idx[i]] == SINGULAR:
                failing[i] = False
            else:
                problems[idx[i]] = ("the QP's active set is not optimal (joints "
                                    f"{bad[i].nonzero()[0].tolist()})")
        for k in idx[~failing]:
            if problems[k] != SINGULAR:
                problems[k] = ""
        if not anyof(failing):
            break
        if wrong is not None:
            lo, hi = np.greater(lo, wrong[0]), np.greater(hi, wrong[1])
        at_upper[idx] = hi | np.greater(over, act)
        at_lower[idx] = lo | np.greater(under, act)
        rows = idx[failing]
    return closed, at_lower | at_upper


def _references(variant: Variant, J: np.ndarray, xi: np.ndarray, act: np.ndarray,
                at_upper: np.ndarray, lb: np.ndarray, ub: np.ndarray, problems: list[str],
                rows: np.ndarray | None, some: bool) -> np.ndarray:
    """The closed form of each row (J, ξ, act, … one row per row of the subset ``rows``, None
    for all) with its active joints fixed at their bounds, one batched call per active set that
    several rows share; a singular one is marked in ``problems`` (by the row's index).
    ``some``: whether any joint of ``act`` is active."""
    idx = range(len(J)) if rows is None else rows
    if not some:
        return closed_forms(variant, J, xi, problems, idx)
    out = np.empty((len(J), J.shape[2]))
    bound = np.where(at_upper, ub, lb)  # the value of each joint at its active bound
    for pattern, local in _groups(act):
        whole = len(local) == len(J)  # (one active set for all rows, as at K = 1: no copies)
        J_l, xi_l, bound_l = (J, xi, bound) if whole else (J[local], xi[local], bound[local])
        ids = idx if whole else [idx[i] for i in local]
        if not whole and not anyof(pattern):  # (whole: ``some`` says it)
            ref = closed_forms(variant, J_l, xi_l, problems, ids)
        else:
            ref = _restricted(variant, J_l, xi_l, ~pattern, bound_l[:, pattern])
            ref = zero_singular(ref, problems, ids)
        if whole:
            return ref
        out[local] = ref
    return out


def _restricted(variant: Variant, J: np.ndarray, xi: np.ndarray, free: np.ndarray,
                fixed: np.ndarray) -> np.ndarray:
    """The variant's closed form of each row with the joints not in ``free`` (n,) fixed at
    ``fixed`` (K × n_B); NaN in a row whose system is singular."""
    try:
        if len(J) == 1:  # (one row: the one-problem form, as in closed_forms)
            return variant.closed_form_restricted(J[0], xi[0], free, fixed[0])[None]
        return variant.closed_form_restricted_batch(J, xi, free, fixed)
    except np.linalg.LinAlgError:  # one row at a time, to mark only the singular ones
        ref = np.full((len(J), J.shape[2]), np.nan)
        for i in range(len(J)):
            try:
                ref[i] = variant.closed_form_restricted(J[i], xi[i], free, fixed[i])
            except np.linalg.LinAlgError:
                pass
        return ref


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
    starts = np.concatenate([[True], ordered[1:] != ordered[:-1]]).nonzero()[0]
    ends = np.append(starts[1:], K)
    return [(act[order[a]], order[a:b]) for a, b in zip(starts, ends, strict=True)]


def _wrong_multipliers(variant: Variant, J: np.ndarray, xi: np.ndarray, ref: np.ndarray,
                       at_lower: np.ndarray, at_upper: np.ndarray, active: np.ndarray,
                       tol: float, offset: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """KKT sign check of each row: ∇f − Aᵀλ = μ ≥ 0 at lower bounds and ≤ 0 at upper bounds
    (``active``: at_lower | at_upper)."""
    # the rows with a bound active (at K = 1 the one row: the caller found one)
    some = np.zeros(1, dtype=np.intp) if len(active) == 1 else _ANY(active, axis=1).nonzero()[0]
    every = len(some) == len(active)

    def rows(a: np.ndarray) -> np.ndarray:
        return a if every else a[some]

    J_s, xi_s = rows(J), rows(xi)
    # The scale of the gradient's terms, |∇f(0)| = |q| and |∇f(θ̇)| (both linear in ξ), so
    # that the sign test means the same for a twist of 1 m/s and one of 1e-5 m/s.
    g, q = variant.gradient_pair_batch(J_s, xi_s, rows(ref))
    scale = row_max(np.maximum(np.abs(g), np.abs(q)))[:, None]
    if offset is not None:  # ... and |Pz|, the size of the terms ξ − Jz was formed from
        scale = np.maximum(scale, _MAX(np.abs(variant.gradient_batch(
            J_s, np.zeros_like(xi_s), rows(offset))), axis=1, keepdims=True))
    task = variant.task_equality_batch(J_s)  # Jθ̇ = ξ in the QP (fat J): its rows carry
    for i in task.nonzero()[0]:  # multipliers λ
        k = some[i]
        free = ~active[k]
        Jk = J[k][:, free] if free.any() else J[k]
        gk = g[i][free] if free.any() else g[i]
        g[i] = g[i] - J[k].T @ np.linalg.lstsq(Jk.T, gk, rcond=None)[0]
    slack = tol * scale + 1e-300  # (a zero gradient: any sign is right)
    lo = rows(at_lower) & (g < -slack)
    hi = rows(at_upper) & (g > slack)
    if every:
        return lo, hi
    wrong_lo = np.zeros_like(active)
    wrong_hi = np.zeros_like(active)
    wrong_lo[some], wrong_hi[some] = lo, hi
    return wrong_lo, wrong_hi


__all__ = ["SINGULAR", "allof", "anyof", "certified", "closed_forms", "row_max", "zero_singular"]
