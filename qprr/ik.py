"""Inverse kinematics at waypoints (option 1 of the notes): Newton–Raphson through the QP.

:func:`ik` iterates θ ← θ + J^b(θ)^† log(g(θ)⁻¹ g*) (Lynch & Park Algorithm 6.2, body-frame
form), each step solved as the variant's QP so that damping and joint limits apply.
:func:`waypoint_ik` solves IK at every waypoint, seeded from the previous solution so that a
redundant arm stays on one branch, and then sets θ̇*(t_k) = J^†(θ*(t_k)) ξ_k.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from qprr.backends import Backend, trajectory_backend
from qprr.constraints import configuration_box
from qprr.errors import IKError, InputError, QprrError
from qprr.kernel import as_constraints
from qprr.lie import body_error, check_pose
from qprr.limits import JointLimits
from qprr.reference import RateField, assemble_trajectory, motion_reference
from qprr.robot import Robot
from qprr.secondary import check_secondary, preferred_rate
from qprr.solve import solve
from qprr.trajectory import JointTrajectory
from qprr.variants import Damped, Variant


def ik(
    robot: Robot,
    g_target: np.ndarray,
    q0: np.ndarray,
    *,
    variant: Variant | None = None,
    limits: JointLimits | None = None,
    tol: float = 1e-10,
    max_iter: int = 100,
    solver: str | Backend | None = None,
    secondary: Any = None,
) -> np.ndarray:
    """Newton–Raphson IK on the body-frame error V_b = log(g(θ)⁻¹ g*) (L&P Algorithm 6.2).

    Each iteration solves Δθ = J^b(θ)^† V_b as the variant's QP; with ``limits`` the step is
    bounded so that θ + Δθ stays within the position limits (velocity and acceleration limits
    do not apply to IK steps, which are not rates).

    With a ``secondary`` objective the step prefers z_i = s_i·secondary(0, θ_i) (``qdot_pref``
    of :func:`qprr.solve`: Δθ = z + J^†(V_b − Jz), for Moore–Penrose Δθ = J^†V_b + (I −
    J^†J)z), faded by s_i = min(1, ‖V_b,i‖/‖V_b,0‖): the preference moves the arm along its
    null space while the error is large and vanishes with it, so that neither its second-order
    effect on the pose nor a damped variant's bias ρ²(JJᵀ + ρ²I)⁻¹Jz keeps the pose from ``tol``
    (Newton's convergence is kept). Of the poses that meet ``tol`` it favours one nearer the
    preference; it does not move a q0 that already meets ``tol``.

    Args:
        robot: The manipulator.
        g_target: Desired 4×4 end-effector pose g*.
        q0: Initial guess (n,).
        variant: Pseudo-inverse of each step; default ``Damped(rho=1e-4)`` (Levenberg–Marquardt
            with a damping small enough to keep Newton's quadratic convergence).
        limits: Optional joint limits.
        tol: Convergence threshold on ‖v_b‖ (m) and ‖ω_b‖ (rad).
        max_iter: Iteration cap.
        solver: QP backend.
        secondary: :class:`qprr.Posture` or a callable (t, θ) ↦ z (evaluated with t = 0), the
            preferred step; None for none.

    Returns:
        The joint configuration θ with g(θ) = g* within ``tol``.

    Raises:
        IKError: No convergence within ``max_iter`` (carries the last θ and error).
    """
    g_target = check_pose(g_target, "g_target")
    q = robot.check_q(q0, "q0").copy()
    variant = Damped(rho=1e-4) if variant is None else variant
    if max_iter < 1:
        raise InputError("max_iter", f"must be ≥ 1, got {max_iter}.")
    step_limits = None
    constraints = as_constraints(limits, robot.n)
    box = configuration_box(constraints)
    if box is not None:  # Newton steps keep the position limits only (not rates, not others)
        gains = [c.gain for c in constraints if isinstance(c, JointLimits)]
        step_limits = JointLimits(box[0], box[1], None, gain=min(gains, default=0.95),
                                  names=robot.joint_names)
        q = step_limits.check_configuration(q)
    backend = trajectory_backend(solver)
    prefer = check_secondary(secondary, robot.n)
    err = np.zeros(6)
    err0 = 0.0
    for it in range(max_iter + 1):
        g, J = robot.fk_jacobian(q, "body")
        err = body_error(g, g_target)
        if np.linalg.norm(err[:3]) < tol and np.linalg.norm(err[3:]) < tol:
            return cast(np.ndarray, q)
        if it == max_iter:
            break
        z = preferred_rate(prefer, 0.0, q, robot.n)
        if z is not None:  # faded: s_i = min(1, ‖V_b,i‖/‖V_b,0‖)
            e = float(np.linalg.norm(err))
            err0 = err0 or e
            z = z * min(1.0, e / err0)
        try:
            s = solve(J, err, variant, limits=step_limits, q=q, dt=1.0, solver=backend,
                      qdot_pref=z)
        except QprrError as exc:
            raise IKError(q, err, it, f"The step failed: {exc}") from exc
        q = q + s.qdot
    raise IKError(q, err, max_iter)


def waypoint_ik(
    robot: Robot,
    motion: Any,
    q0: np.ndarray | None,
    variant: Variant | None = None,
    *,
    dt: float | None = None,
    twist: str = "log",
    frame: str = "body",
    limits: JointLimits | None = None,
    ik_variant: Variant | None = None,
    tol: float = 1e-10,
    max_iter: int = 100,
    solver: str | Backend | None = None,
    secondary: Any = None,
    qdot0: np.ndarray | None = None,
) -> JointTrajectory:
    """IK at every waypoint, then θ̇*(t_k) = J^†(θ*(t_k)) ξ_k (option 1 of the notes).

    Args:
        robot: The manipulator.
        motion: :class:`~qprr.waypoints.Waypoints` or a path (sampled every ``dt``).
        q0: Seed of the first IK (n,), or None to start from IK(g*(t₀)) solved from
            ``robot.home``; each later IK is seeded with the previous solution.
        variant: Pseudo-inverse for θ̇*(t_k) (default ``Damped(rho=1e-4)``).
        dt: Sample step for a path.
        twist: How ξ_k is obtained (``"log"``, ``"naive"``, ``"exact"``), see
            :func:`qprr.resolved_rate`.
        frame: ``"body"`` or ``"spatial"`` Jacobian and twists.
        limits: Joint limits for IK and for the rates.
        ik_variant: Pseudo-inverse of the Newton steps (default as in :func:`ik`).
        tol: IK convergence threshold (m and rad).
        max_iter: IK iteration cap.
        solver: QP backend.
        secondary: A null-space preference (:class:`qprr.Posture` or a callable (t, θ) ↦ z)
            for the IK steps (see :func:`ik`) and for the rates θ̇*(t_k) (at t_k).
        qdot0: θ̇_prev of the first rate (default zeros); each later rate's is the one before,
            so acceleration limits in ``limits`` bound |θ̇*(t_{k+1}) − θ̇*(t_k)|.

    Returns:
        A :class:`~qprr.trajectory.JointTrajectory` like :func:`qprr.resolved_rate` returns.

    Raises:
        QprrError: A failure at waypoint k carries ``partial`` (waypoints 0..k−1) and ``step``.
    """
    variant = Damped(rho=1e-4) if variant is None else variant
    ref = motion_reference(motion, dt, twist, frame)
    backend = trajectory_backend(solver)
    rates = RateField(robot, ref, variant, frame, limits, 0.0, backend, "raise",
                      secondary=secondary)
    prev = rates.stepper.qdot_prev if qdot0 is None else robot.check_q(qdot0, "qdot0")
    q = robot.check_q(robot.home if q0 is None else q0, "q0")  # None: the first IK from home
    qs: list[np.ndarray] = []
    diags: list[tuple[np.ndarray, float, int, float]] = []
    failure: QprrError | None = None
    for k, tk in enumerate(ref.t):
        try:
            q = ik(robot, ref.poses[k], q, variant=ik_variant, limits=limits, tol=tol,
                   max_iter=max_iter, solver=backend, secondary=secondary)
            h = ref.t[k + 1] - tk if k + 1 < len(ref.t) else ref.t[-1] - ref.t[-2]
            xi_k = None if ref.node_twists is None else ref.node_twists[k]
            s = rates(tk, q, h, min(k, len(ref.t) - 2), xi_k, prev)
            prev = s.qdot
        except QprrError as err:
            failure = err
            break
        qs.append(q)
        diags.append((s.qdot, s.deviation, s.n_active, s.solve_time))
    if not qs:
        assert failure is not None
        raise failure
    traj = assemble_trajectory(robot, ref, qs, diags, frame, f"waypoint_ik/{variant.name}")
    if failure is not None:
        failure.partial = traj
        failure.step = len(qs)
        raise failure
    return traj
