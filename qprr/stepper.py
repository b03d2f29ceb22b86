"""A resolved-rate step prepared once for many: θ_{k+1} = θ_k + Δt J^†(θ_k) ξ_k.

:func:`qprr.solve` validates everything it is given, on every call. Along a trajectory the
robot, the variant, the limits, the backend and the shapes stay the same from one step to the
next, so a :class:`Stepper` checks them once, keeps the Jacobian buffer and the backend's
native model between steps, and per step checks only what changes (ξ and θ finite, θ within
its limits). The QP, the box, the cross-check and the failure policy are the step kernel's
(:class:`qprr.kernel.Kernel`), the one :func:`qprr.solve` runs, so both give the same
:class:`~qprr.solution.Solution` for the same inputs; :meth:`Stepper.run` checks a whole run of
steps together, :data:`CHECK_CHUNK` at a time.

Example::

    stepper = qprr.Stepper(robot, qprr.Damped(rho=0.05), dt=0.001,
                           limits=qprr.JointLimits.from_robot(robot))
    q = robot.home
    for xi in twists:                      # body twists ξ_k, ordered (v, ω)
        q, sol = stepper.step(q, xi)       # Jacobian + QP + cross-check + Euler
"""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np

from qprr.backends import Backend, resolve
from qprr.cross_check import Check, report
from qprr.deferred import BEYOND, DeferredChecks
from qprr.direction import check_preserve_direction
from qprr.errors import CrossCheckError, InputError, QprrError, SolverError
from qprr.kernel import Kernel, as_constraints, euler
from qprr.robot import Robot
from qprr.secondary import check_secondary, preferred_rate
from qprr.solution import Solution, Solutions
from qprr.solve import check_tolerance, check_variant
from qprr.validation import (
    CROSS_CHECK_POLICIES,
    F64,
    check_choice,
    check_frame,
    check_positive,
    check_scalar,
    check_vector,
    finite_array,
    surely_finite,
)
from qprr.variants import Variant

#: Steps of :meth:`Stepper.run` / :meth:`Stepper.rates_at` whose cross-checks are done together
#: (the Jacobians of one chunk are kept for them: 512 × 6 × n floats, 172 kB for n = 7).
CHECK_CHUNK = 512


