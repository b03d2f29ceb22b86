"""What a solve returns: one checked :class:`Solution`, or K as arrays (:class:`Solutions`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np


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
        fallback: None when ``solver`` was the backend asked; else why that one's answer was
            not taken (its error), the answer coming from the exact backend ``solver``.
        rho: The damping ρ of the objective at this J: 0.0 for MoorePenrose and Weighted, the
            constant for Damped/DampedWeighted, ρ(J) for AdaptiveDamped (0.0 where σ_min is
            at or above its threshold).
        scale: α of ``preserve_direction=True`` (Jθ̇ = αξ, the largest α ∈ [0, 1] the bounds
            allow); 1.0 otherwise.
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
    fallback: str | None = None
    rho: float = 0.0
    scale: float = 1.0

    def __repr__(self) -> str:
        return (f"Solution(n={self.qdot.size}, solver={self.solver!r}, "
                f"deviation={self.deviation:.1e}, n_active={self.n_active}, "
                f"fallback={self.fallback!r})")

    @property
    def n_active(self) -> int:
        """Number of joints at a bound."""
        return int(np.count_nonzero(self.active))


@dataclass(frozen=True)
class Solutions:
    """K checked solutions as arrays, one row per solve (``solutions[k]`` gives the k-th as a
    :class:`~qprr.solve.Solution`).

    Attributes:
        qdot: Joint rates (K×n).
        closed_form: The closed forms they were compared with (K×n); None with the
            cross-check off.
        deviation: max |θ̇ − closed form| per row (K,); nan with the cross-check off.
        tolerance: The absolute tolerance of each row (K,).
        active: Joints at a bound (K×n, bool).
        residual: ‖Jθ̇ − ξ‖ per row (K,).
        solve_time: Seconds in the backend per row (K,).
        solver: Name of the backend.
        lb, ub: The boxes (K×n), or None without limits.
        fallback: Per row, None or why the asked backend's answer was not taken (see
            :attr:`Solution.fallback`); None when no row needed a fallback.
        rho: The damping ρ per row (K,), see :attr:`Solution.rho` (zeros when not given).
        scale: α per row (K,), see :attr:`Solution.scale` (ones when not given).
    """

    qdot: np.ndarray
    closed_form: np.ndarray | None
    deviation: np.ndarray
    tolerance: np.ndarray
    active: np.ndarray
    residual: np.ndarray
    solve_time: np.ndarray
    solver: str
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    fallback: tuple[str | None, ...] | None = None
    rho: np.ndarray = None  # type: ignore[assignment]  # None: zeros (set in __post_init__)
    scale: np.ndarray = None  # type: ignore[assignment]  # None: ones

    def __post_init__(self) -> None:
        K = self.qdot.shape[0]
        if self.rho is None:
            object.__setattr__(self, "rho", np.zeros(K))
        if self.scale is None:
            object.__setattr__(self, "scale", np.ones(K))

    def __repr__(self) -> str:
        return (f"Solutions(K={len(self)}, n={self.qdot.shape[1]}, solver={self.solver!r}, "
                f"max deviation={np.nanmax(self.deviation, initial=0.0):.1e})")

    def __len__(self) -> int:
        return int(self.qdot.shape[0])

    @property
    def n_active(self) -> np.ndarray:
        """Number of joints at a bound, per row (K,)."""
        return cast(np.ndarray, self.active.sum(axis=1))

    def __getitem__(self, k: int) -> Solution:
        # (positional arguments: a one-problem solve builds one Solution per call, and keyword
        # arguments cost about as much again as the construction itself)
        return Solution(
            self.qdot[k], None if self.closed_form is None else self.closed_form[k],
            float(self.deviation[k]), float(self.tolerance[k]), self.active[k],
            float(self.residual[k]), self.solver, float(self.solve_time[k]),
            None if self.lb is None else self.lb[k], None if self.ub is None else self.ub[k],
            None if self.fallback is None else self.fallback[k], float(self.rho[k]),
            float(self.scale[k]))

    @staticmethod
    def of(sol: Solution) -> Solutions:
        """One Solution as a Solutions of one row."""
        def row(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else np.asarray(a)[None]

        return Solutions(sol.qdot[None], row(sol.closed_form), np.array([sol.deviation]),
                         np.array([sol.tolerance]), sol.active[None], np.array([sol.residual]),
                         np.array([sol.solve_time]), sol.solver, row(sol.lb), row(sol.ub),
                         (sol.fallback,), np.array([sol.rho]), np.array([sol.scale]))

    @staticmethod
    def concatenate(parts: list[Solutions]) -> Solutions:
        """The rows of several Solutions (of one solver) one after the other."""
        if len(parts) == 1:
            return parts[0]

        def cat(name: str) -> np.ndarray | None:
            if getattr(parts[0], name) is None:
                return None
            return np.concatenate([getattr(p, name) for p in parts])

        def req(name: str) -> np.ndarray:  # a field that is never None
            return np.concatenate([getattr(p, name) for p in parts])

        fallback = None
        if any(p.fallback is not None for p in parts):
            fallback = tuple(f for p in parts
                             for f in (p.fallback if p.fallback is not None else (None,) * len(p)))
        return Solutions(req("qdot"), cat("closed_form"), req("deviation"), req("tolerance"),
                         req("active"), req("residual"), req("solve_time"), parts[0].solver,
                         cat("lb"), cat("ub"), fallback, req("rho"), req("scale"))

    def head(self, k: int) -> Solutions:
        """The first k rows."""
        def cut(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[:k]

        return Solutions(self.qdot[:k], cut(self.closed_form), self.deviation[:k],
                         self.tolerance[:k], self.active[:k], self.residual[:k],
                         self.solve_time[:k], self.solver, cut(self.lb), cut(self.ub),
                         None if self.fallback is None else self.fallback[:k], self.rho[:k],
                         self.scale[:k])


__all__ = ["Solution", "Solutions"]
