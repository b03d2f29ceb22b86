"""Answers solved now, cross-checked a block at a time: the step kernel with its check deferred.

:meth:`qprr.Stepper.run`, :meth:`qprr.Stepper.rates_at` and :func:`qprr.resolved_rate`'s Euler
and RK4 integrators all check their answers through this one block.

An integrator needs each θ̇ before the next evaluation, but not its cross-check: the check of
one answer (:func:`qprr.cross_check.cross_check`) costs as much as the solve, and K of them
cost little more than one, since the rows without an active bound share one batched closed
form. :class:`DeferredChecks` keeps the rows of up to :data:`~qprr.stepper.CHECK_CHUNK`
evaluations — Jacobian, twist, box, answer — solves each at once through the kernel
(:meth:`~qprr.kernel.Kernel.solve`, with the failure policy on a refusal) and checks them
together (:meth:`~qprr.kernel.Kernel.check`) when the block is full or the run ends, and with
them the bound check of every answer (:func:`~qprr.backends.base.beyond_box`, one vectorized
test for the block instead of one per solve; a row beyond its box fails as a row that fails its
cross-check does, with the problem :data:`BEYOND`). Every answer is checked before it is
returned to the caller of the integrator. (With the cross-check off there is no block check:
each answer's bounds are then tested when it is solved.) What follows a
failing check is the caller's: :meth:`~qprr.Stepper.run` hands the failing row to the kernel's
failure policy (:meth:`~qprr.kernel.Kernel.fall_back`) and goes on from its answer;
``resolved_rate``, whose RK stages depend on each other, learns from
:meth:`DeferredChecks.flush` which step failed and takes it up again from the last checked
state with that step checked at once (the kernel's :meth:`~qprr.kernel.Kernel.solve_checked`:
fallback, warning or error as without deferral).
"""

from __future__ import annotations

import numpy as np

from qprr.backends.base import beyond_box, beyond_message
from qprr.cross_check import Check
from qprr.errors import SolverError
from qprr.kernel import Kernel
from qprr.solution import Solutions

#: How the problem of a row whose answer lies beyond its box begins (the backend's failure:
#: such a row gets the failure policy whatever the cross-check policy says).
BEYOND = "the backend returned an answer beyond its bounds"


