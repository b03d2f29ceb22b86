"""Resolved-rate trajectory generation: integrate θ̇ = J^†(θ) ξ(t) with a QP at every step.

The desired end-effector motion is a continuous path (:mod:`qprr.paths`) or closely spaced
:class:`~qprr.waypoints.Waypoints`. At each evaluation the chosen pseudo-inverse variant is
solved as a QP (with joint limits as bounds) by :func:`qprr.solve` and cross-checked against its
closed form. Integrators: first-order Euler (the course notes' θ_{k+1} = θ_k + Δt J^† ξ_k),
classical RK4, and adaptive RK45 through :func:`scipy.integrate.solve_ivp`.

A gain K > 0 closes the loop: ξ ← ξ + K·log(g(θ)⁻¹ g*(t)) (body frame; spatial:
ξ ← ξ + K·log(g*(t) g(θ)⁻¹)), which removes the open-loop drift of the plain scheme.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from qprr.backends import Backend, trajectory_backend
from qprr.constraints import Constraint, configuration_box
from qprr.errors import QprrError, SolverError
from qprr.initial import initial_configuration
from qprr.kernel import as_constraints, euler
from qprr.limits import JointLimits
from qprr.reference import (
    RateField,
    SampleKinematics,
    assemble_trajectory,
    motion_reference,
)
from qprr.robot import Robot
from qprr.solution import Solution
from qprr.trajectory import JointTrajectory
from qprr.validation import check_choice, check_frame, check_positive, check_scalar, check_vector
from qprr.variants import Variant

INTEGRATORS = ("euler", "rk4", "rk45")
TWISTS = ("log", "naive", "exact")


def resolved_rate(
    robot: Robot,
    motion: Any,
    q0: ArrayLike | None,
    variant: Variant,
    *,
    dt: float | None = None,
    integrator: str = "euler",
    twist: str = "log",
    frame: str = "body",
    limits: JointLimits | Constraint | list[Constraint] | None = None,
    gain: float = 0.0,
    solver: str | Backend | None = None,
    cross_check: str = "raise",
    fallback: bool = True,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    progress: Callable[[float], None] | None = None,
    strict: bool = False,
    preserve_direction: bool = False,
    secondary: Any = None,
    qdot0: ArrayLike | None = None,
) -> JointTrajectory:
    """Plan a joint trajectory by resolved rate: integrate θ̇ = J^†(θ) ξ(t).

    Args:
        robot: The manipulator.
        motion: A continuous path (``StraightLine``, ``Circle``, ``FunctionPath``, ...), sampled
            every ``dt``, or :class:`~qprr.waypoints.Waypoints` (their own times when dt is None).
        q0: Initial configuration (n,), or None for θ(t₀) = IK(g*(t₀)) solved from
            ``robot.home``, as the notes say (:func:`qprr.initial.initial_configuration`). A
            q0 whose pose is more than 1 mm or 1 mrad off g*(t₀) is warned about
            (:class:`qprr.QprrWarning`), or refused with ``strict=True``.
        variant: The pseudo-inverse (``MoorePenrose()``, ``Damped(rho=...)``, ...).
        dt: Sample step (s); required for a path.
        integrator: ``"euler"`` (θ_{k+1} = θ_k + Δt J^†(θ_k) ξ_k), ``"rk4"`` (classical
            Runge–Kutta; ξ at intermediate times from the path or the waypoints' segment), or
            ``"rk45"`` (adaptive Dormand–Prince, ``scipy.integrate.solve_ivp``, resampled at the
            sample times).
        twist: ``"log"`` (ξ^b_k = log(g_k⁻¹g_{k+1})/Δt_k; spatial log(g_{k+1}g_k⁻¹)/Δt_k),
            ``"naive"`` (difference of a vectorized pose), or ``"exact"`` (the path's own
            ξ^b(t) = g⁻¹ġ; paths only).
        frame: ``"body"`` (J^b with g⁻¹ġ = J^b θ̇ and body twists) or ``"spatial"`` (J^s with
            ġg⁻¹ = J^s θ̇ and spatial twists).
        limits: Optional joint limits (or a list of constraints); they hold at every sample
            of the result.
        gain: K ≥ 0 of the closed-loop correction ξ + K·log(g(θ)⁻¹g*(t)) (1/s). 0 reproduces
            the open-loop scheme of the notes.
        solver: QP backend name or :class:`~qprr.backends.Backend` (default daqp). A name gets
            a fresh native backend that keeps its model between steps
            (:func:`qprr.backends.trajectory_backend`); pass ``qprr.get_backend(name)`` for the
            plain qpsolvers path.
        cross_check: ``"raise"``, ``"warn"`` or ``"off"`` (see :func:`qprr.solve`).
        fallback: The failure policy of :func:`qprr.solve`: a refused or failing step is
            retried on the exact backends (daqp, quadprog); False to get the first error.
        rtol: Relative tolerance of ``"rk45"``.
        atol: Absolute tolerance of ``"rk45"``.
        progress: Optional callable receiving the fraction of samples done (for a progress bar).
        strict: Refuse (InputError) rather than warn about a q0 off g*(t₀).
        preserve_direction: Keep Jθ̇ parallel to ξ at every step (Jθ̇ = αξ with the largest
            α ∈ [0, 1] the limits allow; MoorePenrose and Weighted only), see
            :func:`qprr.solve`: where a limit binds the arm slows down along the path instead
            of leaving it, and falls behind g*(t) (a gain K pulls it back along the path).
        secondary: A null-space preference, :class:`qprr.Posture` (z = k(q_rest − θ)) or a
            callable (t, θ) ↦ z: every evaluation (RK stages too) solves with
            ``qdot_pref = z(t, θ)`` (:mod:`qprr.secondary`).
        qdot0: The rate before t₀ (default zeros), θ̇_prev of the first step: each step's
            θ̇_prev is the step before's, so acceleration limits (``JointLimits(...,
            qddot_max=a)``) hold from qdot0 on (guide page "Acceleration limits": |θ̇_{k+1} −
            θ̇_k| ≤ aΔt for the stored rates, every integrator; for Euler also for the rates
            (θ_{k+1} − θ_k)/Δt; RK stages stay within aΔt of their step's first rate).

    Returns:
        A :class:`~qprr.trajectory.JointTrajectory` with θ_k, θ̇_k, task errors against g*(t_k),
        σ_min and manipulability √det(JJᵀ) of J, and per-step solver diagnostics.

    Raises:
        QprrError: Any failure at step k (singular J with Moore–Penrose, infeasible limits, a
            solver failure) is raised with ``err.partial`` set to the trajectory up to step k
            and ``err.step = k``.
    """
    check_choice(integrator, INTEGRATORS, "integrator")
    check_choice(twist, TWISTS, "twist")
    check_frame(frame)
    gain = check_scalar(gain, "gain", low=0.0, unit="1/s")
    if dt is not None:
        dt = check_positive(dt, "dt", "s")
    constraints = as_constraints(limits, robot.n)
    box = configuration_box(constraints)
    if hasattr(motion, "pose") and hasattr(motion, "t_start"):  # task-space paths, Waypoints
        q0 = initial_configuration(robot, motion.pose(motion.t_start), q0, strict=strict,
                                   limits=limits, solver=solver)
    q0 = robot.check_q(q0, "q0")  # type: ignore[arg-type]  # None: InputError there
    for c in constraints:
        q0 = c.check_configuration(q0)
    # RK4's stage times t_k + Δt_k/2, t_k + Δt_k: g*(t) (closed loop) and the exact twist there
    # sampled in one batch with the samples
    stages = (0.5, 1.0) if integrator == "rk4" and (gain or twist == "exact") else ()
    ref = motion_reference(motion, dt, twist, frame, stages)
    field = RateField(robot, ref, variant, frame, limits, gain, trajectory_backend(solver),
                       cross_check, fallback, preserve_direction, secondary)
    prev0 = field.stepper.qdot_prev if qdot0 is None else check_vector(qdot0, robot.n, "qdot0",
                                                                       bounded=True)
    method = f"resolved_rate/{integrator}/{variant.name}"
    step: Callable[..., np.ndarray]
    if integrator == "rk45":
        step = partial(_rk45_step, rtol=rtol, atol=atol)
    else:
        step = {"euler": _euler_step, "rk4": _rk4_step}[integrator]
    field.samples = SampleKinematics(len(ref.t), robot.n)  # J(θ_k), g(θ_k) for the result
    qs, sols, error = _integrate_fixed(field, ref.t, q0, box, step, progress, prev0)
    traj = assemble_trajectory(robot, ref, qs, sols, frame, method, field.samples)
    if error is not None:
        error.partial = traj
        error.step = len(qs) - 1
        raise error
    return traj


#: Per sample: (θ̇, deviation, active joints, solve time).
Diag = tuple[np.ndarray, float, int, float]

#: The configuration box (q_min, q_max) the limits keep, or None.
Box = tuple[np.ndarray, np.ndarray] | None

#: θ̇ = rate(t, θ, Δt, k): one evaluation of the rate field in segment k.
#: (θ̇_prev: the previous rate, for acceleration limits).
Rate = Callable[[float, np.ndarray, float, int, np.ndarray], np.ndarray]


def _euler_step(rate: Rate, k: int, t: float, q: np.ndarray, h: float,
                box: Box, prev: np.ndarray) -> np.ndarray:
    """θ_{k+1} = θ_k + Δt J^†(θ_k) ξ_k (forward Euler, the notes' first-order scheme); θ̇_prev
    = ``prev``, the step before's rate."""
    return euler(q, h, rate(t, q, h, k, prev))


def _rk4_step(rate: Rate, k: int, t: float, q: np.ndarray, h: float,
              box: Box, prev: np.ndarray) -> np.ndarray:
    """Classical RK4: θ_{k+1} = θ_k + h/6 (k₁ + 2k₂ + 2k₃ + k₄) (Butcher 1.0/0.5/0.5/1.0).

    With limits, stage configurations are clipped into the limits, and a step whose combination
    would leave them falls back to a limit-respecting Euler step. k₁ has θ̇_prev = ``prev``
    (the step before's k₁), the stages k₂…k₄ θ̇_prev = k₁ (no stage is more than h after t_k).
    """
    clip: Callable[[np.ndarray], np.ndarray] = (  # (np.clip's values, without its wrapper)
        (lambda x: x) if box is None else (lambda x: np.minimum(np.maximum(x, box[0]), box[1])))
    k1 = rate(t, q, h, k, prev)
    k2 = rate(t + h / 2, clip(q + h / 2 * k1), h, k, k1)
    k3 = rate(t + h / 2, clip(q + h / 2 * k2), h, k, k1)
    k4 = rate(t + h, clip(q + h * k3), h, k, k1)
    q_next: np.ndarray = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    if box is not None and ((q_next < box[0]).any() or (q_next > box[1]).any()):
        q_next = euler(q, h, k1)
    return q_next


#: Field evaluations per step of the integrators whose checks are deferred.
STAGES: dict[Callable[..., np.ndarray], int] = {_euler_step: 1, _rk4_step: 4}


def _diag(qdot: np.ndarray, dev: np.ndarray, n_act: np.ndarray, st: np.ndarray) -> Diag:
    """A step's diagnostics from its evaluations' rows: the first evaluation's θ̇ (at θ_k), the
    largest deviation and number of active joints, the total solve time."""
    return qdot[0], float(np.max(dev)), int(np.max(n_act)), float(np.sum(st))


def _integrate_fixed(field: RateField, t: np.ndarray, q0: np.ndarray,
                     box: Box, step: Callable[..., np.ndarray],
                     progress: Callable[[float], None] | None = None,
                     qdot0: np.ndarray | None = None
                     ) -> tuple[list[np.ndarray], list[Diag], QprrError | None]:
    """Fixed-step integration over the sample times; stops at the first failure. Each step's
    first evaluation has θ̇_prev = the step before's (qdot0, zeros by default, for the first),
    each node rate the node rate before's.

    Every evaluation is solved at once and cross-checked with the others of its block
    (:class:`~qprr.deferred.DeferredChecks`); a step with an evaluation that fails its check,
    or that raises, is taken up again from θ_k with each evaluation checked at once
    (:meth:`RateField.__call__`), so that the result — fallbacks, warnings, errors — is that of
    checking every evaluation when it is made.

    With node twists (``ref.node_twists``) the rate of sample k is J^†(θ_k) ξ(t_k) with the
    node twist, solved with the step's first evaluation (the same θ_k, Jacobian, box and
    closed-loop term; the integration itself uses the segment twists): its row comes first
    among the step's, so that it is the sample's θ̇ and its check counts in the sample's.

    A field without :meth:`RateField.deferred` (:class:`qprr.priority.PriorityField`) has
    every evaluation checked at once, through its call."""
    ref = getattr(field, "ref", None)
    nodes = None if ref is None else ref.node_twists
    first = [False]  # the next evaluation is the step's first, at (t_k, θ_k)
    qs = [q0]
    diags: list[Diag | None] = []  # None: the step's rows wait for their check
    deferred = field.deferred() if hasattr(field, "deferred") else None
    # None (rk45, or a field without deferral): every evaluation checked at once
    stages = STAGES.get(step) if deferred is not None else None
    every = max(1, (len(t) - 1) // 100)
    times = t.tolist()  # (Python floats: cheaper than numpy scalars in every evaluation)
    redo = -1  # the step taken up again with its evaluations checked at once
    checked: list[Solution] = []
    rest = np.zeros(len(q0)) if qdot0 is None else qdot0
    chain, nchain = [rest], [rest]  # θ̇_prev of step k's first evaluation, of node rate k
    pending = [rest, rest]  # this step's first rate and node rate

    samples = getattr(field, "samples", None)  # J(θ_k), g(θ_k) kept for the result

    def checked_rate(tt: float, x: np.ndarray, hh: float, kk: int,
                     prev: np.ndarray) -> np.ndarray:
        at: dict[str, Any] = {"sample": kk} if first[0] and samples is not None else {}
        if first[0] and nodes is not None:
            checked.append(field(tt, x, hh, kk, nodes[kk], qdot_prev=nchain[kk], **at))
            pending[1] = checked[-1].qdot
            at = {}
        sol = field(tt, x, hh, kk, qdot_prev=prev, **at)
        checked.append(sol)
        if first[0]:
            pending[0] = sol.qdot
        first[0] = False
        return sol.qdot

    def deferred_rate(tt: float, x: np.ndarray, hh: float, kk: int,
                      prev: np.ndarray) -> np.ndarray:
        node = nodes[kk] if first[0] and nodes is not None else None
        assert deferred is not None  # (used only when stages is set)
        out = field.rate(tt, x, hh, kk, deferred, node, prev, nchain[kk],
                         kk if first[0] else None)
        if first[0]:
            pending[:] = [out, out if node is None else field.node_rate]
        first[0] = False
        return out

    def settle(limit: int) -> int | None:
        """Check the waiting rows and fill the diagnostics of their steps before ``limit``;
        the first failing step, if any."""
        if deferred is None:
            return None
        sols, tags, bad = deferred.flush()
        keep = tags < (limit if bad is None else min(bad, limit))  # (a failing step's
        tags = tags[keep]  # rows before its failing row go too)
        if len(tags):  # the steps' rows are runs of one tag: _diag on each run, in one go
            starts = np.flatnonzero(np.r_[True, tags[1:] != tags[:-1]])
            first_rate = sols.qdot[starts]
            dev = np.maximum.reduceat(sols.deviation, starts).tolist()
            n_act = np.maximum.reduceat(sols.n_active, starts).tolist()
            st = np.add.reduceat(sols.solve_time, starts).tolist()
            for i, tag in enumerate(tags[starts].tolist()):
                diags[tag] = (first_rate[i], float(dev[i]), int(n_act[i]), float(st[i]))
        return bad

    k = 0
    while True:
        failure: QprrError | None = None
        while k < len(t) - 1:
            if progress is not None and k % every == 0:
                progress(k / (len(t) - 1))
            if stages is not None and deferred is not None \
                    and not deferred.room(stages + (nodes is not None)):
                bad = settle(k)
                if bad is not None:
                    break
            h = times[k + 1] - times[k]
            first[0] = True
            try:
                if k == redo or stages is None:
                    checked.clear()
                    q_next = step(checked_rate, k, times[k], qs[-1], h, box, chain[k])
                    diags.append(_diag(np.array([s.qdot for s in checked]),
                                       np.array([s.deviation for s in checked]),
                                       np.array([s.n_active for s in checked]),
                                       np.array([s.solve_time for s in checked])))
                else:
                    q_next = step(deferred_rate, k, times[k], qs[-1], h, box, chain[k])
                    diags.append(None)
            except QprrError as err:
                if k == redo or stages is None:  # checked at once: the error stands
                    failure = err
                    break
                bad = k  # the earlier rows first; then step k again, checked at once
                break
            qs.append(q_next)
            chain.append(pending[0])
            nchain.append(pending[1])
            k += 1
        else:
            bad = None
        if failure is None:
            first_bad = settle(k)
            bad = first_bad if bad is None or (first_bad is not None and first_bad < bad) \
                else bad
        if failure is not None or bad is None:
            break
        del qs[bad + 1:], chain[bad + 1:], nchain[bad + 1:]
        if samples is not None:
            samples.forget(bad + 1)
        del diags[bad:]
        k = redo = bad
    done = [d for d in diags if d is not None]
    if failure is not None:
        return qs, done, failure
    at: dict[str, Any] = {} if samples is None else {"sample": len(t) - 1}
    try:  # the rate at the last sample, for the spline's end condition
        s = field(t[-1], qs[-1], t[-1] - t[-2], len(t) - 1, qdot_prev=chain[-1], **at) \
            if nodes is None else field(t[-1], qs[-1], t[-1] - t[-2], len(t) - 1,
                                        nodes[len(t) - 1], qdot_prev=nchain[-1], **at)
        done.append((s.qdot, s.deviation, s.n_active, s.solve_time))
    except QprrError as err:
        return qs, done, err
    return qs, done, None


def _rk45_step(rate: Rate, k: int, t: float, q: np.ndarray, h: float,
               box: Box, prev: np.ndarray, rtol: float = 1e-8,
               atol: float = 1e-10) -> np.ndarray:
    """Adaptive Dormand–Prince RK45 (``solve_ivp``, the analogue of MATLAB's ode45) over one
    sample interval [t_k, t_k + h].

    Integrating interval by interval keeps the piecewise-constant waypoint twists from putting
    discontinuities inside a step. Position limits enter as the rate bound θ̇ ≤ γ(q_max − θ)/h,
    a barrier under which the exact flow never reaches a limit; the result is clipped against
    the integrator's round-off. The first evaluation, at (t_k, θ_k), has θ̇_prev = ``prev``
    (the stored rate); every later one θ̇_prev = that first rate.
    """
    failure: list[QprrError] = []
    first: list[np.ndarray] = []

    def rhs(tt: float, x: np.ndarray) -> np.ndarray:
        if box is not None:
            x = np.clip(x, box[0], box[1])
        try:
            out = rate(tt, x, h, k, first[0] if first else prev)
            if not first:
                first.append(out)
            return out
        except QprrError as err:
            failure.append(err)
            raise

    from scipy.integrate import solve_ivp  # (rk45 only: not with import qprr)

    try:
        res = solve_ivp(rhs, (t, t + h), q, method="RK45", rtol=rtol, atol=atol)
    except QprrError:
        raise failure[-1] from None
    if not res.success:
        raise SolverError("solve_ivp/RK45", str(res.message))
    q_next = res.y[:, -1]
    if box is not None:
        q_next = np.clip(q_next, box[0], box[1])
    return cast(np.ndarray, q_next)


__all__ = ["resolved_rate"]
