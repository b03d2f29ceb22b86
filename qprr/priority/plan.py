r"""Planning with priorities: :func:`resolved_rate_priority` integrates θ̇ = f(t, θ), where f
solves the hierarchy of the tasks' (J_k(θ), ξ_k(t, θ)) at every evaluation.

It reuses :func:`qprr.resolved_rate`'s machinery unchanged — its Euler, RK4 and RK45 steps,
its fixed-step loop (a failure at step k is raised with ``err.partial`` and ``err.step``) and its
trajectory assembly — with a :class:`PriorityField` in place of the single-task rate field: one
:class:`~qprr.priority.solve.Hierarchy` (the step kernel, its backend model kept between
calls) solves every evaluation. :func:`task_residuals` gives each level's residual
‖J_kθ̇_k − ξ_k‖ along the result.

Example::

    tasks = [qprr.PositionTask(path, gain=5.0), qprr.OrientationTask(path, gain=5.0),
             qprr.PostureTask(robot.home, gain=1.0)]
    traj = qprr.resolved_rate_priority(robot, tasks, q0, qprr.MoorePenrose(), dt=0.01)
    residuals = qprr.priority.task_residuals(robot, tasks, traj)   # (N, 3)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qprr.backends import Backend, trajectory_backend
from qprr.constraints import configuration_box
from qprr.errors import InputError
from qprr.kernel import as_constraints
from qprr.priority.solve import Hierarchy, PrioritySolution, check_priority_variant, check_tasks
from qprr.priority.tasks import Task
from qprr.reference import Reference, assemble_trajectory
from qprr.resolved_rate import (
    INTEGRATORS,
    _euler_step,
    _integrate_fixed,
    _rk4_step,
    _rk45_step,
)
from qprr.robot import Robot
from qprr.timing import sample_times
from qprr.trajectory import JointTrajectory
from qprr.validation import CROSS_CHECK_POLICIES, check_choice, check_positive
from qprr.variants import MoorePenrose, Variant


class PriorityField:
    """θ̇ = f(t, θ): the tasks' hierarchy at (t, θ), one checked :class:`PrioritySolution` per
    evaluation (called as the integrators call :class:`qprr.reference.RateField`)."""

    def __init__(self, robot: Robot, tasks: Sequence[Task], hierarchy: Hierarchy) -> None:
        self.robot, self.tasks, self.hierarchy = robot, list(tasks), hierarchy

    def levels(self, t: float, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """The checked (J_k, ξ_k) of every task at (t, q)."""
        g, J = self.robot.fk_jacobian(q, "body")
        return check_tasks([task.evaluate(t, q, g, J) for task in self.tasks], self.robot.n)

    def __call__(self, t: float, q: np.ndarray, dt: float, k: int,
                 qdot_prev: np.ndarray | None = None) -> PrioritySolution:
        """The checked hierarchy at time t (segment k), configuration q, step dt, with the
        previous rate ``qdot_prev`` the integrators carry (for acceleration limits)."""
        lb, ub = self.hierarchy.box(q, dt, qdot_prev)
        return self.hierarchy.solve(self.levels(t, q), lb, ub)


def check_task_list(tasks: Any) -> list[Task]:
    """``tasks`` as a non-empty list of :class:`Task`, else InputError."""
    if not isinstance(tasks, (list, tuple)) or not tasks \
            or not all(isinstance(t, Task) for t in tasks):
        raise InputError("tasks", "expected a non-empty list of qprr tasks (PositionTask, "
                                  f"OrientationTask, PostureTask, ...), got {tasks!r}.")
    return list(tasks)


def resolved_rate_priority(
    robot: Robot,
    tasks: Sequence[Task],
    q0: ArrayLike,
    variant: Variant | None = None,
    *,
    dt: float,
    duration: float | None = None,
    integrator: str = "euler",
    limits: Any = None,
    solver: str | Backend | None = None,
    cross_check: str = "raise",
    tolerance: float | None = None,
    fallback: bool = True,
    rcond: float | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
) -> JointTrajectory:
    """Plan a joint trajectory whose every rate solves a strict task hierarchy.

    θ̇ = f(t, θ) = the answer of :func:`qprr.solve_priority` for the tasks' levels at (t, θ),
    integrated as :func:`qprr.resolved_rate` integrates θ̇ = J^†(θ)ξ(t).

    Args:
        robot: The manipulator (its body Jacobian J^b feeds the tasks).
        tasks: The levels, highest priority first (:class:`PositionTask`,
            :class:`OrientationTask`, :class:`PostureTask` or your own :class:`Task`).
        q0: Initial configuration (n,).
        variant: Moore–Penrose (default), Weighted, Damped or DampedWeighted.
        dt: Sample step (s).
        duration: Length (s); default the first task path's duration.
        integrator: ``"euler"``, ``"rk4"`` or ``"rk45"``, as in :func:`qprr.resolved_rate`.
        limits: Optional joint limits: the box of every level at every evaluation.
        solver: Backend name or :class:`~qprr.backends.Backend` (default daqp, model kept).
        cross_check: ``"raise"``, ``"warn"`` or ``"off"``.
        tolerance: Relative cross-check tolerance.
        fallback: The kernel's failure policy.
        rcond: The hierarchy's rank tolerance (:func:`qprr.solve_priority`).
        rtol: Relative tolerance of ``"rk45"``.
        atol: Absolute tolerance of ``"rk45"``.

    Returns:
        A :class:`~qprr.trajectory.JointTrajectory`; its desired poses, position and rotation
        errors are those of the first task that follows a path (g(θ_0) held when none does),
        its ``deviation`` the hierarchy's (:attr:`PrioritySolution.deviation`).

    Raises:
        QprrError: A failure at step k, with ``err.partial`` (the trajectory up to it) and
            ``err.step = k``.
    """
    task_list = check_task_list(tasks)
    variant = check_priority_variant(MoorePenrose() if variant is None else variant)
    check_choice(integrator, INTEGRATORS, "integrator")
    check_choice(cross_check, CROSS_CHECK_POLICIES, "cross_check")
    dt = check_positive(dt, "dt", "s")
    path = next((t.path for t in task_list if t.path is not None), None)
    if duration is None:
        if path is None:
            raise InputError("duration", "no task follows a path: give the duration (s).")
        duration = float(path.t_end)
    duration = check_positive(duration, "duration", "s")
    constraints = as_constraints(limits, robot.n)
    q_start = robot.check_q(q0, "q0")  # type: ignore[arg-type]
    for c in constraints:
        q_start = c.check_configuration(q_start)
    hierarchy = Hierarchy(variant, constraints, trajectory_backend(solver), robot.n,
                          cross_check=cross_check, tolerance=tolerance, fallback=bool(fallback),
                          rcond=rcond)
    field = PriorityField(robot, task_list, hierarchy)
    t = sample_times(duration, dt)
    ref = _reference(robot, path, q_start, t)
    step: Callable[..., np.ndarray]  # (rate, k, t, θ_k, Δt, box) → θ_{k+1}
    if integrator == "rk45":
        step = partial(_rk45_step, rtol=rtol, atol=atol)
    else:
        step = {"euler": _euler_step, "rk4": _rk4_step}[integrator]
    # (resolved_rate's loop types its field as a RateField; a field without RateField.deferred,
    # as a PriorityField, has each evaluation checked at once through its call, returning the
    # .qdot/.deviation/.n_active/.solve_time the loop reads)
    qs, diags, error = _integrate_fixed(field,  # type: ignore[arg-type]
                                        t, q_start, configuration_box(constraints), step)
    traj = assemble_trajectory(robot, ref, qs, diags, "body",
                               f"resolved_rate_priority/{integrator}/{variant.name}")
    if error is not None:
        error.partial = traj
        error.step = len(qs) - 1
        raise error
    return traj


def _reference(robot: Robot, path: Any, q0: np.ndarray, t: np.ndarray) -> Reference:
    """The desired poses of the trajectory's error columns: the path's, or g(θ_0) held."""
    if path is None:
        g0 = robot.fk(q0)
        return Reference(t=t, pose=lambda _: g0, twist=lambda *_: np.zeros(6),
                         poses=np.repeat(g0[None], len(t), axis=0))
    return Reference(t=t, pose=path.pose, twist=lambda *_: np.zeros(6),
                     poses=np.array([path.pose(float(tk)) for tk in t]))


def task_residuals(robot: Robot, tasks: Sequence[Task], traj: JointTrajectory) -> np.ndarray:
    """‖J_k(θ_i)θ̇_i − ξ_k(t_i, θ_i)‖ for every sample i and level k (N×L): how far each task's
    rate is from its request along the trajectory (0 where a level is met)."""
    out = np.empty((len(traj.t), len(tasks)))
    for i, (ti, qi, qdi) in enumerate(zip(traj.t, traj.q, traj.qdot, strict=True)):
        g, J = robot.fk_jacobian(qi, "body")
        for k, task in enumerate(tasks):
            Jk, xik = task.evaluate(float(ti), qi, g, J)
            out[i, k] = np.linalg.norm(Jk @ qdi - xik)
    return out


__all__ = ["PriorityField", "check_task_list", "resolved_rate_priority", "task_residuals"]
