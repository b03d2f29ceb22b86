"""The step kernel: one QP assembly, one backend call, one cross-check, one failure policy.

Every entry point — :func:`qprr.solve`, :class:`qprr.Stepper` (``step``, ``run``, ``rates_at``),
:func:`qprr.resolved_rate` with every integrator, :func:`qprr.ik`, :func:`qprr.waypoint_ik` and
``qprr compare`` — goes through a :class:`Kernel`:

1. the box: the intersection of every constraint's bounds on θ̇ at (q, Δt) — and θ̇_prev for
   the constraints that bound the change of rate (:meth:`Kernel.box`; an empty intersection is
   an :class:`~qprr.errors.InfeasibleError` naming the joints);
2. the QP of the objective (the variant), solved by the backend (:meth:`Kernel.solve`), whose
   answer must lie within the box (an answer beyond it is a solver failure); a damped objective
   on a long chain is posed with its task residual as variables (:mod:`qprr.residual`);
3. the cross-check against the closed form (:func:`qprr.cross_check.cross_check`), K answers at
   a time;
4. the failure policy: an answer the backend refused, or one that failed its check, is retried
   on the exact backends of :data:`~qprr.backends.FALLBACKS` (daqp, quadprog) and, when one of
   them passes, returned with ``Solution.fallback`` saying why; otherwise the first error is
   raised. A problem that has no solution raises :class:`~qprr.errors.InfeasibleError` at once.

With ``preserve_direction=True`` step 2 has a first stage: the largest α ∈ [0, 1] with
Jθ̇ = αξ inside the box (an LP, :func:`qprr.direction.max_scale`); the variant's QP, its check
and the failure policy then run on α ξ (``Solution.scale`` = α; the residual stays ‖Jθ̇ − ξ‖).

A preferred rate z (``qdot_pref``, a null-space preference) is one change of variable, u = θ̇ − z
(:func:`~qprr.secondary.shifted`): the objective ‖ξ − Jθ̇‖² + ρ²‖θ̇ − z‖²_W (or min ‖θ̇ − z‖_W s.t.
Jθ̇ = ξ) is the variant's own in u with ξ' = ξ − Jz and the box lb − z ≤ u ≤ ub − z, so steps 2 and
3 run unchanged on (ξ', box − z) and the answer is θ̇ = z + u, whose closed form is z + J^†(ξ − Jz)
(with ``preserve_direction`` it is not defined: InputError).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from qprr.backends import FALLBACKS, Backend, BackendResult, backend, checked_result
from qprr.backends.base import BOUND_SLACK, within_box
from qprr.constraints import Constraint
from qprr.cross_check import UNDECIDED, Check, active_mask, cross_check, report
from qprr.direction import check_preserve_direction, max_scale
from qprr.errors import (
    CrossCheckError,
    InfeasibleError,
    InputError,
    QprrError,
    SingularJacobianError,
    SolverError,
)
from qprr.residual import ResidualForm
from qprr.secondary import shifted
from qprr.solution import Solution, Solutions
from qprr.variants import Variant


def as_constraints(limits: Any, n: int) -> list[Constraint]:
    """``limits`` (None, one :class:`~qprr.constraints.Constraint` such as
    :class:`~qprr.limits.JointLimits`, or a sequence of them) as a list of constraints on n
    joints, or InputError."""
    if limits is None:
        return []
    items = list(limits) if isinstance(limits, (list, tuple)) else [limits]
    for c in items:
        if not isinstance(c, Constraint):
            raise InputError("limits", f"expected qprr.JointLimits, a qprr.constraints."
                                       f"Constraint or a list of them, got {c!r}.")
        if c.n != n:
            raise InputError("limits", f"has {c.n} joints but the problem has {n}.")
    return items


def euler(q: np.ndarray, h: float, qdot: np.ndarray,
          out: np.ndarray | None = None) -> np.ndarray:
    """θ_{k+1} = θ_k + Δt θ̇_k (the notes' first-order update), into ``out`` when given."""
    if out is None:
        return q + h * qdot
    np.multiply(qdot, h, out=out)
    np.add(out, q, out=out)
    return out


class Kernel:
    """One resolved-rate QP (objective + constraints) on one backend, checked (module doc).

    Args:
        variant: The objective.
        constraints: Constraints on θ̇ (see :func:`as_constraints`).
        solver: The backend (instance kept: it may keep a native model between calls).
        n: Number of joints.
        cross_check: ``"raise"``, ``"warn"`` or ``"off"``.
        tolerance: Relative cross-check tolerance; None for the backend's (then the
            conditioning floor applies).
        fallback: Apply the failure policy (retry on the exact backends).
        preserve_direction: Keep Jθ̇ parallel to ξ (Jθ̇ = αξ, α the largest in [0, 1] the
            box allows; :mod:`qprr.direction`); MoorePenrose and Weighted only (InputError).
    """

    def __init__(self, variant: Variant, constraints: list[Constraint], solver: Backend, n: int,
                 *, cross_check: str = "raise", tolerance: float | None = None,
                 fallback: bool = True, preserve_direction: bool = False) -> None:
        self.variant, self.constraints, self.backend, self.n = variant, constraints, solver, n
        self.policy = cross_check
        self.tolerance = tolerance
        self.fallback = fallback
        self.preserve_direction = check_preserve_direction(preserve_direction, variant)
        # Pass the box to the backend unless every constraint's bounds are infinite (a box
        # given without constraints, lb/ub to solve(), is always passed).
        self.bounded = not constraints or any(c.bounded for c in constraints)
        #: The constraints that read θ̇_prev (the others are not passed it).
        self.uses_qdot_prev = [c.uses_qdot_prev for c in constraints]
        self._rest = list(zip(constraints[1:], self.uses_qdot_prev[1:], strict=True))
        self._fallbacks: dict[str, Backend] = {}
        self._P, self._q = np.empty((n, n)), np.empty(n)  # the QP's buffers, kept
        #: The damped objective's residual form, x = (θ̇, r), for a long chain (else None).
        self.residual = ResidualForm.of(variant, n)

    @property
    def tol(self) -> float:
        """The relative cross-check tolerance in force."""
        return self.backend.tolerance if self.tolerance is None else self.tolerance

    # --- 1. the box ------------------------------------------------------------------------

    def box(self, q: np.ndarray | None, dt: float | None, out: np.ndarray | None = None,
            qdot_prev: np.ndarray | None = None
            ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """lb ≤ θ̇ ≤ ub: the intersection of the constraints' boxes at (q, dt) (and the rate
        ``qdot_prev`` of the step before, for the constraints that use it), in ``out`` (2×n)
        when given; (None, None) without constraints."""
        if not self.constraints:
            return None, None
        first, prev = self.constraints[0], qdot_prev if self.uses_qdot_prev[0] else None
        lb, ub = first.rate_bounds(q, dt, out=out) if prev is None and q is not None \
            and dt is not None else _bounds_of(first, q, dt, out, prev)  # (the first: 1 call)
        for c, uses in self._rest:
            lo, hi = _bounds_of(c, q, dt, None, qdot_prev if uses else None)
            np.maximum(lb, lo, out=lb)
            np.minimum(ub, hi, out=ub)
        if self._rest and (lb > ub).any():
            bad = np.flatnonzero(lb > ub)
            names = [first.joint_name(i) for i in bad]
            raise InfeasibleError(
                "the joint constraints leave no feasible rate for "
                + ", ".join(f"{names[j]} ([{lb[i]:.4g}, {ub[i]:.4g}] rad/s)"
                            for j, i in enumerate(bad))
                + ": loosen one of them.", names, np.stack([lb[bad], ub[bad]], axis=1))
        return lb, ub

    # --- 2. the QP through the backend -----------------------------------------------------

    def solve(self, J: np.ndarray, xi: np.ndarray, lb: np.ndarray | None,
              ub: np.ndarray | None, solver: Backend | None = None,
              equilibrate: bool = False, z: np.ndarray | None = None,
              check_bounds: bool = True, same_matrices: bool = False) -> BackendResult:
        """The variant's QP with the box through the backend (or ``solver``), unchecked; the
        answer lies within the box (``check_bounds=False``: the caller tests it, as
        :class:`~qprr.deferred.DeferredChecks` does for a block). ``equilibrate`` scales the
        objective by 1/max|P| and each equality row by 1/max|A_i| first (the same minimizer, for
        backends whose absolute tolerances misjudge a badly scaled problem). With
        ``preserve_direction`` the QP is that of α ξ (:meth:`scale`), α in ``extras["scale"]``.
        ``z``: the preferred rate (the QP in u = θ̇ − z, :func:`~qprr.secondary.shifted`; the
        result is θ̇). ``same_matrices``: J, hence P and A, are those of the backend's (``solver``'s)
        last solved call (:meth:`~qprr.backends.Backend.solve_same_matrices`).
        Raises SolverError, InfeasibleError (InputError: ``z`` with ``preserve_direction``)."""
        if z is not None:
            if self.preserve_direction:
                raise InputError("qdot_pref", "a preferred rate (qdot_pref, secondary=) and "
                                              "preserve_direction=True together are not "
                                              "defined: pass one of them.")
            xi_u, lb_u, ub_u = shifted(J, xi, lb, ub, z)
            try:
                result = self.solve(J, xi_u, lb_u, ub_u, solver, equilibrate, None,
                                    check_bounds, same_matrices)
            except InfeasibleError:  # (feasibility does not depend on z: say it of θ̇)
                assert lb is not None and ub is not None  # only a box makes it infeasible
                raise self._infeasible(J, xi, lb, ub) from None
            result.x = result.x + z
            return result
        solver = self.backend if solver is None else solver
        alpha = 1.0
        if self.preserve_direction:
            alpha = self.scale(J, xi, lb, ub)
            xi = alpha * xi
        form, box = self.residual, lb is not None and self.bounded  # (else no box is passed)
        lo, hi = (lb, ub) if box else (None, None)
        if form is None:
            kept = solver.buffers(self.n)  # (the backend's own P, q while it keeps a model)
            P, q = (self._P, self._q) if kept is None else kept
            qp = self.variant.qp_into(J, xi, P, q)
        else:
            qp, (lo, hi) = form.qp(J, xi), form.box(lo, hi, J.shape[0])
        if equilibrate:
            qp = qp.equilibrated()
        send = solver.solve_same_matrices if same_matrices else solver.solve_trusted
        try:
            try:
                result = send(qp.P, qp.q, qp.A, qp.b, lo, hi)
            except QprrError:
                raise
            except Exception as err:  # a backend of the caller's may raise anything
                raise SolverError(solver.name, f"raised {type(err).__name__}: {err}") from err
            if not isinstance(result, BackendResult):
                raise SolverError(solver.name, f"returned {type(result).__name__}, not a "
                                               "BackendResult")
            if not solver.checks_results:  # (qprr's own backends check x themselves)
                result.x = checked_result(solver.name, result.x, qp.q.shape[0])
            if form is not None:
                result = form.answer(result)
            if box and check_bounds:
                assert lb is not None and ub is not None  # box: both set
                within_box(solver.name, result.x, lb, ub)
            if self.preserve_direction:
                result.extras["scale"] = alpha
            return result
        except SolverError:
            if qp.A is not None and qp.b is not None and box and lb is not None \
                    and ub is not None and form is None and not _feasible(qp.A, qp.b, lb, ub):
                raise self._infeasible(J, xi, lb, ub) from None
            raise

    def scale(self, J: np.ndarray, xi: np.ndarray, lb: np.ndarray | None,
              ub: np.ndarray | None) -> float:
        """α of ``preserve_direction``: 1 without a box or when the variant's closed form lies
        in it, else the LP's :func:`qprr.direction.max_scale`."""
        check_preserve_direction(True, self.variant, J.shape)
        if lb is None or ub is None or not self.bounded:
            return 1.0
        try:
            x = self.variant.closed_form(J, xi)
        except np.linalg.LinAlgError:
            x = None
        if x is not None and (lb <= x).all() and (x <= ub).all():
            return 1.0
        return max_scale(J, xi, lb, ub)

    # --- 3. the check ----------------------------------------------------------------------

    def check(self, J: np.ndarray, xi: np.ndarray, X: np.ndarray, LB: np.ndarray | None,
              UB: np.ndarray | None, T: np.ndarray, solver: str | None = None,
              fallback: tuple[str | None, ...] | None = None,
              scale: np.ndarray | None = None,
              Z: np.ndarray | None = None) -> tuple[Solutions, Check | None]:
        """K answers X (K×n) at J (K×m×n), ξ (K×m) as :class:`Solutions`, cross-checked
        unless the policy is off (then the Check is None). ``scale`` (K,): the α of
        ``preserve_direction``, each row checked as the QP of α ξ (the residual is against ξ).
        ``Z`` (K×n): the preferred rates; the check is then that of u = θ̇ − z against ξ − Jz
        and the box − z (:func:`~qprr.secondary.shifted`), the closed forms reported
        z + J^†(ξ − Jz)."""
        r = np.matmul(J, X[..., None])[..., 0] - xi  # (einsum's wrapper costs more at K = 1)
        residual = np.sqrt(np.add.reduce(r * r, axis=1))
        name = self.backend.name if solver is None else solver
        rho = self.variant.damping_batch(J)
        if scale is None:
            scale = np.ones(len(X))
        if self.policy == "off":
            nan = np.full(len(X), np.nan)
            return Solutions(X, None, nan, nan.copy(), active_mask(X, LB, UB, self.tol),
                             residual, T, name, LB, UB, fallback, rho, scale), None
        scaled = xi if not self.preserve_direction else xi * scale[:, None]
        if Z is None:
            chk = cross_check(self.variant, J, scaled, X, LB, UB, self.tol,
                              floor=self.tolerance is None)
            closed = chk.closed
        else:  # the problem in u = θ̇ − z, as it was solved
            xi_u, LB_u, UB_u = shifted(J, scaled, LB, UB, Z)
            chk = cross_check(self.variant, J, xi_u, X - Z, LB_u, UB_u, self.tol,
                              floor=self.tolerance is None, offset=Z)
            closed = chk.closed + Z
        return Solutions(X, closed, chk.deviation, chk.tolerance, chk.active, residual, T,
                         name, LB, UB, fallback, rho, scale), chk

    # --- 4. one problem, with the failure policy -------------------------------------------

    def solve_checked(self, J: np.ndarray, xi: np.ndarray, lb: np.ndarray | None,
                      ub: np.ndarray | None, z: np.ndarray | None = None) -> Solution:
        """One problem: solve, check, and on a refusal or a failed check the exact fallback
        (``z``: the preferred rate, see the module docstring)."""
        try:
            result = self.solve(J, xi, lb, ub, z=z)
        except InfeasibleError:
            raise
        except SolverError as err:
            return self.fall_back(J, xi, lb, ub, err, z)
        sol, chk = self._one(J, xi, result, lb, ub, self.backend.name, z=z)
        if chk is not None and chk.failed().size:
            chk_err = chk.error(0, self.backend.name, J)
            if not isinstance(chk_err, CrossCheckError):
                raise chk_err  # a singular closed form: no backend can change that
            try:
                return self.fall_back(J, xi, lb, ub, chk_err, z)
            except QprrError as err:  # raise (policy "raise") or warn: the fallbacks' reason
                report(err if isinstance(err, CrossCheckError) else chk_err, self.policy)
        return sol

    def _one(self, J: np.ndarray, xi: np.ndarray, result: BackendResult, lb: np.ndarray | None,
             ub: np.ndarray | None, name: str, fallback: str | None = None,
             z: np.ndarray | None = None) -> tuple[Solution, Check | None]:
        sols, chk = self.check(J[None], xi[None], result.x[None],
                               None if lb is None else lb[None], None if ub is None else ub[None],
                               np.array([result.solve_time]), name,
                               None if fallback is None else (fallback,),
                               np.array([result.extras.get("scale", 1.0)]),
                               None if z is None else z[None])
        return sols[0], chk

    def fall_back(self, J: np.ndarray, xi: np.ndarray, lb: np.ndarray | None,
                  ub: np.ndarray | None, err: QprrError,
                  z: np.ndarray | None = None) -> Solution:
        """The failure policy for an answer that failed with ``err``: the first exact
        fallback whose answer passes its check, or ``err`` raised."""
        if not self.fallback:
            raise self._explained(J, err)
        reason = f"{self.backend.name}: {err}"
        undecided: QprrError | None = None  # a fallback's check that cannot decide says why
        for name in FALLBACKS:
            if name == self.backend.name and err.__class__ is not CrossCheckError:
                continue  # the same backend already failed (and retried on a fresh model)
            solver = self._fallback_backend(name)
            if solver is None:
                continue
            try:
                result = self.solve(J, xi, lb, ub, solver, equilibrate=True, z=z)
            except SolverError:
                continue
            sol, chk = self._one(J, xi, result, lb, ub, name, reason, z)
            if chk is None or not chk.failed().size:
                return sol
            if chk.problems[0].startswith(UNDECIDED) and undecided is None:
                undecided = chk.error(0, name, J)
        raise self._explained(J, undecided or err)

    def _explained(self, J: np.ndarray, err: QprrError) -> QprrError:
        """``err``, or SingularJacobianError when an equality-constrained problem failed on a
        numerically rank-deficient J (σ_min ≤ max(m, n)·ε·σ_max), which is the reason."""
        if self.variant.equality_constrained and J.shape[0] < J.shape[1]:
            s = np.linalg.svd(J, compute_uv=False)
            if s[-1] <= max(J.shape) * np.finfo(float).eps * s[0]:
                return SingularJacobianError(s[-1], np.inf if s[-1] == 0 else s[0] / s[-1],
                                             max(J.shape) * np.finfo(float).eps)
        return err

    def _fallback_backend(self, name: str) -> Backend | None:
        if name not in self._fallbacks:
            try:
                self._fallbacks[name] = backend(name)
            except SolverError:
                return None
        return self._fallbacks[name]

    def _infeasible(self, J: np.ndarray, xi: np.ndarray, lb: np.ndarray,
                    ub: np.ndarray) -> InfeasibleError:
        n = J.shape[1]
        names = [self.constraints[0].joint_name(i) if self.constraints else f"joint {i}"
                 for i in range(n)]
        tight = [i for i in range(n) if lb[i] >= -1e-12 or ub[i] <= 1e-12]
        focus = tight or list(range(n))
        detail = ", ".join(f"{names[i]} ∈ [{lb[i]:.4g}, {ub[i]:.4g}]" for i in focus)
        why = ("an equality-constrained variant" if self.variant.equality_constrained else
               f"{type(self.variant).__name__} at ρ = 0 (σ_min ≥ its threshold: there it is "
               "Moore–Penrose, Jθ̇ = ξ exactly)")
        return InfeasibleError(
            f"no joint rates satisfy Jθ̇ = ξ within the limits ({detail} rad/s). The task is "
            f"infeasible for {why} here; use a damped variant "
            "(qprr.Damped(rho=...)), which trades task error for feasibility.",
            [names[i] for i in focus],
            np.stack([lb[focus], ub[focus]], axis=1),
        )


def _bounds_of(c: Constraint, q: np.ndarray | None, dt: float | None, out: np.ndarray | None,
               prev: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """One constraint's box at (q, dt), into ``out`` when given: ``rate_bounds`` for a checked
    q and dt, else ``bounds`` (which raises the InputError that says what is missing).
    ``prev`` (θ̇_prev) is passed only when set: a constraint that does not use it may not take
    it."""
    if q is None or dt is None:
        lo, hi = c.bounds(q, dt) if prev is None else c.bounds(q, dt, prev)
        if out is None:
            return lo, hi
        out[0], out[1] = lo, hi
        return out[0], out[1]
    if prev is None:
        return c.rate_bounds(q, dt, out=out)
    return c.rate_bounds(q, dt, out=out, qdot_prev=prev)


def _feasible(A: np.ndarray, b: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> bool:
    """Is {θ̇ : Aθ̇ = b, lb ≤ θ̇ ≤ ub} non-empty? (an LP feasibility problem on the QP's own
    equality rows: Jθ̇ = ξ for an equality-constrained variant)."""
    from scipy.optimize import linprog  # (only on a failure: not with import qprr)

    bounds = [(None if not np.isfinite(a) else a, None if not np.isfinite(b) else b)
              for a, b in zip(lb, ub, strict=True)]
    res = linprog(np.zeros(A.shape[1]), A_eq=A, b_eq=b, bounds=bounds, method="highs")
    return bool(res.status == 0)


__all__ = ["BOUND_SLACK", "Kernel", "as_constraints", "euler"]
