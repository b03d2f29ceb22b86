"""The backend interface: one QP in, one checked primal solution (or a SolverError) out.

Every backend solves

    min ½xᵀPx + qᵀx  s.t.  Ax = b,  lb ≤ x ≤ ub

and raises :class:`~qprr.errors.SolverError` rather than return an answer it did not find:
:func:`checked_result` turns whatever a solver gave back (None, an x of None, a wrong shape,
NaN or inf) into a SolverError, in one place for every backend.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, cast

import numpy as np

from qprr.backends.settings import EXACT_BACKENDS
from qprr.errors import SolverError
from qprr.validation import F64, surely_finite

#: Slack of the explicit bound check after a solve, relative to max(1, |bound|).
BOUND_SLACK = 1e-9


@dataclass(slots=True)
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


def beyond_box(x: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """The entries of x (n, or K×n with boxes of the same shape) beyond their bounds by more
    than the slack :data:`BOUND_SLACK`·max(1, |bound|), each side on its own (an infinite
    bound is never passed): a bool array of x's shape."""
    low = lb - BOUND_SLACK * np.maximum(1.0, np.abs(lb))
    high = ub + BOUND_SLACK * np.maximum(1.0, np.abs(ub))
    return cast(np.ndarray, (x < low) | (x > high))


def beyond_message(x: np.ndarray, lb: np.ndarray, ub: np.ndarray, beyond: np.ndarray) -> str:
    """Where an answer x (n,) whose entries ``beyond`` are set lies beyond its box: "joint j by
    d" (the first such joint)."""
    j = int(np.flatnonzero(beyond)[0])
    return f"joint {j} by {max(lb[j] - x[j], x[j] - ub[j]):.2e}"


def within_box(name: str, x: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> None:
    """SolverError when x lies beyond its box by more than its slack (:func:`beyond_box`)."""
    # Within BOUND_SLACK of both bounds: within every joint's slack (it is at least that).
    # (A loop over Python floats: cheaper than numpy's comparisons at n ≈ 7, and this runs
    # after every solve that is not checked in a block; x is finite.)
    for v, low, high in zip(x.tolist(), lb.tolist(), ub.tolist(), strict=True):
        if not low - BOUND_SLACK <= v <= high + BOUND_SLACK:
            break
    else:
        return
    beyond = beyond_box(x, lb, ub)
    if beyond.any():
        raise SolverError(name, "returned an answer beyond its bounds "
                                f"({beyond_message(x, lb, ub, beyond)})")


class Backend:
    """A QP backend. Subclasses implement :meth:`solve`; instances may keep state between calls.

    Attributes:
        name: The qpsolvers name of the solver.
        settings: Keyword settings passed to the solver.
        exact: True when the backend solves these small dense QPs to machine precision.
        tolerance: Default relative cross-check tolerance on max |θ̇_QP − θ̇_closed|.
        checks_results: True when every result's x has passed :func:`checked_result` (or an
            equal test) inside the backend, so that the kernel need not repeat it: qprr's own
            backends declare it; a subclass that overrides ``solve``, ``solve_trusted`` or
            ``solve_same_matrices`` without declaring it again gets False, and its answers are
            checked by the kernel.
    """

    name: str = "backend"
    settings: dict[str, Any]
    checks_results: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "checks_results" not in cls.__dict__ and (
                "solve" in cls.__dict__ or "solve_trusted" in cls.__dict__
                or "solve_same_matrices" in cls.__dict__):
            cls.checks_results = False  # (its own solve: the kernel checks what it returns)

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

    def solve_same_matrices(self, P: np.ndarray, q: np.ndarray, A: np.ndarray | None,
                            b: np.ndarray | None, lb: np.ndarray | None,
                            ub: np.ndarray | None) -> BackendResult:
        """:meth:`solve_trusted` for a QP whose P and A are those of this backend's last
        solved call (only q, b and the bounds may differ), as when the same Jacobian is solved
        for a second twist (:meth:`qprr.deferred.DeferredChecks.solve` with ``twin=True``). A
        backend that keeps a model may update only q, b and the bounds and keep its
        factorization of P (:class:`~qprr.backends.DaqpBackend` does). By default it is
        :meth:`solve_trusted`."""
        return self.solve_trusted(P, q, A, b, lb, ub)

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


__all__ = ["BOUND_SLACK", "Backend", "BackendResult", "beyond_box", "beyond_message",
           "checked_result", "within_box"]
