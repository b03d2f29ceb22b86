r"""Direction-preserving limits: the first stage of ``preserve_direction=True``.

With a bound active, the least-squares QP of a damped variant bends the task direction: Jθ̇ is
no longer parallel to ξ. ``preserve_direction=True`` (:func:`qprr.solve`, :class:`qprr.Stepper`,
:func:`qprr.resolved_rate`) keeps the direction and gives up speed instead, in two stages of the
one step kernel (:class:`qprr.kernel.Kernel`):

1. the largest α ∈ [0, 1] for which the task scaled by α is reachable inside the box,

       α* = max α  s.t.  Jθ̇ = αξ,  lb ≤ θ̇ ≤ ub,  0 ≤ α ≤ 1          (an LP in (θ̇, α));

2. the variant's own QP at the scaled twist α*ξ: min ½θ̇ᵀWθ̇ s.t. Jθ̇ = α*ξ, lb ≤ θ̇ ≤ ub, solved
   by the backend and cross-checked (active-set certificate) like any other step.

When the variant's closed form J^†ξ already lies in the box, α* = 1 without an LP and the step
is the ordinary one. Otherwise α* is taken :data:`MARGIN` below the LP's maximum: at the
maximum itself the feasible set of stage 2 is generically a single vertex, where the QP's
multipliers are not unique and no active-set certificate is well posed; the margin leaves it a
short segment (its length a relative 1e-9) and costs a relative 1e-9 of the speed.

Defined for :class:`~qprr.variants.MoorePenrose` and :class:`~qprr.variants.Weighted` on a
square or fat J (m ≤ n); a damped variant has no Jθ̇ = ξ to scale and is refused
(:func:`check_preserve_direction`).
"""

from __future__ import annotations

import numpy as np

from qprr.errors import InfeasibleError, InputError
from qprr.variants import Variant

#: Relative margin below the LP's α* (module docstring).
MARGIN = 1e-9

#: HiGHS feasibility tolerances of the stage-1 LP (its defaults are 1e-7).
LP_TOLERANCE = 1e-10


def check_preserve_direction(preserve_direction: object, variant: Variant,
                             shape: tuple[int, int] | None = None) -> bool:
    """``preserve_direction`` as a bool; InputError when it is set for a variant it is not
    defined for (a damped one: its QP has no Jθ̇ = ξ to scale) or for a tall J (``shape``
    (m, n) with m > n: Jθ̇ = αξ has no solution for a general ξ)."""
    if not isinstance(preserve_direction, (bool, np.bool_)):
        raise InputError("preserve_direction", f"expected True or False, got "
                                               f"{preserve_direction!r}.")
    if preserve_direction and not variant.equality_constrained:
        raise InputError(
            "preserve_direction",
            f"is defined for MoorePenrose and Weighted (Jθ̇ = αξ, the largest α the bounds "
            f"allow), not for {type(variant).__name__}: a damped variant already trades task "
            "error for rate size and has no equality Jθ̇ = ξ to scale. Use qprr.MoorePenrose() "
            "or qprr.Weighted(W) with preserve_direction=True.")
    if preserve_direction and shape is not None and shape[0] > shape[1]:
        _tall(*shape)
    return bool(preserve_direction)


def _tall(m: int, n: int) -> None:
    raise InputError("preserve_direction", f"needs a square or fat J (m ≤ n); this one is "
                                           f"{m}×{n}, so Jθ̇ = αξ has no solution for a "
                                           "general ξ.")


def max_scale(J: np.ndarray, xi: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> float:
    """α* = max α s.t. Jθ̇ = αξ, lb ≤ θ̇ ≤ ub, 0 ≤ α ≤ 1 (stage 1 of the module docstring),
    by HiGHS (``scipy.optimize.linprog``), less :data:`MARGIN` when below 1.

    Args:
        J: Jacobian (m×n, m ≤ n), body or spatial.
        xi: Twist (m,) in the same frame.
        lb: Lower bounds on θ̇ (n,).
        ub: Upper bounds on θ̇ (n,).

    Raises:
        InputError: A tall J (m > n): Jθ̇ ∥ ξ has no solution for a general ξ.
        InfeasibleError: Not even α = 0 is feasible (θ̇ = 0 outside the box and no θ̇ with
            Jθ̇ ∥ ξ inside it).
    """
    m, n = J.shape
    if m > n:
        _tall(m, n)
    c = np.zeros(n + 1)
    c[-1] = -1.0
    bounds = [(None if not np.isfinite(a) else a, None if not np.isfinite(b) else b)
              for a, b in zip(lb, ub, strict=True)] + [(0.0, 1.0)]
    from scipy.optimize import linprog  # (on first use: not with import qprr)

    res = linprog(c, A_eq=np.hstack([J, -xi[:, None]]), b_eq=np.zeros(m), bounds=bounds,
                  method="highs", options={"primal_feasibility_tolerance": LP_TOLERANCE,
                                           "dual_feasibility_tolerance": LP_TOLERANCE})
    if res.status != 0 or res.x is None:
        bad = np.flatnonzero((lb > 0.0) | (ub < 0.0))
        raise InfeasibleError(
            "no joint rates keep the task direction within the limits (not even α = 0: "
            f"θ̇ = 0 is outside the box; HiGHS: {res.message})",
            [f"joint {i}" for i in bad], np.stack([lb[bad], ub[bad]], axis=1))
    alpha = float(min(max(res.x[-1], 0.0), 1.0))
    return 1.0 if alpha >= 1.0 else alpha * (1.0 - MARGIN)


__all__ = ["LP_TOLERANCE", "MARGIN", "check_preserve_direction", "max_scale"]
