"""The backend interface: one QP in, one checked primal solution (or a SolverError) out.

Every backend solves

    min ½xᵀPx + qᵀx  s.t.  Ax = b,  lb ≤ x ≤ ub

and raises :class:`~qprr.errors.SolverError` rather than return an answer it did not find:
:func:`checked_result` turns whatever a solver gave back (None, an x of None, a wrong shape,
NaN or inf) into a SolverError, in one place for every backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from qprr.backends.settings import EXACT_BACKENDS
from qprr.errors import SolverError
from qprr.validation import F64, surely_finite

#: Slack of the explicit bound check after a solve, relative to max(1, |bound|).
BOUND_SLACK = 1e-9


@dataclass
class BackendResult:
    """What a backend returns: the primal solution and what the solver said about it.

    Attributes:
        x: The primal solution (n,), finite.
        status: ``"solved"``.
        solve_time: Seconds spent in the backend.
        extras: Multipliers (``z_box``, ``y``), iterations, and the state flags ``warm``
            (served by a kept model) and ``retried`` (a fresh model after a failed warm call).
    """

    x: np.ndarray
    status: str
    solve_time: float
    extras: dict[str, Any] = field(default_factory=dict)


def checked_result(name: str, x: Any, n: int) -> np.ndarray:
    """``x`` as a finite float64 vector of length n, or SolverError saying what came back."""
    if type(x) is np.ndarray and x.dtype is F64 and x.shape == (n,) \
            and surely_finite(x):  # the common case, in four cheap tests (else the exact ones)
        return x
    if x is None:
        raise SolverError(name, "returned no solution (None)")
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise SolverError(name, f"returned a non-numeric solution {x!r}") from None
    if a.shape != (n,):
        raise SolverError(name, f"returned a solution of shape {a.shape}, expected ({n},)")
    if not np.isfinite(a).all():
        raise SolverError(name, "returned a solution with NaN or inf")
    return a


def within_box(name: str, x: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> None:
    """SolverError when x lies beyond its box by more than :data:`BOUND_SLACK`."""
    # Within BOUND_SLACK of both bounds: within every joint's slack (it is at least that).
    # (A loop over Python floats: cheaper than numpy's reductions at n ≈ 7, and this runs
    # after every solve; x is finite.)
    for v, low, high in zip(x.tolist(), lb.tolist(), ub.tolist(), strict=True):
        if not low - BOUND_SLACK <= v <= high + BOUND_SLACK:
            break
    else:
        return
    over = np.maximum(lb - x, x - ub)
    limit = BOUND_SLACK * np.maximum(1.0, np.maximum(np.abs(lb), np.abs(ub)))
    limit[~np.isfinite(limit)] = math.inf
    if (over > limit).any():
        j = int(np.argmax(over - limit))
        raise SolverError(name, f"returned an answer beyond its bounds (joint {j} by "
                                f"{over[j]:.2e})")


class Backend:
    """A QP backend. Subclasses implement :meth:`solve`; instances may keep state between calls.

    Attributes:
        name: The qpsolvers name of the solver.
        settings: Keyword settings passed to the solver.
        exact: True when the backend solves these small dense QPs to machine precision.
        tolerance: Default relative cross-check tolerance on max |θ̇_QP − θ̇_closed|.
    """

    name: str = "backend"
    settings: dict[str, Any]

    @property
    def exact(self) -> bool:
        return self.name in EXACT_BACKENDS

    @property
    def tolerance(self) -> float:
        return 1e-8 if self.exact else 1e-7

    def solve(
        self,
        P: np.ndarray,
        q: np.ndarray,
        A: np.ndarray | None,
        b: np.ndarray | None,
        lb: np.ndarray | None,
        ub: np.ndarray | None,
        initvals: np.ndarray | None = None,
    ) -> BackendResult:
        raise NotImplementedError

    def solve_trusted(
        self,
        P: np.ndarray,
        q: np.ndarray,
        A: np.ndarray | None,
        b: np.ndarray | None,
        lb: np.ndarray | None,
        ub: np.ndarray | None,
        initvals: np.ndarray | None = None,
    ) -> BackendResult:
        """:meth:`solve` for inputs qprr has already checked (float64 arrays of consistent
        shapes, A and b both set or both None, lb and ub both set or both None, lb ≤ ub); a
        backend may skip its own input checks here. By default it is :meth:`solve`."""
        return self.solve(P, q, A, b, lb, ub, initvals)

    def buffers(self, n: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The arrays (P n×n, q n) that a kept native model of n variables reads, for the
        caller to write the next QP's objective into (:meth:`qprr.kernel.Kernel.solve` does):
        passed back to :meth:`solve_trusted` they are not copied. None (the default) when the
        backend keeps no such arrays; then the caller passes its own."""
        return None

    def reset(self) -> None:
        """Forget any state kept between calls (a new problem structure follows)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


__all__ = ["BOUND_SLACK", "Backend", "BackendResult", "checked_result", "within_box"]
