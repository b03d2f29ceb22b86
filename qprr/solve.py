"""One resolved-rate solve: θ̇ = J^† ξ posed as a QP, solved, cross-checked — :func:`solve`.

:func:`solve` knows nothing of robots or paths: it takes a Jacobian J (body or spatial — ξ must
be in the same frame) and a twist ξ, a :mod:`variant <qprr.variants>`, optional
:class:`~qprr.limits.JointLimits`, and a backend; it validates them and runs the one step
kernel (:class:`qprr.kernel.Kernel`), so the answer is compared with the variant's closed form
on every call.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qprr.backends import Backend, resolve
from qprr.cross_check import cross_check
from qprr.direction import check_preserve_direction
from qprr.errors import InputError
from qprr.kernel import Kernel, as_constraints
from qprr.solution import Solution
from qprr.validation import (
    CROSS_CHECK_POLICIES,
    check_choice,
    check_positive,
    check_scalar,
    check_vector,
    finite_array,
)
from qprr.variants import Variant


def check_jacobian(J: ArrayLike, name: str = "J") -> np.ndarray:
    """J as a new finite float64 2-D array (m×n, m ≥ 1, n ≥ 1, |entries| ≤ 1e150), or
    InputError."""
    a = finite_array(J, name, ndim=2, bounded=True)
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise InputError(name, f"expected a 2-D Jacobian of shape (m, n), got {a.shape}.")
    return a


def check_variant(variant: Any) -> Variant:
    """``variant`` if it is a qprr variant, else InputError."""
    if not isinstance(variant, Variant):
        raise InputError("variant",
                         f"expected a qprr variant (e.g. qprr.Damped()), got {variant!r}.")
    return variant


def check_tolerance(tolerance: Any) -> float | None:
    """A cross-check tolerance: None, or a relative tolerance in (0, 1)."""
    if tolerance is None:
        return None
    return check_scalar(tolerance, "tolerance", low=0.0, low_open=True, high=1.0)


_SHARED = threading.local()


def shared_backend(solver: str | Backend | None) -> Backend:
    """The backend :func:`solve` uses for ``solver``: a Backend as is; for a name (or None),
    one native backend per name and thread, kept between calls (:func:`qprr.backends.resolve`
    builds it once), so that a loop of solves updates one native model instead of setting a
    new one up per call. The kept model is only a speed-up: a call it fails is retried on a
    fresh one (:class:`~qprr.backends.FastBackend`)."""
    if not (solver is None or isinstance(solver, str)):
        return resolve(solver)  # a Backend as is; anything else: the SolverError it gives
    cache: dict[str | None, Backend] | None = getattr(_SHARED, "backends", None)
    if cache is None:
        cache = _SHARED.backends = {}
    found = cache.get(solver)
    if found is None:
        found = cache[solver] = resolve(solver)
    return found


def solve(
    J: ArrayLike,
    xi: ArrayLike,
    variant: Variant,
    *,
    limits: Any = None,
    q: ArrayLike | None = None,
    dt: float | None = None,
    solver: str | Backend | None = None,
    cross_check: str = "raise",
    tolerance: float | None = None,
    fallback: bool = True,
    preserve_direction: bool = False,
    qdot_pref: ArrayLike | None = None,
    qdot_prev: ArrayLike | None = None,
) -> Solution:
    """Joint rates θ̇ = J^† ξ of a variant, solved as its QP and checked against its closed form.

    With a preferred rate z (``qdot_pref``) the objective becomes ‖ξ − Jθ̇‖² + ρ²‖θ̇ − z‖²_W for
    the damped variants and min ‖θ̇ − z‖²_W s.t. Jθ̇ = ξ for MoorePenrose and Weighted, whose
    minimizer (no bound active) is θ̇ = z + J^†(ξ − Jz) with the variant's J^† — for a redundant
    arm and an exact J^†, θ̇ = J^†ξ + (I − J^†J)z: z moves only the null space of J. The kernel
    solves it as the variant's own QP in u = θ̇ − z (:func:`qprr.secondary.shifted`); the box still
    bounds θ̇ and the cross-check is the active-set one, on u.

    Args:
        J: Jacobian (m×n), body (g⁻¹ġ = Jθ̇) or spatial (ġg⁻¹ = Jθ̇), rows (v, ω).
        xi: Twist (m,) in the same frame as J, ordered (v, ω).
        variant: A :class:`~qprr.variants.Variant` (MoorePenrose, Damped, Weighted, ...).
        limits: Optional joint limits (a :class:`~qprr.limits.JointLimits`, or a list of
            constraints), added to the QP as a box.
        q: Configuration (n,) — needed when ``limits`` has position limits.
        dt: Step (s) — needed when ``limits`` has position limits.
        solver: A backend name (``qprr.installed_backends()``), a
            :class:`~qprr.backends.Backend`, or None for the default (daqp).
        cross_check: ``"raise"`` (default), ``"warn"`` or ``"off"``.
        tolerance: Relative cross-check tolerance on max |θ̇ − θ̇_closed| (of ‖θ̇_closed‖∞);
            default 1e-8 for exact backends (daqp, quadprog), 1e-7 for the others, raised to
            10·ε·cond(P) when the QP is so ill-conditioned that no solver can do better, up to
            1e-7: beyond that the check cannot decide and says so (CrossCheckError).
        fallback: When the backend refuses the problem or its answer fails the check, retry on
            the exact backends (daqp, quadprog) and report it in ``Solution.fallback``.
        preserve_direction: Keep the task direction when a bound is active: the largest
            α ∈ [0, 1] with Jθ̇ = αξ inside the bounds, then the least-norm (‖θ̇‖_W) θ̇ among
            those (:mod:`qprr.direction`); ``Solution.scale`` = α. MoorePenrose and Weighted
            on a square or fat J only (InputError otherwise).
        qdot_pref: Preferred rate z (n,) (None: z = 0, the plain variant); see above.
        qdot_prev: The previous step's rate θ̇_prev (n,), for the constraints that bound the
            change of rate: with ``JointLimits(..., qddot_max=a)`` also |θ̇ − θ̇_prev| ≤ a·dt
            (q and dt are then needed). None: no such bound.

    Returns:
        The checked :class:`~qprr.solution.Solution`.

    Raises:
        InputError: Malformed J, ξ, q, dt, limits, weights or options.
        SingularJacobianError: J lost rank for MoorePenrose or Weighted.
        InfeasibleError: q outside its limits, the acceleration bound leaves a joint no rate
            within its other bounds (the error names it), or no θ̇ meets Jθ̇ = ξ within the
            bounds.
        SolverError: The backend is missing, or it and the fallbacks failed.
        CrossCheckError: The QP answer disagrees with the closed form (or the check cannot
            decide).
    """
    J = check_jacobian(J)
    m, n = J.shape
    xi = finite_array(xi, "xi", shape=(m,), bounded=True)
    check_choice(cross_check, CROSS_CHECK_POLICIES, "cross_check")
    tolerance = check_tolerance(tolerance)
    variant = check_variant(variant)
    if dt is not None:
        dt = check_positive(dt, "dt", "s")
    if q is not None:
        q = check_vector(q, n, "q")
    z = None if qdot_pref is None else check_vector(qdot_pref, n, "qdot_pref", bounded=True)
    prev = None if qdot_prev is None else check_vector(qdot_prev, n, "qdot_prev", bounded=True)
    constraints = as_constraints(limits, n)
    variant.validate(J)
    check_preserve_direction(preserve_direction, variant, J.shape)
    kernel = Kernel(variant, constraints, shared_backend(solver), n, cross_check=cross_check,
                    tolerance=tolerance, fallback=bool(fallback),
                    preserve_direction=preserve_direction)
    lb, ub = kernel.box(q, dt, qdot_prev=prev)
    return kernel.solve_checked(J, xi, lb, ub, z)


def checked_solve(J: np.ndarray, xi: np.ndarray, variant: Variant, backend: Backend,
                  lb: np.ndarray | None, ub: np.ndarray | None, *, limits: Any = None,
                  cross_check: str = "raise", tolerance: float | None = None) -> Solution:
    """The QP of ``variant`` with the box lb ≤ θ̇ ≤ ub on inputs already checked, solved and
    cross-checked by the step kernel (:meth:`qprr.kernel.Kernel.solve_checked`; kept for older
    code: :func:`solve` validates and does the same)."""
    n = J.shape[1]
    kernel = Kernel(variant, as_constraints(limits, n), backend, n, cross_check=cross_check,
                    tolerance=tolerance)
    return kernel.solve_checked(J, xi, lb, ub)


def cross_check_batch(variant: Variant, J: np.ndarray, xi: np.ndarray, x: np.ndarray,
                      lb: np.ndarray | None, ub: np.ndarray | None, tol: float,
                      floor: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   list[str], np.ndarray]:
    """``(closed_form, deviation, tolerance, problems, active)`` of K solved QPs:
    :func:`qprr.cross_check.cross_check` as a tuple (kept for older code)."""
    c = cross_check(variant, J, xi, x, lb, ub, tol, floor)
    return c.closed, c.deviation, c.tolerance, c.problems, c.active


__all__ = [
    "Solution",
    "check_jacobian",
    "check_tolerance",
    "check_variant",
    "checked_solve",
    "cross_check_batch",
    "shared_backend",
    "solve",
]
