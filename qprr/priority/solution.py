"""What :func:`qprr.solve_priority` returns: :class:`PrioritySolution`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qprr.solution import Solution


@dataclass(frozen=True)
class PrioritySolution:
    """A checked solution of a task hierarchy.

    Attributes:
        qdot: Joint rates (n,).
        residuals: ‖J_kθ̇ − ξ_k‖ per level, highest priority first (L,).
        closed_form: With no bound active at any level, the recursive closed form (Siciliano &
            Slotine) it was compared with; otherwise the last level's reference: its own closed
            form when none of its bounds is active, None when its KKT conditions were checked
            instead (:func:`~qprr.priority.check.level_check`). None with the cross-check off.
        deviation: With no bound active at any level, max |θ̇ − closed form| (the recursion);
            otherwise that of the level with the least margin to its tolerance (its closed
            form's deviation, or its KKT stationarity residual: see
            :func:`~qprr.priority.check.level_check`); nan with the cross-check off.
        tolerance: The absolute tolerance that deviation was checked against.
        active: Joints at a bound in the answer (n,).
        solver: Name of the backend.
        levels: Each level's checked :class:`~qprr.solution.Solution` (its ``qdot`` is the
            level's θ̇*_k, its ``residual`` ‖J_kθ̇*_k − ξ_k‖, its ``closed_form`` None where
            its KKT conditions were checked).
        forms: Each level's form: ``"eq"`` (least norm, the reachable task rows met), ``"ls"``
            (least squares) or ``"fixed"`` (nothing left to move: the higher levels fix θ̇, or
            J_k has no direction left).
        solve_time: Seconds in the backend over all levels.
        fallback: Why a level's answer came from a fallback backend, or None.
        lb, ub: The box (None without limits).
    """

    qdot: np.ndarray
    residuals: np.ndarray
    closed_form: np.ndarray | None
    deviation: float
    tolerance: float
    active: np.ndarray
    solver: str
    levels: tuple[Solution, ...]
    forms: tuple[str, ...]
    solve_time: float = 0.0
    fallback: str | None = None
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None

    def __repr__(self) -> str:
        res = ", ".join(f"{r:.2e}" for r in self.residuals)
        return (f"PrioritySolution(levels={len(self.levels)}, n={self.qdot.size}, "
                f"solver={self.solver!r}, residuals=[{res}], deviation={self.deviation:.1e}, "
                f"n_active={self.n_active})")

    @property
    def n_active(self) -> int:
        """Number of joints at a bound."""
        return int(np.count_nonzero(self.active))


__all__ = ["PrioritySolution"]
