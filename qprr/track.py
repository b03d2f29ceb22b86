"""Track a joint reference θ*(t) in MuJoCo with PD control and bias-force feedforward.

:func:`track` simulates the robot under the joint-space PD law

    u = K_p (θ*(t) − θ) + K_d (θ̇*(t) − θ̇) [+ c(θ, θ̇) + g(θ)],

saturated at the torque limits (or the computed torque of
``feedforward="inverse_dynamics"``), and logs the motion and the end-effector errors against
the planned joint trajectory (forward kinematics of θ*) and, optionally, against the desired
task-space motion g*(t). Torques go in through the joints' motors, or through
``qfrc_applied`` for arms with position servos or no actuators (see :mod:`qprr.actuation`).
The simulation uses a fresh ``mujoco.MjData`` (and, when needed, a private copy of the model);
the robot's own model and data are left untouched.

Each step is split as ``mj_step1`` (positions, velocities, bias forces at the current state),
control, ``mj_step2`` (actuation, acceleration, integration). With the Euler or implicit
integrators this is exactly one ``mj_step``, and the gravity/Coriolis term ``qfrc_bias`` is
the one of the current state rather than of the previous step.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from qprr.actuation import (
    FEEDFORWARDS,
    Actuator,
    InverseDynamics,
    SaturationError,
    SaturationWarning,
    check_saturation,
)
from qprr.errors import InputError, QprrError
from qprr.lie import check_positive, check_vector
from qprr.lie import rotation_angles as rotation_angles_of
from qprr.robot import Robot
from qprr.tracklog import TrackingLog
from qprr.trajectory import JointTrajectory
from qprr.validation import per_joint

#: MuJoCo warnings that mean the simulation diverged (MuJoCo resets the state on them).
_UNSTABLE_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADCTRL),
)


class SimulationError(QprrError):
    """The MuJoCo simulation became unstable (NaN/inf or huge qpos, qvel, qacc or ctrl).

    Attributes:
        partial: The :class:`TrackingLog` recorded up to (excluding) the failing step.
        step: Index of the simulation step whose result was bad.
        time: Simulation time at the start of that step, s.
    """

    def __init__(self, message: str, partial: TrackingLog, step: int, time: float) -> None:
        self.partial = partial
        self.step = step
        self.time = float(time)
        super().__init__(message)


def rotation_angles(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angles θ_k = ‖log(R_aₖᵀ R_bₖ)‖ ∈ [0, π] between two stacks of rotations (N, 3, 3)
    (:func:`qprr.lie.rotation_angles` of the relative rotations)."""
    return rotation_angles_of(np.einsum("kji,kjl->kil", Ra, Rb))


def _as_reference(reference: Any, n: int) -> Any:
    """A JointTrajectory → its spline; otherwise check the JointReference interface."""
    if isinstance(reference, JointTrajectory):
        if len(reference) < 2:
            raise InputError("reference", "the trajectory has fewer than 2 samples.")
        reference = reference.spline()
    missing = [a for a in ("q", "qdot", "n", "t_start", "t_end") if not hasattr(reference, a)]
    if missing:
        raise InputError("reference", f"expected a JointTrajectory or a JointReference "
                                      f"(q(t), qdot(t), n, t_start, t_end); missing {missing}.")
    if int(reference.n) != n:
        raise InputError("reference", f"has {reference.n} joints but the robot has {n}.")
    if not (np.isfinite(reference.t_start) and np.isfinite(reference.t_end)):
        raise InputError("reference", "t_start and t_end must be finite.")
    return reference


def _sample(fn: Callable[[Any], np.ndarray], t: np.ndarray, n: int, name: str) -> np.ndarray:
    """Evaluate a reference function at every t: vectorized when it supports it."""
    try:
        out = np.asarray(fn(t), dtype=np.float64)
    except (TypeError, ValueError):
        out = None
    if out is None or out.shape != (t.size, n):
        out = np.array([np.asarray(fn(float(tk)), dtype=np.float64) for tk in t])
    if out.shape != (t.size, n):
        raise InputError("reference", f"{name}(t) returned shape {out.shape[1:]}, expected "
                                      f"({n},).")
    if not np.all(np.isfinite(out)):
        k = int(np.flatnonzero(~np.all(np.isfinite(out), axis=1))[0])
        raise InputError("reference", f"{name}(t) is not finite at t = {t[k]:.6g} s.")
    return out