class Stepper:
    """Jacobian, checked QP and Euler update of one resolved-rate step, set up once.

    Args:
        robot: The manipulator (its Jacobian is evaluated into a buffer kept here).
        variant: The pseudo-inverse variant (``qprr.Damped(rho=...)``, ...).
        dt: Default step (s); each call may pass its own.
        limits: Optional joint limits, the box of every QP.
        frame: ``"body"`` (J^b with g⁻¹ġ = J^b θ̇, ξ a body twist) or ``"spatial"`` (J^s with
            ġg⁻¹ = J^s θ̇, ξ a spatial twist).
        solver: A backend name (default daqp), which gets a fresh native backend that keeps
            its native model between steps (:func:`qprr.backends.trajectory_backend`), or a
            :class:`~qprr.backends.Backend` used as is.
        cross_check: ``"raise"`` (default), ``"warn"`` or ``"off"``, as in :func:`qprr.solve`.
        tolerance: Cross-check tolerance, as in :func:`qprr.solve`.
        fallback: The failure policy, as in :func:`qprr.solve`.
        preserve_direction: Keep Jθ̇ parallel to ξ and scale it down (Jθ̇ = αξ, α ∈ [0, 1]
            the largest the bounds allow, ``Solution.scale``), as in :func:`qprr.solve`.
        secondary: :class:`qprr.Posture` or (t, θ) ↦ z, every step's ``qdot_pref`` (or None).
        qdot0: θ̇ before the first step (default 0), carried as :attr:`qdot_prev` by step/run.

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
        limits: Any = None,
        frame: str = "body",
        solver: str | Backend | None = None,
        cross_check: str = "raise",
        tolerance: float | None = None,
        fallback: bool = True,
        preserve_direction: bool = False,
        secondary: Any = None,
        qdot0: Any = None,
    ) -> None:
        variant = check_variant(variant)
        self.frame = check_frame(frame)
        check_choice(cross_check, CROSS_CHECK_POLICIES, "cross_check")
        constraints = as_constraints(limits, robot.n)
        self.robot, self.variant, self.limits = robot, variant, limits
        self.dt = None if dt is None else check_positive(dt, "dt", "s")
        self.backend = resolve(solver)
        self.cross_check = cross_check
        self.tolerance = check_tolerance(tolerance)
        self.kernel = Kernel(variant, constraints, self.backend, robot.n,
                             cross_check=cross_check, tolerance=self.tolerance,
                             fallback=bool(fallback), preserve_direction=preserve_direction)
        self._J = np.zeros((6, robot.n))
        check_preserve_direction(preserve_direction, variant, self._J.shape)
        self.secondary = check_secondary(secondary, robot.n)
        self.qdot_prev = np.zeros(robot.n) if qdot0 is None else check_vector(
            qdot0, robot.n, "qdot0", bounded=True)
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
              dt: float | None = None, *, qdot_pref: np.ndarray | None = None,
              qdot_prev: np.ndarray | None = None) -> Solution:
        """θ̇ = J^† ξ for a given Jacobian: ``qprr.solve(J, xi, variant, limits=..., q=q,
        dt=dt, qdot_pref=..., qdot_prev=...)`` with this stepper's settings and solver model.

        Args:
            J: Jacobian (6×n) in the stepper's frame (body J^b or spatial J^s), rows (v, ω).
            xi: Twist (6,) in the same frame, ordered (v, ω).
            q: Configuration (n,); needed with position limits.
            dt: Step (s); default the stepper's.
            qdot_pref: Preferred rates z (n,), as in :func:`qprr.solve`.
            qdot_prev: Previous rates (n,) for acceleration limits, as in :func:`qprr.solve`.

        Raises:
            InputError, InfeasibleError, SingularJacobianError, SolverError, CrossCheckError:
                as :func:`qprr.solve`.
        """
        if J is not self._J:
            J = np.asarray(J, dtype=np.float64)
            if J.shape != self._J.shape:
                raise InputError("J", f"expected shape {self._J.shape}, got {J.shape}.")
            if not surely_finite(J) and not np.isfinite(J).all():
                raise InputError("J", "contains NaN or inf.")
        return self._solve(J, xi, None if q is None else self._check_q(q), self._step(dt),
                           self._check_rate(qdot_pref, "qdot_pref"),
                           self._check_rate(qdot_prev, "qdot_prev"))

    def rates(self, q: np.ndarray, xi: np.ndarray, dt: float | None = None, *,
              t: float = 0.0) -> Solution:
        """θ̇ = J^†(θ) ξ at q: Jacobian, QP (``secondary`` at t; no θ̇_prev) and cross-check."""
        q = self._check_q(q)
        self.robot.jacobian_into(q, self._J, self.frame)
        return self._solve(self._J, xi, q, self._step(dt),
                           preferred_rate(self.secondary, t, q, self.robot.n))

    def step(self, q: np.ndarray, xi: np.ndarray, dt: float | None = None, *,
             t: float = 0.0) -> tuple[np.ndarray, Solution]:
        """One Euler step θ_{k+1} = θ_k + Δt J^†(θ_k) ξ_k (the notes' first-order scheme), with
        ``secondary`` at (t, θ_k) and θ̇_prev = :attr:`qdot_prev` (then set to this step's).

        Returns:
            ``(q_next, solution)``.
        """
        h = self._step(dt)
        if h is None:
            raise InputError("dt", "a step needs dt: pass it here or to Stepper(...).")
        q = self._check_q(q)
        self.robot.jacobian_into(q, self._J, self.frame)
        z = preferred_rate(self.secondary, t, q, self.robot.n)
        sol = self._solve(self._J, xi, q, h, z, self.qdot_prev)
        self.qdot_prev = sol.qdot
        return euler(q, h, sol.qdot), sol

    def _solve(self, J: np.ndarray, xi: np.ndarray, q: np.ndarray | None, h: float | None,
               z: np.ndarray | None = None, prev: np.ndarray | None = None) -> Solution:
        """The checked QP for a checked J, q, h, z and θ̇_prev (ξ is checked here)."""
        xi = self._check_twist(xi)
        if self._validate_each_call:
            self.variant.validate(J)
        lb, ub = self.kernel.box(q, h, qdot_prev=prev)
        return self.kernel.solve_checked(J, xi, lb, ub, z)

    def _check_rate(self, v: Any, name: str) -> np.ndarray | None:
        """A finite rate vector (n,), or None (a finite float64 (n,) array as it is)."""
        if v is None or (type(v) is np.ndarray and v.dtype is F64
                         and v.shape == (self.robot.n,) and surely_finite(v)):
            return v
        return check_vector(v, self.robot.n, name, bounded=True)

    def _check_twist(self, xi: Any) -> np.ndarray:
        if type(xi) is np.ndarray and xi.dtype is F64 and xi.shape == (6,) \
                and surely_finite(xi):
            return xi
        return check_vector(xi, 6, "xi", bounded=True)

    def run(self, q0: np.ndarray, xi: np.ndarray, dt: float | None = None, *,
            t0: float = 0.0, qdot0: np.ndarray | None = None
            ) -> tuple[np.ndarray, Solutions]:
        """K Euler steps θ_{k+1} = θ_k + Δt J^†(θ_k) ξ_k from q0 for the twists ξ_0 … ξ_{K−1},
        with the cross-checks against the closed form done together, :data:`CHECK_CHUNK` steps
        at a time (:func:`qprr.cross_check.cross_check`; the rows without an active bound share
        one batched closed form). Every step is checked; a step that fails its check ends the
        run there, as if it had failed at once.

        Args:
            q0: Initial configuration (n,).
            xi: Twists (K×6) in the stepper's frame, ordered (v, ω).
            dt: Step (s); default the stepper's.
            t0: Time of θ_0: step k's ``secondary`` is evaluated at t0 + kΔt.
            qdot0: θ̇_prev of the first step (default :attr:`qdot_prev`, then the last step's).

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
        xi, t0 = self._check_twists(xi), check_scalar(t0, "t0", unit="s")
        return self._many(self.robot.check_q(q0, "q0"), xi, h, True, t0 + h * np.arange(len(xi)),
                          self.qdot_prev if qdot0 is None else self._check_rate(qdot0, "qdot0"))

    def rates_at(self, q: np.ndarray, xi: np.ndarray, dt: float | np.ndarray | None = None,
                 *, t: np.ndarray | None = None, qdot0: np.ndarray | None = None
                 ) -> Solutions:
        """θ̇_k = J^†(θ_k) ξ_k at K given configurations (K×n) with twists (K×6), each
        cross-checked, the checks done together as in :meth:`run`. The box of row k is that of
        θ_k and dt, or of dt[k] when dt is an array of K steps.

        ``t`` (K,): the rows' times for ``secondary`` (default 0). ``qdot0`` chains the rows:
        θ̇_prev of row 0 is qdot0, that of row k row k − 1's answer (None: no θ̇_prev).

        Raises:
            QprrError: As :meth:`run`, with ``err.partial = solutions.head(k)``.
        """
        q = finite_array(q, "q", ndim=2)
        xi = self._check_twists(xi)
        if q.shape != (len(xi), self.robot.n):
            raise InputError("q", f"expected shape ({len(xi)}, {self.robot.n}) for "
                                  f"{len(xi)} twists, got {q.shape}.")
        times = None if t is None else finite_array(t, "t", shape=(len(xi),))
        prev = self._check_rate(qdot0, "qdot0")
        if dt is not None and np.ndim(dt) == 1:
            h = finite_array(dt, "dt")
            if h.shape != (len(xi),) or not (h > 0.0).all():
                raise InputError("dt", f"expected {len(xi)} steps > 0, got {dt!r}.")
            return self._many(q, xi, h, False, times, prev)[1]
        return self._many(q, xi, self._step(dt), False, times, prev)[1]

    def _check_twists(self, xi: Any) -> np.ndarray:
        xi = finite_array(xi, "xi", ndim=2, bounded=True)
        if xi.shape[1] != 6:
            raise InputError("xi", f"expected twists of shape (K, 6), got {xi.shape}.")
        return cast(np.ndarray, xi)

    def _many(self, q: np.ndarray, xi: np.ndarray, h: float | np.ndarray | None,
              chained: bool, times: np.ndarray | None = None,
              prev0: np.ndarray | None = None) -> tuple[np.ndarray, Solutions]:
        """The loop of :meth:`run` (chained: q is θ_0) and :meth:`rates_at` (q is K×n), checked
        :data:`CHECK_CHUNK` steps at a time; a step whose answer fails (refused, or failing its
        check) gets the kernel's failure policy, and a run goes on from the answer it gives.
        ``times``, ``prev0``: the rows' times for ``secondary`` (None: 0), row 0's θ̇_prev."""
        K, n = len(xi), self.robot.n
        kernel, robot, frame = self.kernel, self.robot, self.frame
        X = np.empty((K, n))
        Z = None if self.secondary is None else np.empty((K, n))  # the preferred rates
        z, times = None, np.zeros(K) if times is None else times
        Q = np.empty((K + 1, n)) if chained else q
        rows = DeferredChecks(kernel, 6, n, max(1, min(K, CHECK_CHUNK)))
        if chained:
            Q[0] = q
        steps = h if isinstance(h, np.ndarray) else None  # one step per row (rates_at)
        parts: list[Solutions] = []
        failure: QprrError | None = None
        jacobian_into, solve, validate = robot.jacobian_into, rows.solve, self._validate_each_call
        c0 = 0
        while c0 < K and failure is None:
            c1 = min(K, c0 + CHECK_CHUNK)
            # h is an array exactly when steps is set
            hk = cast("float | None", h)
            prev = None if prev0 is None else (prev0 if c0 == 0 else X[c0 - 1])
            for k in range(c0, c1):
                qk, x = Q[k], X[k]  # (Q is q itself when not chained)
                if steps is not None:
                    hk = float(steps[k])
                J = rows.row_J()
                jacobian_into(qk, J, frame)
                try:
                    if Z is not None:
                        z = Z[k] = preferred_rate(self.secondary, float(times[k]), qk, n)
                    if validate:
                        self.variant.validate(J)
                    solve(J, xi[k], qk, hk, k, z, prev, x)
                except QprrError as err:
                    failure, c1 = err, k
                    break
                if prev is not None:
                    prev = x  # (the next row's θ̇_prev)
                if chained:
                    # chained: run() passes a float h (None is refused there)
                    euler(qk, hk, x, out=Q[k + 1])  # type: ignore[arg-type]
            part, chk = rows.check()
            c0, part, redo = self._mend(part, chk, rows, xi, c0, c1, Z)
            rows.clear()
            parts.append(part)
            if isinstance(redo, QprrError):
                failure = redo
            elif redo is not None:  # the run goes on from the mended step
                failure = None  # (a later failure came from the steps this one discarded)
                X[c0 - 1] = redo  # (the next row's θ̇_prev)
                if chained:
                    Q[c0] = euler(Q[c0 - 1], cast(float, h), redo)  # (chained: a float h)
        sols = Solutions.concatenate(parts) if parts else rows.check()[0]
        if chained and len(sols):  # (run: the next step's θ̇_prev)
            self.qdot_prev = sols.qdot[-1].copy()
        if failure is not None:
            k = len(sols)
            failure.step = k
            failure.partial = (Q[:k + 1], sols) if chained else sols
            raise failure
        return Q, sols

    def _mend(self, part: Solutions, chk: Check | None, rows: DeferredChecks, xi: np.ndarray,
              c0: int, c1: int, Z: np.ndarray | None = None
              ) -> tuple[int, Solutions, np.ndarray | QprrError | None]:
        """The rows of a checked chunk up to its first failing row, that row mended by the
        failure policy: ``(next row, rows, θ̇ of the mended row or the error or None)``. With
        policy "warn" a row the policy cannot mend is warned about and kept."""
        if chk is None:
            return c1, part, None
        for i in chk.failed():
            k = c0 + int(i)
            lb, ub = (None, None) if rows.B is None else (rows.B[i, 0], rows.B[i, 1])
            # a backend's answer beyond its box is its failure, as when solved at once (not
            # a failed cross-check: no policy keeps it)
            beyond = chk.problems[i].startswith(BEYOND)
            err = SolverError(part.solver, chk.problems[i]) if beyond else \
                chk.error(int(i), part.solver, rows.J[i])
            if not beyond and not isinstance(err, CrossCheckError):
                return k, part.head(int(i)), err  # (a singular closed form)
            try:
                sol = self.kernel.fall_back(rows.J[i], xi[k], lb, ub, err,
                                            None if Z is None else Z[k])
            except QprrError as failed:
                if beyond:
                    return k, part.head(int(i)), failed
                if self.cross_check == "raise":
                    return k, part.head(int(i)), err
                report(cast(CrossCheckError, err), "warn")  # (not beyond: a failed check)
                continue
            mended = Solutions.concatenate([part.head(int(i)), Solutions.of(sol)])
            return k + 1, mended, sol.qdot
        return c1, part, None

    def _step(self, dt: float | np.ndarray | None) -> float | None:
        if dt is None:
            return self.dt
        return dt if type(dt) is float and 0.0 < dt < math.inf else check_positive(dt, "dt", "s")

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        """q as a finite float64 vector of shape (n,) (surely_finite)."""
        if type(q) is np.ndarray and q.dtype is F64 and q.shape == (self.robot.n,) \
                and surely_finite(q):
            return q
        return self.robot.check_q(q)


__all__ = ["CHECK_CHUNK", "Solutions", "Stepper"]
