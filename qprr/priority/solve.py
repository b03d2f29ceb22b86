r"""Strict task priority: :func:`solve_priority` and the :class:`Hierarchy` it runs.

Tasks (J_k, ξ_k), highest priority first, are solved as the standard hierarchy of QPs: level k
minimises ‖J_kθ̇ − ξ_k‖² (plus the variant's damping) subject to the box and to every higher
level keeping its own optimum, J_jθ̇ = J_jθ̇*_j for j < k. Each level is one
:class:`~qprr.priority.level.Level` QP (its rows added through
:meth:`qprr.variants.QP.with_rows`) through the step kernel's backend layer
(:meth:`qprr.kernel.Kernel.solve_checked`: the backend call, the explicit bound check, the
infeasibility test and the failure policy of :func:`qprr.solve`).

Forms. Damped variants: the least-squares form (strictly convex). Moore–Penrose and Weighted:
the least-norm form min ½θ̇ᵀWθ̇ s.t. the rows above and the level's reachable task rows met
exactly; when the box makes that infeasible, the least-squares form with ρ = 0 (positive
semidefinite, solved on DAQP's proximal-point iterations whatever the backend,
:data:`PSD_SETTINGS`) gives the
optimal task value t* = J_kθ̇* (unique), and the least-norm form meeting t* gives θ̇*_k. Each
level's answer is thus the W-least-norm point of its optimal set, and the hierarchy's answer is
unique.

What is checked (:func:`level_check`, with the kernel's cross-check policy and tolerances):

* every level, given the levels above: with no bound active, against the closed form of its
  QP (:meth:`Level.closed_form <qprr.priority.level.Level.closed_form>`, the null-space step
  of the recursion); with bounds active, its KKT conditions — stationarity with free
  multipliers for the rows and sign-constrained ones for the active bounds, found by bounded
  least squares, so that they need not be unique (the rows above and the bounds they left
  active are often degenerate together, where the kernel's active-set certificate cannot
  decide); an undamped level the box blocked, also the least-squares level's own KKT
  conditions at the answer;
* the whole answer, when no bound is active at any level, against the recursive closed form
  (Siciliano & Slotine 1991, :func:`~qprr.priority.level.recursive_closed_form`), computed
  from scratch with its projectors.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qprr.backends import Backend, backend, resolve
from qprr.constraints import Constraint
from qprr.cross_check import ATOL, active_mask, report
from qprr.errors import CrossCheckError, InfeasibleError, InputError, SolverError
from qprr.kernel import Kernel, as_constraints
from qprr.priority.check import level_check
from qprr.priority.level import (
    PRIORITY_RCOND,
    Level,
    damping_of,
    rank_cut,
    recursive_closed_form,
)
from qprr.priority.solution import PrioritySolution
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

#: DAQP's settings for the positive semidefinite least-squares stage of an undamped level:
#: DAQP needs its proximal-point iterations (eps_prox > 0) for a singular Hessian, and they are
#: run to eta_prox (quadprog refuses a singular Hessian: daqp takes the stage for it too).
PSD_SETTINGS: dict[str, Any] = {"primal_tol": 1e-12, "eps_prox": 1.0, "eta_prox": 1e-13,
                                "time_limit": 1.0}

#: Relative widening of the box for a level an exact backend refused although it is feasible
#: by construction (the answer is clipped back into the box; the rows move by at most this);
#: an iterative backend's box is widened by its own tolerance.
WIDEN = 1e-11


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
        W = variant.W if variant.has_joint_weight() else None  # type: ignore[attr-defined]
        # An undamped level (and a damped variant's level where its ρ(J_k) is 0, as
        # AdaptiveDamped's away from singularities): the least-norm form on the same W, and the
        # least-squares form with ρ = 0 (and the variant's task weight)
        self._eq_base: Variant = variant if self.undamped else (
            MoorePenrose() if W is None else Weighted(W=W))
        self._ls_base: Variant = DampedWeighted(
            W=W, rho=0.0, Wx=None if self.undamped else variant.Wx)  # type: ignore[attr-defined]
        self.box_kernel = Kernel(variant, constraints, solver, n)
        self._blocked: dict[int, bool] = {}  # undamped levels the box blocked at the last call
        self._psd = solver
        try:
            self._psd = backend("daqp", PSD_SETTINGS)
        except SolverError:  # daqp missing: the backend's own (quadprog then refuses it)
            pass

    @property
    def tol(self) -> float:
        """The relative tolerance in force."""
        return self.backend.tolerance if self.tolerance is None else self.tolerance

    def box(self, q: np.ndarray | None, dt: float | None, qdot_prev: np.ndarray | None = None
            ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The box of every level at (q, dt) and θ̇_prev (:meth:`qprr.kernel.Kernel.box`)."""
        return self.box_kernel.box(q, dt, qdot_prev=qdot_prev)

    def solve(self, tasks: Tasks, lb: np.ndarray | None, ub: np.ndarray | None
              ) -> PrioritySolution:
        """The hierarchy of checked tasks within the box lb ≤ θ̇ ≤ ub (module docstring)."""
        n = self.n
        A = np.zeros((0, n))  # orthonormal rows the levels above fix
        N = np.eye(n)  # orthonormal basis of null(A)
        x = np.zeros(n) if lb is None or ub is None else np.clip(0.0, lb, ub)
        levels: list[Solution] = []
        forms: list[str] = []
        for J, xi in tasks:
            M = J @ N
            U, s, Vt = np.linalg.svd(M) if M.size else (None, np.zeros(0), np.eye(0))
            r = rank_cut(s, J, self.rcond)
            if r == 0:  # nothing left to move: J_kθ̇ is what the levels above made it
                sol, form = self._check(None, J, xi, xi, x, lb, ub, 0.0, None, "-"), "fixed"
            else:
                assert U is not None
                sol, form = self._level(J, xi, A, A @ x, U[:, :r].T, lb, ub, len(levels))
            levels.append(sol)
            forms.append(form)
            x = sol.qdot if lb is None or ub is None else np.clip(sol.qdot, lb, ub)
            rows = (N @ Vt[:r].T).T  # the directions of J_k this level fixes, ⊥ A
            A = np.vstack([A, rows])
            N = N @ Vt[r:].T
        return self._result(tasks, x, levels, forms, lb, ub)

    def _level(self, J: np.ndarray, xi: np.ndarray, A: np.ndarray, b: np.ndarray,
               Ur: np.ndarray, lb: np.ndarray | None, ub: np.ndarray | None, k: int = 0
               ) -> tuple[Solution, str]:
        """Level k through the kernel (module docstring: the forms and what is checked). An
        undamped level the box blocked at the previous call (along a trajectory, the next
        step's box usually blocks it too) goes straight to the least-squares stage, which
        gives the least-norm form's answer as well when nothing blocks it: t* then meets the
        reachable rows."""
        if not self.undamped and damping_of(self.variant, J) > 0.0:
            return self._run(Level(self.variant, A, b, None, self.rcond), J, xi, lb, ub), "ls"
        eq = Level(self._eq_base, A, b, Ur, self.rcond)
        if not self._blocked.get(k, False):
            try:
                return self._run(eq, J, xi, lb, ub, constructed=False), "eq"
            except InfeasibleError:
                self._blocked[k] = True
        ls = Level(self._ls_base, A, b, None, self.rcond)
        x = self._semidefinite(ls, J, xi, lb, ub).qdot
        t = J @ (x if lb is None or ub is None else np.clip(x, lb, ub))  # t* = J_kθ̇*, unique
        gap = float(np.abs(Ur @ (t - xi)).max())
        if gap <= self.tol * max(1.0, float(np.abs(xi).max())):
            self._blocked[k] = False  # nothing blocks it: the least-norm form next time
        return self._run(eq, J, t, lb, ub, ls, xi), "ls"

    def _semidefinite(self, ls: Level, J: np.ndarray, xi: np.ndarray, lb: np.ndarray | None,
                      ub: np.ndarray | None) -> Solution:
        """The positive semidefinite least-squares stage, on daqp with :data:`PSD_SETTINGS`
        whatever the backend: quadprog refuses a singular Hessian, and an iterative backend's
        t* (accurate to its tolerance only) would leave the least-norm stage that meets it
        infeasible by as much. The stage decides t* only: θ̇*_k comes from the least-norm QP,
        on the backend."""
        return self._backend(ls, J, xi, lb, ub, self._psd)

    def _backend(self, level: Level, J: np.ndarray, xi: np.ndarray, lb: np.ndarray | None,
                 ub: np.ndarray | None, solver: Backend | None = None,
                 constructed: bool = True) -> Solution:
        """The level's QP through the kernel: its backend call, bound check and failure policy
        (the kernel's cross-check off: :func:`level_check` is the levels' certificate). Every
        QP here but an undamped level's first, least-norm attempt at ξ_k (``constructed``
        False) is feasible by construction: the answer above lies in the box and meets the
        rows, and a blocked level's t* is met by the least-squares stage's answer."""
        kernel = Kernel(level, self.constraints, self.backend if solver is None else solver,
                        self.n, cross_check="off", fallback=self.fallback)
        try:
            return kernel.solve_checked(J, xi, lb, ub)
        except (SolverError, InfeasibleError) as err:
            if lb is None or ub is None or (isinstance(err, InfeasibleError)
                                            and not constructed):
                raise
        # The rows above (and a blocked level's t*) and the bounds they left active are often
        # dependent (a face of the box, a single point): a solver may then call the problem,
        # feasible by construction, infeasible on round-off. Once more with the box widened by
        # WIDEN, then clipped.
        widen = WIDEN if kernel.backend.exact else kernel.tol  # an iterative one: its accuracy
        pad = widen * np.maximum(1.0, np.maximum(np.abs(lb), np.abs(ub)))
        sol = kernel.solve_checked(J, xi, lb - pad, ub + pad)
        return replace(sol, qdot=np.clip(sol.qdot, lb, ub), lb=lb, ub=ub)

    def _run(self, level: Level, J: np.ndarray, xi: np.ndarray, lb: np.ndarray | None,
             ub: np.ndarray | None, ls: Level | None = None,
             xi_task: np.ndarray | None = None, constructed: bool = True) -> Solution:
        """Solve one level's QP at ξ and check it; with ``ls`` (the least-squares form of the
        level, at the task's own ``xi_task``) that form's KKT conditions are checked too."""
        raw = self._backend(level, J, xi, lb, ub, constructed=constructed)
        return self._check(level, J, xi, xi if xi_task is None else xi_task, raw.qdot, lb, ub,
                           raw.solve_time, raw.fallback, raw.solver, ls)

    def _check(self, level: Level | None, J: np.ndarray, xi: np.ndarray, xi_task: np.ndarray,
               x: np.ndarray, lb: np.ndarray | None, ub: np.ndarray | None, seconds: float,
               fallback: str | None, solver: str, ls: Level | None = None) -> Solution:
        """The level's :class:`~qprr.solution.Solution`, checked (policy permitting)."""
        residual = float(np.linalg.norm(J @ x - xi_task))
        active = active_mask(x, lb, ub, self.tol)
        if self.policy == "off" or level is None:
            nan = float("nan") if self.policy == "off" else 0.0
            return Solution(x, None if self.policy == "off" else x, nan, nan, active, residual,
                            solver, seconds, lb, ub, fallback)
        ref, dev, tol, problem = level_check(level, J, xi, x, lb, ub, self.tol)
        if ls is not None and not problem:
            _, dev_ls, tol_ls, problem = level_check(ls, J, xi_task, x, lb, ub, self.tol,
                                                     kkt=True)
            if dev_ls - tol_ls > dev - tol:
                dev, tol = dev_ls, tol_ls
        if problem or dev > tol:
            report(CrossCheckError(dev, tol, solver, problem or "a level of the hierarchy"),
                   self.policy)
        return Solution(x, ref, dev, tol, active, residual, solver, seconds, lb, ub, fallback)

    def _result(self, tasks: Tasks, x: np.ndarray, levels: list[Solution], forms: list[str],
                lb: np.ndarray | None, ub: np.ndarray | None) -> PrioritySolution:
        last = levels[-1]
        residuals = np.array([float(np.linalg.norm(J @ x - xi)) for J, xi in tasks])
        fallback = next((s.fallback for s in levels if s.fallback is not None), None)
        closed, deviation, tolerance = last.closed_form, float("nan"), float("nan")
        solver = next((s.solver for s in reversed(levels) if s.solver != "-"),
                      self.backend.name)
        if self.policy != "off":
            worst = max(levels, key=lambda s: s.deviation - s.tolerance)
            deviation, tolerance = worst.deviation, worst.tolerance
            if not any(s.n_active for s in levels):  # the whole recursion, from scratch
                closed = recursive_closed_form(tasks, self.variant, self.rcond)
                dev = float(np.abs(x - closed).max())
                tol = self._tolerance(tasks, closed)
                deviation, tolerance = dev, tol
                if dev > tol:
                    report(CrossCheckError(dev, tol, solver, "the hierarchy's answer "
                                           "differs from the recursive closed form"),
                           self.policy)
        return PrioritySolution(x, residuals, closed, deviation, tolerance, last.active,
                                solver, tuple(levels), tuple(forms),
                                sum(s.solve_time for s in levels), fallback, lb, ub)

    def _tolerance(self, tasks: Tasks, closed: np.ndarray) -> float:
        """L·tol·‖θ̇_closed‖∞ + ATOL·(rate scale): each of the L levels adds its round-off."""
        scale = max(float(np.abs(xi).max(initial=0.0)) / max(float(np.abs(J).max()), 1e-300)
                    for J, xi in tasks)
        return len(tasks) * self.tol * float(np.abs(closed).max(initial=0.0)) + ATOL * scale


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