def _poses(pos: np.ndarray, mat: np.ndarray) -> np.ndarray:
    """Stack (N,3) positions and (N,9) row-major rotations into (N,4,4) poses."""
    g = np.zeros((pos.shape[0], 4, 4))
    g[:, :3, :3] = mat.reshape(-1, 3, 3)
    g[:, :3, 3] = pos
    g[:, 3, 3] = 1.0
    return g


# -- the tracker ------------------------------------------------------------------------------


def track(
    robot: Robot,
    reference: Any,
    *,
    kp: float | np.ndarray | None = None,
    kd: float | np.ndarray | None = None,
    duration: float | None = None,
    gravity_compensation: bool = True,
    sim_dt: float | None = None,
    torque_limits: float | np.ndarray | None = None,
    desired: Callable[[float], np.ndarray] | Any | None = None,
    q0: np.ndarray | None = None,
    progress: Callable[[float], Any] | None = None,
    actuation: str = "auto",
    feedforward: str | None = None,
    strict: bool = False,
) -> TrackingLog:
    """Simulate PD tracking of a joint reference in MuJoCo and log the errors.

    The control at every step is

        u = K_p (θ*(t) − θ) + K_d (θ̇*(t) − θ̇) + b(θ, θ̇),   τ = clip(u, −τ_max, τ_max),

    with b = ``qfrc_bias − qfrc_passive`` (gravity + Coriolis/centrifugal, MuJoCo's c(θ, θ̇),
    and the model's own joint damping and springs) when ``gravity_compensation`` and b = 0
    otherwise. With ``feedforward="inverse_dynamics"`` it is the computed torque
    u = M(θ)(θ̈* + K̃_p e + K̃_d ė) + b, K̃ = K / ``robot.inertia`` (see :mod:`qprr.actuation`).
    τ goes in through each joint's motor actuator as ctrl = τ / (gain · gear), or, for arms
    without motors (position servos), through ``qfrc_applied`` on a private copy of the model
    with the arm's actuators switched off; other actuators (a gripper) hold ``robot.ctrl_ref``.
    The state starts at the robot's keyframe (``mj_resetDataKeyframe``; other joints at
    ``qpos_ref``) with θ(t_0) = q0 (default θ*(t_0)), θ̇(t_0) = θ̇*(t_0).

    Args:
        robot: The robot; its ``model`` is simulated with a fresh ``MjData``.
        reference: A :class:`qprr.trajectory.JointReference` (``q(t)``, ``qdot(t)``, ``n``,
            ``t_start``, ``t_end``; e.g. :class:`~qprr.trajectory.JointSpline`) or a
            :class:`~qprr.trajectory.JointTrajectory` (its :meth:`spline` is tracked).
        kp: Proportional gains K_p (N m/rad): scalar or (n,); None → ``robot.kp``.
        kd: Derivative gains K_d (N m s/rad): scalar or (n,); None → ``robot.kd``.
        duration: Simulated time, s; None → reference.t_end − reference.t_start (the
            reference holds its end value beyond t_end).
        gravity_compensation: Feed forward ``qfrc_bias`` = c(θ, θ̇) + g(θ) and cancel the
            model's passive joint forces ``qfrc_passive`` (damping, springs).
        sim_dt: Simulation timestep, s; None → the model's ``opt.timestep``. Set on a copy of
            the model; ``robot.model`` is not changed.
        torque_limits: Saturation |τ_i| ≤ τ_max,i: scalar or (n,) (inf for none); None →
            ``robot.torque_max``; never above ``robot.torque_max`` (logged as
            ``torque_limit``).
        desired: Optional desired task-space motion, a callable t ↦ g*(t) (4×4) such as a qprr
            path's ``.pose`` (an object with a ``.pose`` method is accepted too).
        q0: Initial joint positions (n,); None → reference.q(t_start).
        progress: Optional callable(fraction ∈ [0, 1]) called about 100 times (for a
            progress bar).
        actuation: ``"auto"`` (motors when every joint has one, else ``"applied"``),
            ``"motors"`` or ``"applied"``.
        feedforward: None or ``"bias"``: PD + b; ``"inverse_dynamics"``: computed torque,
            using the reference's ``qddot(t)`` when it has one (a finite difference of θ̇*
            otherwise).
        strict: Raise :class:`~qprr.actuation.SaturationError` instead of warning when the
            run was at a torque limit in more than half of its samples.

    Returns:
        The :class:`TrackingLog` of the run, one row per simulation step.

    Raises:
        InputError: Joint-count mismatch, malformed gains (negative, NaN, wrong length),
            torque limits, timestep, duration, q0, desired poses, actuation or feedforward.
        ModelError: ``actuation="motors"`` and a joint without a motor actuator.
        SimulationError: The simulation went unstable; ``.partial`` holds the log so far.
        SaturationError: ``strict`` and the run was saturated most of the time.

    Warns:
        SaturationWarning: The run was at a torque limit in more than half of its samples.
    """
    n = robot.n
    reference = _as_reference(reference, n)
    Kp = per_joint(kp, robot.kp, n, "kp", positive=False)
    Kd = per_joint(kd, robot.kd, n, "kd", positive=False)
    lim = per_joint(torque_limits, robot.torque_max, n, "torque_limits", positive=True)
    lim = np.minimum(lim, robot.torque_max)
    if feedforward not in FEEDFORWARDS:
        raise InputError("feedforward", f"expected one of {FEEDFORWARDS}, got {feedforward!r}.")

    act = Actuator(robot, actuation, None if sim_dt is None
                   else check_positive(sim_dt, "sim_dt", "s"))
    model = act.model
    dt = float(model.opt.timestep)

    t0 = float(reference.t_start)
    span = check_positive(float(reference.t_end) - t0 if duration is None else duration,
                          "duration", "s")
    steps = round(span / dt)
    if steps < 1:
        raise InputError("duration", f"{span} s is shorter than one timestep ({dt} s).")

    if desired is not None and not callable(desired):
        if callable(getattr(desired, "pose", None)):
            desired = desired.pose
        else:
            raise InputError("desired", "expected a callable t ↦ 4×4 pose (e.g. path.pose).")
    if desired is not None:  # fail before simulating, not after
        probe = np.asarray(desired(float(reference.t_start)), dtype=np.float64)
        if probe.shape != (4, 4):
            raise InputError("desired", f"must return a 4×4 pose, got shape {probe.shape}.")

    # Reference at every step, precomputed so the loop only indexes arrays.
    t = t0 + dt * np.arange(steps + 1)
    q_ref = _sample(reference.q, t, n, "q")
    qdot_ref = _sample(reference.qdot, t, n, "qdot")
    q_init = q_ref[0] if q0 is None else check_vector(q0, n, "q0")
    inv_dyn = None
    if feedforward == "inverse_dynamics":
        inv_dyn = InverseDynamics(model, robot, Kp, Kd)
        qddot_ref = (_sample(reference.qddot, t, n, "qddot") if hasattr(reference, "qddot")
                     else np.gradient(qdot_ref, dt, axis=0))

    data = mujoco.MjData(model)
    key = -1 if robot.keyframe is None else model.key(robot.keyframe).id
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)  # the gripper's qpos, ctrl, act
    data.qpos[:] = robot.qpos_ref
    data.ctrl[:] = robot.ctrl_ref
    data.time = t0
    sel, dof = robot._qsel, robot._dsel
    data.qpos[sel] = q_init
    data.qvel[dof] = qdot_ref[0]
    mujoco.mj_forward(model, data)

    rows = steps + 1
    Q = np.empty((rows, n))
    V = np.empty((rows, n))
    U = np.empty((rows, n))
    P = np.empty((rows, 3))
    Rm = np.empty((rows, 3, 3))
    warn_stats = data.warning
    counts = [warn_stats[w].number for w in _UNSTABLE_WARNINGS]
    baseline = sum(counts)
    every = max(1, steps // 100)
    qpos, qvel, bias = data.qpos, data.qvel, data.qfrc_bias
    passive = data.qfrc_passive
    xmat, xpos = robot.frame_views(data)
    failed: int | None = None
    step1, step2 = mujoco.mj_step1, mujoco.mj_step2

    start = time.perf_counter()
    for k in range(rows):
        step1(model, data)  # positions, velocities, M and qfrc_bias at the current state
        if k > 0 and (
            sum(warn_stats[w].number for w in _UNSTABLE_WARNINGS) != baseline
            or not (np.isfinite(qpos).all() and np.isfinite(qvel).all())
        ):
            failed = k - 1
            break
        Q[k] = qpos[sel]
        V[k] = qvel[dof]
        P[k] = xpos
        Rm[k] = xmat
        e = q_ref[k] - Q[k]
        edot = qdot_ref[k] - V[k]
        if inv_dyn is None:
            # PD law u = K_p e + K_d ė [+ c + g − τ_passive] (PD + model feedforward).
            u = Kp * e + Kd * edot
        else:  # computed torque u = M(θ)(θ̈* + K̃_p e + K̃_d ė) [+ c + g − τ_passive]
            u = inv_dyn.torque(model, data, qddot_ref[k], qdot_ref[k], e, edot)
        if gravity_compensation:
            u += bias[dof] - passive[dof]
        np.clip(u, -lim, lim, out=u)
        U[k] = u
        if k == steps:
            break
        act.apply(data, u)
        step2(model, data)
        if progress is not None and k % every == 0:
            progress(k / steps)
    wall = time.perf_counter() - start

    def build(count: int) -> TrackingLog:
        return _make_log(
            robot, t[:count], Q[:count], V[:count], q_ref[:count], qdot_ref[:count],
            U[:count], _poses(P[:count], Rm[:count]), desired, lim, dt, Kp, Kd,
            gravity_compensation, wall, act.mode, feedforward or "bias",
        )

    if failed is not None:
        partial = build(failed + 1)
        said = [
            mujoco.mju_warningText(w, warn_stats[w].lastinfo)
            for w, before in zip(_UNSTABLE_WARNINGS, counts, strict=True)
            if warn_stats[w].number != before
        ]
        detail = " ".join(said) if said else "NaN/inf in qpos or qvel."
        raise SimulationError(
            f"MuJoCo simulation of {robot.name!r} became unstable at step {failed} "
            f"(t = {t[failed]:.4f} s, dt = {dt} s). MuJoCo: {detail} "
            "Lower kp/kd, reduce sim_dt, or keep the torque limits; "
            "the log up to the failure is in .partial.",
            partial=partial, step=failed, time=float(t[failed]),
        )
    if progress is not None:
        progress(1.0)
    log = build(rows)
    check_saturation(log, log.summary(), strict)
    return log


def _make_log(
    robot: Robot,
    t: np.ndarray,
    q: np.ndarray,
    qdot: np.ndarray,
    q_ref: np.ndarray,
    qdot_ref: np.ndarray,
    torque: np.ndarray,
    pose: np.ndarray,
    desired: Callable[[float], np.ndarray] | None,
    lim: np.ndarray,
    dt: float,
    kp: np.ndarray,
    kd: np.ndarray,
    gravity_compensation: bool,
    wall: float,
    actuation: str = "motors",
    feedforward: str = "bias",
) -> TrackingLog:
    """Assemble a TrackingLog, computing the FK-based errors in batch."""
    N = t.size
    planned = robot.fk(q_ref) if N else np.zeros((0, 4, 4))
    # Position error ‖p − p*‖ and rotation angle ‖log(RᵀR*)‖ (Lynch & Park eq. 3.58).
    pe_plan = np.linalg.norm(pose[:, :3, 3] - planned[:, :3, 3], axis=1)
    re_plan = rotation_angles(pose[:, :3, :3], planned[:, :3, :3])
    if desired is not None:
        g_des = np.array([np.asarray(desired(float(tk)), dtype=np.float64) for tk in t])
        g_des = g_des.reshape(N, *g_des.shape[1:]) if N else np.zeros((0, 4, 4))
        if g_des.shape != (N, 4, 4) or not np.all(np.isfinite(g_des)):
            raise InputError("desired", f"must return finite 4×4 poses, got shape "
                                        f"{g_des.shape[1:]}.")
        pe_des = np.linalg.norm(pose[:, :3, 3] - g_des[:, :3, 3], axis=1)
        re_des = rotation_angles(pose[:, :3, :3], g_des[:, :3, :3])
    else:
        g_des = None
        pe_des = np.full(N, np.nan)
        re_des = np.full(N, np.nan)
    return TrackingLog(
        t=t.copy(), q=q.copy(), qdot=qdot.copy(), q_ref=q_ref.copy(), qdot_ref=qdot_ref.copy(),
        torque=torque.copy(), pose=pose, pose_planned=planned, pose_desired=g_des,
        position_error_planned=pe_plan, rotation_error_planned=re_plan,
        position_error_desired=pe_des, rotation_error_desired=re_des,
        torque_limit=lim.copy(), joint_names=list(robot.joint_names), dt=dt, kp=kp.copy(),
        kd=kd.copy(), gravity_compensation=bool(gravity_compensation), wall_time=wall,
        robot_name=robot.name, actuation=actuation, feedforward=feedforward,
    )


__all__ = ["SaturationError", "SaturationWarning", "SimulationError", "TrackingLog",
           "rotation_angles", "track"]
