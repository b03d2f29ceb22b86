r"""Strict task priority: :func:`solve_priority` and the :class:`Hierarchy` it runs.

Tasks (J_k, ξ_k), highest priority first, are solved as the standard hierarchy of QPs: level k
minimises ‖J_kθ̇ − ξ_k‖² (plus the variant's damping) subject to the box and to every higher
level keeping its own optimum, J_jθ̇ = J_jθ̇*_j for j < k. Each level is one
:class:`~qprr.priority.level.Level` QP through the step kernel (:class:`qprr.kernel.Kernel`):
the same backend layer, bound check, active-set cross-check and failure policy as
:func:`qprr.solve`. What is checked:

* every level against the closed form of its own QP, given the optimum of the levels above it:
  the null-space step of the recursion when no bound is active, else the kernel's KKT
  certificate (the active joints fixed at their bounds, the others' stationarity with the
  multipliers of the hierarchy's rows, and the multipliers' signs);
* the whole answer, when no bound is active at any level, against the recursive closed form
  (Siciliano & Slotine 1991, :func:`~qprr.priority.level.recursive_closed_form`), computed
  from scratch with its projectors.

For Moore–Penrose and Weighted a level is first posed in least-norm form (its reachable task
rows met exactly, ‖θ̇‖_W least); when the box makes that infeasible, in least-squares form
(ρ = 0), whose θ̇ is unique only in J_kθ̇; if the last level needed it, a final least-norm pass
min ½θ̇ᵀWθ̇ s.t. every level kept picks θ̇ (``PrioritySolution.tie_break``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qprr.backends import Backend, resolve
from qprr.constraints import Constraint
from qprr.cross_check import ATOL, report
from qprr.errors import CrossCheckError, InfeasibleError, InputError
from qprr.kernel import Kernel, as_constraints
from qprr.priority.level import PRIORITY_RCOND, Level, rank_cut, recursive_closed_form
from qprr.solution import Solution
from qprr.solve import check_jacobian, check_tolerance, check_variant
from qprr.validation import (
    CROSS_CHECK_POLICIES,
    check_choice,
    check_positive,
    check_scalar,
    check_vector,
    finite_array,
)
from qprr.variants import DampedWeighted, MoorePenrose, Variant, Weighted

Tasks = list[tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class PrioritySolution:
    """A checked solution of a task hierarchy.

    Attributes:
        qdot: Joint rates (n,).
        residuals: ‖J_kθ̇ − ξ_k‖ per level, highest priority first (L,).
        closed_form: With no bound active at any level, the recursive closed form (Siciliano &
            Slotine) it was compared with; otherwise the last QP's certified reference (its
            closed form with the active joints fixed at their bounds). None with the
            cross-check off.
        deviation: The largest deviation of the levels from their references (and, with no
            bound active, of θ̇ from the recursive closed form); nan with the cross-check off.
        tolerance: The absolute tolerance that deviation was checked against.
        active: Joints at a bound in the answer (n,).
        solver: Name of the backend.
        levels: Each level's checked :class:`~qprr.solution.Solution` (its ``qdot`` is the
            level's θ̇*_k, its ``residual`` ‖J_kθ̇*_k − ξ_k‖).
        forms: Each level's form: ``"eq"`` (least norm, the reachable task rows met), ``"ls"``
            (least squares) or ``"fixed"`` (nothing left to move: the higher levels fix θ̇, or
            J_k has no direction left).
        tie_break: The final least-norm pass (undamped variants whose last level needed the
            least-squares form), else None.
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
    tie_break: Solution | None = None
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


def check_priority_variant(variant: Any) -> Variant:
    """A variant the hierarchy can pose (Moore–Penrose, Weighted, Damped, DampedWeighted and
    their subclasses), else InputError."""
    variant = check_variant(variant)
    if not isinstance(variant, (Weighted, DampedWeighted)):
        raise InputError("variant", f"solve_priority poses levels for MoorePenrose, Weighted, "
                                    f"Damped and DampedWeighted (and their subclasses), not "
                                    f"{type(variant).__name__}.")
    return variant


