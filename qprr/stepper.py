"""A resolved-rate step prepared once for many: θ_{k+1} = θ_k + Δt J^†(θ_k) ξ_k.

:func:`qprr.solve` validates everything it is given, on every call. Along a trajectory the
robot, the variant, the limits, the backend and the shapes stay the same from one step to the
next, so a :class:`Stepper` checks them once, keeps the Jacobian buffer and the backend's
native model (:mod:`qprr.fastpath`) between steps, and per step checks only what changes (ξ
and θ finite, θ within its limits). The QP, the box and the cross-check against the closed form
are the code :func:`qprr.solve` runs (:func:`qprr.solve.solve_qp`,
:func:`qprr.solve.check_solution`), so both give the same :class:`~qprr.solve.Solution` for the
same inputs; :meth:`Stepper.run` checks a whole run of steps together
(:func:`qprr.solve.cross_check_batch`).

Example::

    stepper = qprr.Stepper(robot, qprr.Damped(rho=0.05), dt=0.001,
                           limits=qprr.JointLimits.from_robot(robot))
    q = robot.home
    for xi in twists:                      # body twists ξ_k, ordered (v, ω)
        q, sol = stepper.step(q, xi)       # Jacobian + QP + cross-check + Euler
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from qprr.backends import Backend, BackendResult, trajectory_backend
from qprr.errors import CrossCheckError, InputError, QprrError
from qprr.lie import check_finite, check_positive, check_vector
from qprr.limits import JointLimits
from qprr.robot import Robot
from qprr.solve import (
    CROSS_CHECK_POLICIES,
    Solution,
    check_solution,
    cross_check_batch,
    report_cross_check,
    solve_qp,
)
from qprr.variants import Variant

FRAMES = ("body", "spatial")

#: Steps of :meth:`Stepper.run` / :meth:`Stepper.rates_at` whose cross-checks are done together
#: (the Jacobians of one chunk are kept for them: 512 × 6 × n floats, 172 kB for n = 7).
CHECK_CHUNK = 512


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

    def __len__(self) -> int:
        return int(self.qdot.shape[0])

    @property
    def n_active(self) -> np.ndarray:
        """Number of joints at a bound, per row (K,)."""
        return self.active.sum(axis=1)

    def __getitem__(self, k: int) -> Solution:
        return Solution(
            qdot=self.qdot[k],
            closed_form=None if self.closed_form is None else self.closed_form[k],
            deviation=float(self.deviation[k]),
            tolerance=float(self.tolerance[k]),
            active=self.active[k],
            residual=float(self.residual[k]),
            solver=self.solver,
            solve_time=float(self.solve_time[k]),
            lb=None if self.lb is None else self.lb[k],
            ub=None if self.ub is None else self.ub[k],
        )

    @staticmethod
    def concatenate(parts: list[Solutions]) -> Solutions:
        """The rows of several Solutions (of one solver) one after the other."""
        if len(parts) == 1:
            return parts[0]

        def cat(name: str) -> np.ndarray | None:
            if getattr(parts[0], name) is None:
                return None
            return np.concatenate([getattr(p, name) for p in parts])

        return Solutions(cat("qdot"), cat("closed_form"), cat("deviation"), cat("tolerance"),
                         cat("active"), cat("residual"), cat("solve_time"), parts[0].solver,
                         cat("lb"), cat("ub"))

    def head(self, k: int) -> Solutions:
        """The first k rows."""
        def cut(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[:k]

        return Solutions(self.qdot[:k], cut(self.closed_form), self.deviation[:k],
                         self.tolerance[:k], self.active[:k], self.residual[:k],
                         self.solve_time[:k], self.solver, cut(self.lb), cut(self.ub))


class Stepper:
    """Jacobian, checked QP and Euler update of one resolved-rate step, set up once.

    Args:
        robot: The manipulator (its Jacobian is evaluated into a buffer kept here).
        variant: The pseudo-inverse variant (``qprr.Damped(rho=...)``, ...).
        dt: Default step (s); each call may pass its own.
        limits: Optional joint limits, the box of every QP.
        frame: ``"body"`` (J^b with g⁻¹ġ = J^b θ̇, ξ a body twist) or ``"spatial"`` (J^s with
            ġg⁻¹ = J^s θ̇, ξ a spatial twist).
        solver: A backend name (default daqp), which gets a fresh fast-path backend that keeps
            its native model between steps (:func:`qprr.backends.trajectory_backend`), or a
            :class:`~qprr.backends.Backend` used as is.
        cross_check: ``"raise"`` (default), ``"warn"`` or ``"off"``, as in :func:`qprr.solve`.
        tolerance: Cross-check tolerance, as in :func:`qprr.solve`.

    A Stepper holds one native solver model and one Jacobian buffer, and computes kinematics in
    the robot's ``MjData``: use one per trajectory, and give each thread its own Stepper and
    Robot.

    Raises:
        InputError: Limits for another number of joints, an unknown frame or policy, or a
            variant whose weights do not fit the robot.
    """

    def __init__(
        self,
        robot: Robot,
        variant: Variant,
        dt: float | None = None,
        *,
        limits: JointLimits | None = None,
        frame: str = "body",
        solver: str | Backend | None = None,
        cross_check: str = "raise",
        tolerance: float | None = None,
    ) -> None:
        if not isinstance(variant, Variant):
            raise InputError("variant",
                             f"expected a qprr variant (e.g. qprr.Damped()), got {variant!r}.")
        if frame not in FRAMES:
            raise InputError("frame", f"expected one of {FRAMES}, got {frame!r}.")
        if cross_check not in CROSS_CHECK_POLICIES:
            raise InputError("cross_check",
                             f"expected one of {CROSS_CHECK_POLICIES}, got {cross_check!r}.")
        if limits is not None and limits.n != robot.n:
            raise InputError("limits", f"has {limits.n} joints, the robot {robot.n}.")
        self.robot, self.variant, self.limits, self.frame = robot, variant, limits, frame
        self.dt = None if dt is None else check_positive(dt, "dt", "s")
        self.backend = trajectory_backend(solver)
        self.cross_check = cross_check
        self.tolerance = None if tolerance is None else float(tolerance)
        self._J = np.zeros((6, robot.n))
        # The damped variants (no equality rows) can write their QP into the buffers of a
        # backend's kept model (see _qp).
        self._in_place = (hasattr(variant, "qp_into") and limits is not None and limits.bounded
                          and hasattr(self.backend, "kept_buffers"))
        # The weights must fit n (and m = 6): checked here, once, as are all the damped variants'
        # checks. MoorePenrose and Weighted also test J's rank, on every call.
        variant.joint_weight(robot.n)
        self._validate_each_call = variant.equality_constrained
        if not self._validate_each_call:
            variant.validate(self._J)

    def __repr__(self) -> str:
        return (f"Stepper({self.robot.name!r}, {self.variant!r}, dt={self.dt}, "
                f"frame={self.frame!r}, solver={self.backend.name!r})")

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The Jacobian at q in the stepper's frame (6×n, rows (v, ω)): a buffer that the next
        call overwrites (copy it to keep it). :meth:`pose` then gives g(q)."""
        q = self._check_q(q)
        self.robot.jacobian_into(q, self._J, self.frame)
        return self._J

    def pose(self) -> np.ndarray:
        """g(q) (4×4) at the q of the last :meth:`jacobian`, :meth:`rates` or :meth:`step`."""
        return self.robot.last_pose()

    def solve(self, J: np.ndarray, xi: np.ndarray, q: np.ndarray | None = None,
              dt: float | None = None) -> Solution:
        """θ̇ = J^† ξ for a given Jacobian: ``qprr.solve(J, xi, variant, limits=..., q=q,
        dt=dt, ...)`` with this stepper's settings and kept solver model.

        Args:
            J: Jacobian (6×n) in the stepper's frame (body J^b or spatial J^s), rows (v, ω).
            xi: Twist (6,) in the same frame, ordered (v, ω).
            q: Configuration (n,); needed with position limits.
            dt: Step (s); default the stepper's.

        Raises:
            InputError, InfeasibleError, SingularJacobianError, SolverError, CrossCheckError:
                as :func:`qprr.solve`.
        """
        if J is not self._J:
            J = np.asarray(J, dtype=np.float64)
            if J.shape != self._J.shape:
                raise InputError("J", f"expected shape {self._J.shape}, got {J.shape}.")
            if not math.isfinite(J.sum()):
                raise InputError("J", "contains NaN or inf (or overflows).")
        return self._solve(J, xi, None if q is None else self._check_q(q), self._step(dt))

    def rates(self, q: np.ndarray, xi: np.ndarray, dt: float | None = None) -> Solution:
        """θ̇ = J^†(θ) ξ at configuration q: the Jacobian, the QP and its cross-check."""
        q = self._check_q(q)
        self.robot.jacobian_into(q, self._J, self.frame)
        return self._solve(self._J, xi, q, self._step(dt))

    def step(self, q: np.ndarray, xi: np.ndarray,
             dt: float | None = None) -> tuple[np.ndarray, Solution]:
        """One Euler step θ_{k+1} = θ_k + Δt J^†(θ_k) ξ_k (the notes' first-order scheme).

        Returns:
            ``(q_next, solution)``.
        """
        h = self._step(dt)
        if h is None:
            raise InputError("dt", "a step needs dt: pass it here or to Stepper(...).")
        q = self._check_q(q)
        self.robot.jacobian_into(q, self._J, self.frame)
        sol = self._solve(self._J, xi, q, h)
        return q + h * sol.qdot, sol

    def _solve(self, J: np.ndarray, xi: np.ndarray, q: np.ndarray | None,
               h: float | None) -> Solution:
        """The checked QP for a checked J, q and h (ξ is checked here)."""
        xi = np.asarray(xi, dtype=np.float64)
        if xi.shape != (6,) or not math.isfinite(xi.sum()):
            check_vector(xi, 6, "xi")  # raises the InputError that says which
            raise InputError("xi", "overflows: its entries sum to inf.")
        result, lb, ub = self._qp(J, xi, q, h)
        return check_solution(J, xi, self.variant, self.backend, result, lb, ub,
                              cross_check=self.cross_check, tolerance=self.tolerance)

    def _qp(self, J: np.ndarray, xi: np.ndarray, q: np.ndarray | None, h: float | None,
            box_out: np.ndarray | None = None) -> tuple[BackendResult, np.ndarray | None,
                                                       np.ndarray | None]:
        """The variant's QP at (J, ξ) with the box of (q, h), solved, not yet checked; returns
        ``(result, lb, ub)``. The damped variants write their QP into the buffers of the
        backend's kept model when it has one (DaqpBackend.kept_buffers); anything else goes
        through :func:`qprr.solve.solve_qp`. ``box_out`` (2×n) receives (lb, ub)."""
        variant, backend, limits = self.variant, self.backend, self.limits
        if self._validate_each_call:
            variant.validate(J)
        if self._in_place and q is not None and h is not None:
            kept = backend.kept_buffers(self.robot.n, True)
            if kept is not None:
                H, f, bounds = kept
                limits.rate_bounds(q, h, out=bounds)
                variant.qp_into(J, xi, H, f)
                if box_out is None:
                    box_out = bounds.copy()
                else:
                    box_out[...] = bounds
                return backend.solve_kept(), box_out[0], box_out[1]
        lb = ub = None
        if limits is not None:
            if q is None or h is None:
                limits.bounds(q, h)  # raises the InputError that says which one is missing
            lb, ub = limits.rate_bounds(q, h, out=box_out)
        return solve_qp(J, xi, variant, backend, lb, ub, limits), lb, ub

    def run(self, q0: np.ndarray, xi: np.ndarray,
            dt: float | None = None) -> tuple[np.ndarray, Solutions]:
        """K Euler steps θ_{k+1} = θ_k + Δt J^†(θ_k) ξ_k from q0 for the twists ξ_0 … ξ_{K−1},
        with the cross-checks against the closed form done together, :data:`CHECK_CHUNK` steps
        at a time (:func:`qprr.solve.cross_check_batch`; the rows without an active bound share
        one batched closed form). Every step is checked; a step that fails its check ends the
        run there, as if it had failed at once.

        Args:
            q0: Initial configuration (n,).
            xi: Twists (K×6) in the stepper's frame, ordered (v, ω).
            dt: Step (s); default the stepper's.

        Returns:
            ``(q, solutions)``: the configurations θ_0 … θ_K ((K+1)×n) and the K checked
            :class:`Solutions`.

        Raises:
            QprrError: The first failing step k (a solver failure, an infeasible box, a
                singular J for Moore–Penrose, a failed cross-check with policy "raise"), with
                ``err.step = k`` and ``err.partial = (q[:k+1], solutions.head(k))``: the steps
                before it, all checked.
        """
        h = self._step(dt)
        if h is None:
            raise InputError("dt", "a run needs dt: pass it here or to Stepper(...).")
        return self._many(self.robot.check_q(q0, "q0"), self._check_twists(xi), h, True)

    def rates_at(self, q: np.ndarray, xi: np.ndarray,
                 dt: float | np.ndarray | None = None) -> Solutions:
        """θ̇_k = J^†(θ_k) ξ_k at K given configurations (K×n) with twists (K×6), each
        cross-checked, the checks done together as in :meth:`run`. The box of row k is that of
        θ_k and dt, or of dt[k] when dt is an array of K steps.

        Raises:
            QprrError: As :meth:`run`, with ``err.partial = solutions.head(k)``.
        """
        q = check_finite(q, "q")
        xi = self._check_twists(xi)
        if q.shape != (len(xi), self.robot.n):
            raise InputError("q", f"expected shape ({len(xi)}, {self.robot.n}) for "
                                  f"{len(xi)} twists, got {q.shape}.")
        if dt is not None and np.ndim(dt) == 1:
            h = check_finite(dt, "dt")
            if h.shape != (len(xi),) or not (h > 0.0).all():
                raise InputError("dt", f"expected {len(xi)} steps > 0, got {dt!r}.")
            return self._many(q, xi, h, False)[1]
        return self._many(q, xi, self._step(dt), False)[1]

    def _check_twists(self, xi: np.ndarray) -> np.ndarray:
        xi = check_finite(xi, "xi")
        if xi.ndim != 2 or xi.shape[1] != 6:
            raise InputError("xi", f"expected twists of shape (K, 6), got {xi.shape}.")
        return xi

    def _many(self, q: np.ndarray, xi: np.ndarray, h: float | np.ndarray | None,
              chained: bool) -> tuple[np.ndarray, Solutions]:
        """The loop of :meth:`run` (chained: q is θ_0) and :meth:`rates_at` (q is K×n), checked
        chunk by chunk (:data:`CHECK_CHUNK` steps), so that only one chunk's Jacobians are kept."""
        K, n = len(xi), self.robot.n
        X = np.empty((K, n))
        T = np.empty(K)
        robot, frame = self.robot, self.frame
        B = None if self.limits is None else np.empty((K, 2, n))  # rows (lb, ub) of each step
        Q = np.empty((K + 1, n)) if chained else q
        Js = np.empty((min(K, CHECK_CHUNK), 6, n))
        qk = q
        if chained:
            Q[0] = q
        failure: QprrError | None = None
        steps = h if isinstance(h, np.ndarray) else None  # one step per row (rates_at)
        parts: list[Solutions] = []
        for c0 in range(0, max(K, 1), CHECK_CHUNK):
            c1 = min(K, c0 + CHECK_CHUNK)
            for k in range(c0, c1):
                if not chained:
                    qk = q[k]
                if steps is not None:
                    h = float(steps[k])
                J = Js[k - c0]
                robot.jacobian_into(qk, J, frame)
                try:
                    result = self._qp(J, xi[k], qk, h, None if B is None else B[k])[0]
                except QprrError as err:
                    failure, c1 = err, k
                    break
                x = X[k] = result.x
                T[k] = result.solve_time
                if chained:
                    qk = Q[k + 1]
                    np.add(Q[k], h * x, out=qk)
            rows = slice(c0, c1)
            part = self._checked_rows(Js[:c1 - c0], xi[rows], X[rows], T[rows],
                                      None if B is None else B[rows, 0],
                                      None if B is None else B[rows, 1])
            if isinstance(part, tuple):  # a cross-check failed: the run ends at that step
                failure, part = part
            parts.append(part)
            if failure is not None:
                break
        sols = Solutions.concatenate(parts)
        if failure is not None:
            K = len(sols)
            failure.step = K
            failure.partial = (Q[:K + 1], sols) if chained else sols
            raise failure
        return Q, sols

    def _checked_rows(self, J, xi, X, T, LB, UB) -> Solutions | tuple[QprrError, Solutions]:
        """Cross-check K rows together; the first failure (policy "raise") with the rows
        before it, or all rows."""
        r = np.einsum("kij,kj->ki", J, X) - xi
        residual = np.sqrt(np.einsum("ki,ki->k", r, r))
        K, n = X.shape
        name = self.backend.name
        tol = self.backend.tolerance if self.tolerance is None else self.tolerance
        if self.cross_check == "off":
            scale = tol * np.maximum(1.0, np.abs(X).max(axis=1))
            active = (np.zeros((K, n), dtype=bool) if LB is None
                      else (X <= LB + scale[:, None]) | (X >= UB - scale[:, None]))
            nan = np.full(K, np.nan)
            return Solutions(X, None, nan, nan.copy(), active, residual, T, name, LB, UB)
        closed, dev, tol_abs, problems, active = cross_check_batch(
            self.variant, J, xi, X, LB, UB, tol, floor=self.tolerance is None)
        sols = Solutions(X, closed, dev, tol_abs, active, residual, T, name, LB, UB)
        flagged = np.array([bool(p) for p in problems], dtype=bool)
        for k in np.flatnonzero((dev > tol_abs) | flagged):
            err = CrossCheckError(float(dev[k]), float(tol_abs[k]), name, problems[k])
            if self.cross_check == "raise":
                return err, sols.head(int(k))
            report_cross_check(err, "warn")
        return sols

    def _step(self, dt: float | None) -> float | None:
        if dt is None:
            return self.dt
        return dt if type(dt) is float and 0.0 < dt < math.inf else check_positive(dt, "dt", "s")

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        """q as a finite float64 vector of shape (n,) (a sum that is finite proves it)."""
        if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (self.robot.n,) \
                and math.isfinite(q.sum()):
            return q
        return self.robot.check_q(q)


__all__ = ["Stepper"]