class DeferredChecks:
    """Up to ``size`` rows solved by the kernel and waiting for their cross-check.

    Args:
        kernel: The step kernel (its backend keeps its native model across the rows).
        m: Task dimension (rows of J).
        n: Number of joints.
        size: Rows checked together.
    """

    def __init__(self, kernel: Kernel, m: int, n: int, size: int) -> None:
        self.kernel, self.size = kernel, size
        self.J = np.empty((size, m, n))
        self.xi = np.empty((size, m))
        self.X = np.empty((size, n))
        self.T = np.empty(size)
        self.S = np.ones(size)  # α of preserve_direction per row (written by each row; else 1)
        self.Z = np.zeros((size, n))  # the preferred rates z per row (0: none) ...
        self.preferred = False  # ... and whether any row has one
        self.B = None if not kernel.constraints else np.empty((size, 2, n))  # (lb, ub) rows
        self.tags = np.empty(size, dtype=np.intp)
        # the rows as views made once (J_rows[i] may be passed back to solve as its J)
        self._J_rows = list(self.J)
        self._B_rows = None if self.B is None else list(self.B)
        self.fallback: list[str | None] = []
        self.count = 0
        #: The bounds are tested with the block's cross-check (none with policy "off").
        self.bounds_later = kernel.policy != "off" and self.B is not None
        self._box_reads_prev = any(kernel.uses_qdot_prev)  # (a twin's box is then its own)

    def room(self, rows: int) -> bool:
        """Is there room for ``rows`` more rows before a :meth:`flush`?"""
        return self.count + rows <= self.size

    def solve(self, J: np.ndarray, xi: np.ndarray, q: np.ndarray, h: float | None,
              tag: int, z: np.ndarray | None = None,
              qdot_prev: np.ndarray | None = None, out: np.ndarray | None = None,
              twin: bool = False) -> np.ndarray:
        """θ̇ of the variant's QP at (J, ξ) with the box of (q, h) (and θ̇_prev ``qdot_prev``),
        preferred rate ``z``, unchecked until the next :meth:`flush` (or :meth:`check`); the row
        carries ``tag`` (the integrator's step). J may be the row's own buffer
        ``self.row_J()``. A refused solve gets the kernel's failure policy at once (its
        answer is checked by the fallback). The answer is returned as a new array, or written into
        ``out`` (n,) when given.

        ``twin``: the row before has the same J, q, h and z, and only ξ and θ̇_prev differ (the
        spline's node rate and the step's rate at θ_k): its box is copied when no constraint
        reads θ̇_prev, and the backend is told that P and A are the row before's
        (:meth:`~qprr.backends.Backend.solve_same_matrices`). The row is checked as any other."""
        i = self.count
        twin = twin and i > 0  # (the first row of a block has no row before in it)
        if J is not self._J_rows[i]:
            self.J[i] = J
        self.xi[i] = xi
        kernel = self.kernel
        B = None if self._B_rows is None else self._B_rows[i]
        if twin and B is not None and not self._box_reads_prev:
            B[...] = self._B_rows[i - 1]  # type: ignore[index]  # (B set: _B_rows is)
            lb, ub = B[0], B[1]
        else:
            lb, ub = kernel.box(q, h, B, qdot_prev)
        if z is not None:
            self.Z[i], self.preferred = z, True
        elif self.preferred:  # (a block's rows are zero until one has a preferred rate)
            self.Z[i] = 0.0
        try:
            result = kernel.solve(J, xi, lb, ub, z=z, check_bounds=not self.bounds_later,
                                  same_matrices=twin)
            x, t, why = result.x, result.solve_time, None
            if kernel.preserve_direction:  # (S stays 1 otherwise)
                self.S[i] = result.extras["scale"]
        except SolverError as err:
            sol = kernel.fall_back(J, xi, lb, ub, err, z)
            x, t, why = sol.qdot, sol.solve_time, sol.fallback
            self.S[i] = sol.scale  # (1 without preserve_direction)
        self.X[i], self.T[i], self.tags[i] = x, t, tag
        self.fallback.append(why)
        self.count = i + 1
        if out is None:
            out = np.array(x)
        else:
            out[...] = x
        return out

    def row_J(self) -> np.ndarray:
        """The next row's Jacobian buffer (m×n): a Jacobian written into it is not copied."""
        return self._J_rows[self.count]

    def check(self) -> tuple[Solutions, Check | None]:
        """The waiting rows as :class:`Solutions`, cross-checked together by the kernel
        (:meth:`~qprr.kernel.Kernel.check`; the Check is None with policy "off"). The rows stay
        until :meth:`clear`."""
        c = self.count
        LB, UB = (None, None) if self.B is None else (self.B[:c, 0].copy(), self.B[:c, 1].copy())
        fallback = tuple(self.fallback) if any(self.fallback) else None
        sols, chk = self.kernel.check(self.J[:c], self.xi[:c], self.X[:c].copy(), LB, UB,
                                      self.T[:c].copy(), fallback=fallback,
                                      scale=self.S[:c].copy(),
                                      Z=self.Z[:c].copy() if self.preferred else None)
        if chk is not None and self.bounds_later and c:
            assert LB is not None and UB is not None  # (B is set: bounds_later)
            X = sols.qdot
            beyond = beyond_box(X, LB, UB)
            for i in np.flatnonzero(np.logical_or.reduce(beyond, axis=1)).tolist():
                chk.problems[i] = f"{BEYOND} ({beyond_message(X[i], LB[i], UB[i], beyond[i])})"
        return sols, chk

    def clear(self) -> None:
        """Empty the block."""
        self.count = 0
        self.fallback = []
        if self.preferred:  # the rows without a preferred rate have z = 0
            self.Z[...] = 0.0
        self.preferred = False

    def flush(self) -> tuple[Solutions, np.ndarray, int | None]:
        """Cross-check the waiting rows (:meth:`check`) and empty the block.

        Returns:
            ``(solutions, tags, failing)``: the checked rows before the first one that fails its
            check, their tags, and that row's tag (None when every row passed; with policy
            "off" every row passes).
        """
        sols, chk = self.check()
        tags = self.tags[:self.count].copy()
        self.clear()
        bad = None if chk is None else chk.failed()
        if bad is None or not bad.size:
            return sols, tags, None
        i = int(bad[0])
        return sols.head(i), tags[:i], int(tags[i])


__all__ = ["BEYOND", "DeferredChecks"]