def check_tasks(tasks: Any, n: int | None = None) -> Tasks:
    """``tasks`` as a list of checked (J_k, ξ_k): J_k finite (m_k×n), ξ_k finite (m_k,), one n."""
    if isinstance(tasks, np.ndarray) or not isinstance(tasks, (list, tuple)) or not tasks:
        raise InputError("tasks", "expected a non-empty list of (J_k, xi_k) pairs, highest "
                                  f"priority first, got {type(tasks).__name__}.")
    out: Tasks = []
    for k, task in enumerate(tasks):
        if not isinstance(task, (list, tuple)) or len(task) != 2:
            raise InputError("tasks", f"tasks[{k}] is not a (J, xi) pair: {task!r}.")
        J = check_jacobian(task[0], f"tasks[{k}] J")
        if n is None:
            n = J.shape[1]
        if J.shape[1] != n:
            raise InputError("tasks", f"tasks[{k}] J has {J.shape[1]} columns, the first "
                                      f"task's {n}: every level acts on the same joints.")
        xi = finite_array(task[1], f"tasks[{k}] xi", shape=(J.shape[0],), bounded=True)
        out.append((J, xi))
    return out


class Hierarchy:
    """The levels of a task hierarchy through the step kernel, set up once (variant, limits,
    backend) for many solves (:func:`solve_priority`, :func:`qprr.resolved_rate_priority`).

    Args:
        variant: Moore–Penrose, Weighted, Damped or DampedWeighted.
        constraints: Constraints on θ̇ (the box of every level).
        solver: The backend (kept: a native one keeps its model between calls).
        n: Number of joints.
        cross_check: ``"raise"``, ``"warn"`` or ``"off"``.
        tolerance: Relative cross-check tolerance (None: the backend's).
        fallback: The kernel's failure policy.
        rcond: Rank tolerance of the hierarchy, relative to σ_max(J_k) (None: the variant's
            ``rcond``, else :data:`~qprr.priority.level.PRIORITY_RCOND`).
    """

    def __init__(self, variant: Variant, constraints: list[Constraint], solver: Backend, n: int,
                 *, cross_check: str = "raise", tolerance: float | None = None,
                 fallback: bool = True, rcond: float | None = None) -> None:
        self.variant, self.constraints, self.backend, self.n = variant, constraints, solver, n
        self.policy, self.tolerance, self.fallback = cross_check, tolerance, fallback
        self.rcond = float(getattr(variant, "rcond", PRIORITY_RCOND)) if rcond is None \
            else rcond
        self.undamped = isinstance(variant, Weighted)
        # the least-squares form of an undamped level: the same W, ρ = 0
        self._ls_base: Variant = DampedWeighted(
            W=variant.W if variant.has_joint_weight() else None,  # type: ignore[attr-defined]
            rho=0.0) if self.undamped else variant
        self.box_kernel = self._kernel(variant)

    def _kernel(self, variant: Variant) -> Kernel:
        return Kernel(variant, self.constraints, self.backend, self.n, cross_check=self.policy,
                      tolerance=self.tolerance, fallback=self.fallback)

    def box(self, q: np.ndarray | None, dt: float | None
            ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The box of every level at (q, dt) (:meth:`qprr.kernel.Kernel.box`)."""
        return self.box_kernel.box(q, dt)

    def solve(self, tasks: Tasks, lb: np.ndarray | None, ub: np.ndarray | None
              ) -> PrioritySolution:
        """The hierarchy of checked tasks within the box lb ≤ θ̇ ≤ ub (module docstring)."""
        n = self.n
        A, b = np.zeros((0, n)), np.zeros(0)
        N = np.eye(n)  # orthonormal basis of null(A)
        x = np.zeros(n) if lb is None or ub is None else np.clip(0.0, lb, ub)
        levels: list[Solution] = []
        forms: list[str] = []
        for J, xi in tasks:
            M = J @ N
            U, s, Vt = np.linalg.svd(M) if M.size else (None, np.zeros(0), np.eye(0))
            r = rank_cut(s, J, self.rcond)
            if r == 0:  # nothing left to move: J_kθ̇ is what the levels above made it
                sol, form = self._fixed(J, xi, A, b, x, lb, ub), "fixed"
            else:
                assert U is not None
                sol, form = self._level(J, xi, A, b, U[:, :r].T, lb, ub)
            levels.append(sol)
            forms.append(form)
            x = sol.qdot if lb is None or ub is None else np.clip(sol.qdot, lb, ub)
            rows = (N @ Vt[:r].T).T  # the directions of J_k this level fixes, ⊥ A
            A = np.vstack([A, rows])
            b = A @ x
            N = N @ Vt[r:].T
        tie = None
        if self.undamped and forms[-1] == "ls" and N.shape[1]:
            tie = self._kernel(self.variant).solve_checked(A, b, lb, ub)
            x = tie.qdot
        return self._result(tasks, x, levels, forms, tie, lb, ub)

    def _level(self, J: np.ndarray, xi: np.ndarray, A: np.ndarray, b: np.ndarray,
               Ur: np.ndarray, lb: np.ndarray | None, ub: np.ndarray | None
               ) -> tuple[Solution, str]:
        """Level k through the kernel: the least-norm form first for an undamped variant, the
        least-squares form when the box makes that infeasible (or for a damped variant)."""
        if self.undamped:
            try:
                return self._kernel(Level(self.variant, A, b, Ur, self.rcond)).solve_checked(
                    J, xi, lb, ub), "eq"
            except InfeasibleError:
                pass
        return self._kernel(Level(self._ls_base, A, b, None, self.rcond)).solve_checked(
            J, xi, lb, ub), "ls"

    def _fixed(self, J: np.ndarray, xi: np.ndarray, A: np.ndarray, b: np.ndarray,
               x: np.ndarray, lb: np.ndarray | None, ub: np.ndarray | None) -> Solution:
        """A level that cannot move θ̇: the answer above, checked as this level's (no solve)."""
        kernel = self._kernel(Level(self._ls_base, A, b, None, self.rcond))
        return kernel.check(J[None], xi[None], x[None], None if lb is None else lb[None],
                            None if ub is None else ub[None], np.zeros(1))[0][0]

    def _result(self, tasks: Tasks, x: np.ndarray, levels: list[Solution], forms: list[str],
                tie: Solution | None, lb: np.ndarray | None, ub: np.ndarray | None
                ) -> PrioritySolution:
        checked = levels + ([] if tie is None else [tie])
        last = checked[-1]
        residuals = np.array([float(np.linalg.norm(J @ x - xi)) for J, xi in tasks])
        fallback = next((s.fallback for s in checked if s.fallback is not None), None)
        closed, deviation, tolerance = last.closed_form, 0.0, 0.0
        if self.policy != "off":
            worst = max(checked, key=lambda s: s.deviation - s.tolerance)
            deviation, tolerance = worst.deviation, worst.tolerance
            if not any(s.n_active for s in checked):  # the whole recursion, from scratch
                closed = recursive_closed_form(tasks, self.variant, self.rcond)
                dev = float(np.abs(x - closed).max())
                tol = self._tolerance(tasks, closed)
                if dev - tol > deviation - tolerance:
                    deviation, tolerance = dev, tol
                if dev > tol:
                    report(CrossCheckError(dev, tol, last.solver, "the hierarchy's answer "
                                           "differs from the recursive closed form"),
                           self.policy)
        else:
            deviation = tolerance = float("nan")
        return PrioritySolution(x, residuals, closed, deviation, tolerance, last.active,
                                last.solver, tuple(levels), tuple(forms), tie,
                                sum(s.solve_time for s in checked), fallback, lb, ub)

    def _tolerance(self, tasks: Tasks, closed: np.ndarray) -> float:
        """tol·‖θ̇_closed‖∞ + ATOL·(rate scale), the levels' tolerance rule, at L times the
        relative tolerance (each level adds its round-off)."""
        tol = self.backend.tolerance if self.tolerance is None else self.tolerance
        scale = max(float(np.abs(xi).max(initial=0.0)) / max(float(np.abs(J).max()), 1e-300)
                    for J, xi in tasks)
        return len(tasks) * tol * float(np.abs(closed).max(initial=0.0)) + ATOL * scale


def solve_priority(
    tasks: Any,
    variant: Variant | None = None,
    *,
    limits: Any = None,
    q: ArrayLike | None = None,
    dt: float | None = None,
    solver: str | Backend | None = None,
    cross_check: str = "raise",
    tolerance: float | None = None,
    fallback: bool = True,
    rcond: float | None = None,
) -> PrioritySolution:
    r"""Joint rates of a strict task hierarchy, each level a checked QP.

    Level k minimises ‖J_kθ̇ − ξ_k‖² (+ ρ²‖θ̇‖²_W for the damped variants) subject to the box
    and to J_jθ̇ = J_jθ̇*_j for every j < k; without bounds the answer is the recursive closed
    form θ̇_k = θ̇_{k−1} + (J_kP_{k−1})^†(ξ_k − J_kθ̇_{k−1}),
    P_k = P_{k−1} − (J_kP_{k−1})^+(J_kP_{k−1}) (Siciliano & Slotine 1991), with the variant's
    (damped) inverse in each update and exact projectors. See the module docstring for what is
    checked.

    Args:
        tasks: ``[(J_1, ξ_1), (J_2, ξ_2), …]``, highest priority first; J_k (m_k×n) body or
            spatial (every level in one frame, ξ_k in it, rows (v, ω) for twists), any rows.
        variant: ``qprr.MoorePenrose()`` (default), ``Weighted``, ``Damped`` or
            ``DampedWeighted`` (subclasses with their own ``damping(J)`` too).
        limits: Optional joint limits (a :class:`~qprr.limits.JointLimits` or constraints):
            the box of every level.
        q: Configuration (n,), needed with position limits.
        dt: Step (s), needed with position limits.
        solver: Backend name, :class:`~qprr.backends.Backend`, or None (daqp).
        cross_check: ``"raise"`` (default), ``"warn"`` or ``"off"``.
        tolerance: Relative cross-check tolerance, as in :func:`qprr.solve`.
        fallback: The failure policy of :func:`qprr.solve`, level by level.
        rcond: Rank tolerance relative to σ_max(J_k): a direction of J_k whose singular value
            in J_kP_{k−1} is below it is neither pursued nor kept (None: the variant's rcond,
            1e-6 for Moore–Penrose and Weighted; 1e-9 for the damped variants).

    Returns:
        The checked :class:`PrioritySolution`.

    Raises:
        InputError: Malformed tasks, variant, limits, q, dt or options.
        InfeasibleError: q outside its limits.
        SolverError: A level the backend and the fallbacks could not solve (a least-squares
            level with ρ = 0 is only positive semidefinite: quadprog refuses it).
        CrossCheckError: A level, or the whole answer, disagrees with its closed form.
    """
    variant = check_priority_variant(MoorePenrose() if variant is None else variant)
    tasks = check_tasks(tasks)
    n = tasks[0][0].shape[1]
    check_choice(cross_check, CROSS_CHECK_POLICIES, "cross_check")
    tolerance = check_tolerance(tolerance)
    if rcond is not None:
        rcond = check_scalar(rcond, "rcond", low=0.0, high=1.0)
    if dt is not None:
        dt = check_positive(dt, "dt", "s")
    q_arr = None if q is None else check_vector(q, n, "q")
    variant.joint_weight(n)
    if isinstance(variant, DampedWeighted):
        for J, _ in tasks:
            variant.validate(J)
    hierarchy = Hierarchy(variant, as_constraints(limits, n), resolve(solver), n,
                          cross_check=cross_check, tolerance=tolerance, fallback=bool(fallback),
                          rcond=rcond)
    lb, ub = hierarchy.box(q_arr, dt)
    return hierarchy.solve(tasks, lb, ub)


__all__ = ["Hierarchy", "PrioritySolution", "check_priority_variant", "check_tasks",
           "solve_priority"]
