"""How :func:`qprr.track` puts its joint torques into MuJoCo, and what it feeds forward.

Two actuation modes:

* ``"motors"``: every planned joint has a torque actuator (MuJoCo's ``<motor>``: no
  dynamics, fixed gain, no bias); the torque τ_i goes in as ctrl = τ_i / (gain · gear).
* ``"applied"``: any other arm, for instance a MuJoCo Menagerie arm with position servos
  (``<position>``/``<general biastype="affine">``). The simulation runs on a private copy of the
  model in which the actuators of the planned joints are switched off (gain and bias zeroed);
  τ goes in through ``qfrc_applied``. Every other actuator (a gripper) keeps working and holds
  the ``ctrl_ref`` of the robot's keyframe.

``"auto"`` picks ``"motors"`` when every planned joint has a motor, ``"applied"`` otherwise.

Two control laws (e = θ* − θ, ė = θ̇* − θ̇, b = qfrc_bias − qfrc_passive at the planned dofs):

* PD with bias compensation: τ = K_p e + K_d ė + b.
* ``feedforward="inverse_dynamics"`` (computed torque): τ = M(θ)(θ̈* + K̃_p e + K̃_d ė) + b with
  M(θ) MuJoCo's joint-space inertia (``mj_mulM``, armature included) and the acceleration
  gains K̃ = K / m, m the robots's effective inertia at home (so the default gains give
  K̃_p = ω², K̃_d = 2ω). With an implicit integrator the model's joint damping D enters the
  step as (M + h D) qacc, so h D a is added to τ as well; joints with dry friction
  (``frictionloss`` f, a constraint force MuJoCo does not put in qfrc_passive) get
  f tanh(θ̇*/v_f) on top.
"""

from __future__ import annotations

import copy
import warnings
from typing import TYPE_CHECKING, Any, cast

import mujoco
import numpy as np

from qprr import model_info as mi
from qprr.errors import InputError, ModelError, QprrError
from qprr.robot import Robot

if TYPE_CHECKING:
    from qprr.tracklog import TrackingLog

ACTUATIONS = ("auto", "motors", "applied")
FEEDFORWARDS = (None, "bias", "inverse_dynamics")

#: A run with some joint at its torque limit in more than this share of samples warns.
SATURATION_WARN = 0.5

#: Velocity scale v_f (rad/s or m/s) of the smoothed sign in the friction feed-forward.
FRICTION_VELOCITY = 0.01

_IMPLICIT = (int(mujoco.mjtIntegrator.mjINT_IMPLICIT), int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST))


class SaturationWarning(UserWarning):
    """Tracking spent most of the run at the torque limits (see ``saturation_fraction``)."""


class SaturationError(QprrError):
    """Raised instead of :class:`SaturationWarning` when ``track(..., strict=True)``.

    Attributes:
        partial: The full :class:`qprr.TrackingLog` of the saturated run.
        fraction: Share of samples with some joint at its torque limit.
    """

    def __init__(self, message: str, partial: TrackingLog, fraction: float) -> None:
        self.partial = partial
        self.fraction = float(fraction)
        super().__init__(message)


def motor_map(model: mujoco.MjModel, joints: np.ndarray, names: list[str],
              *, required: bool) -> tuple[np.ndarray, np.ndarray] | None:
    """The motor actuator of each planned joint and its scale gain · gear (τ = scale · ctrl).

    Returns None when some joint has no motor and not ``required``.

    Raises:
        ModelError: ``required`` and a joint without a motor (the message names them).
    """
    act = np.full(len(joints), -1, dtype=np.int64)
    scale = np.zeros(len(joints))
    for i, j in enumerate(joints):
        for a in mi.joint_actuators(model, int(j)):
            s = float(model.actuator_gear[a, 0] * model.actuator_gainprm[a, 0])
            if mi.is_motor(model, a) and s != 0.0:
                act[i], scale[i] = a, s
                break
    if np.any(act < 0):
        if not required:
            return None
        bad = [names[i] for i in np.flatnonzero(act < 0)]
        raise ModelError(f"joints {bad} have no torque (motor) actuator; actuation='motors' "
                         "needs one <motor joint=... gear=...> per joint (use "
                         "actuation='applied' or 'auto' to drive them through qfrc_applied).")
    return act, scale


class Actuator:
    """The actuation of one tracking run: the model to simulate and how τ enters it.

    Attributes:
        mode: ``"motors"`` or ``"applied"``.
        model: The model to simulate (a private copy in ``"applied"`` mode or with a new
            timestep; the robot's own model otherwise).
        disabled: Names of the actuators switched off (``"applied"`` mode).
    """

    def __init__(self, robot: Robot, mode: str, timestep: float | None) -> None:
        if mode not in ACTUATIONS:
            raise InputError("actuation", f"expected one of {ACTUATIONS}, got {mode!r}.")
        model = robot.model
        joints = robot._joint_ids
        names = robot.joint_names
        motors = motor_map(model, joints, names, required=mode == "motors")
        self.mode = "motors" if motors is not None and mode != "applied" else "applied"
        self.disabled: list[str] = []
        if self.mode == "applied" or timestep is not None:
            model = copy.copy(model)
        if timestep is not None:
            model.opt.timestep = timestep
        if self.mode == "applied":
            for j in joints:
                for a in mi.joint_actuators(model, int(j)):
                    model.actuator_gainprm[a] = 0.0
                    model.actuator_biasprm[a] = 0.0
                    self.disabled.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                                           a) or f"#{a}")
            self._act, self._scale = None, None
        else:
            self._act, self._scale = motors  # type: ignore[misc]
        self.model = model
        self._dofs = robot._dsel

    def apply(self, data: mujoco.MjData, tau: np.ndarray) -> None:
        """Put the joint torques τ (n,) into ``data`` for the next ``mj_step2``."""
        if self._act is not None:
            data.ctrl[self._act] = tau / self._scale  # actuator_force = gain·gear·ctrl
        else:
            data.qfrc_applied[self._dofs] = tau


class InverseDynamics:
    """τ = M(θ)(θ̈* + K̃_p e + K̃_d ė) (+ h D a for implicit integrators); the caller adds b."""

    def __init__(self, model: mujoco.MjModel, robot: Robot, kp: np.ndarray,
                 kd: np.ndarray) -> None:
        m = robot.inertia
        self.kp_acc, self.kd_acc = kp / m, kd / m
        self._dofs = robot._dsel
        self._a = np.zeros(model.nv)
        self._Ma = np.zeros(model.nv)
        dofs = robot.dof_adr
        implicit = int(model.opt.integrator) in _IMPLICIT
        self._hD = model.opt.timestep * model.dof_damping[dofs] if implicit else None
        friction = model.dof_frictionloss[dofs]
        self._friction = friction.copy() if np.any(friction > 0) else None

    def torque(self, model: mujoco.MjModel, data: mujoco.MjData, qddot_ref: np.ndarray,
               qdot_ref: np.ndarray, e: np.ndarray, edot: np.ndarray) -> np.ndarray:
        """M(θ) a with a = θ̈* + K̃_p e + K̃_d ė at the planned dofs (M from the last
        ``mj_step1``), plus the dry friction f tanh(θ̇*/v_f) of joints with ``frictionloss``."""
        a = qddot_ref + self.kp_acc * e + self.kd_acc * edot
        self._a[self._dofs] = a
        mujoco.mj_mulM(model, data, self._Ma, self._a)
        tau = self._Ma[self._dofs].copy()
        if self._hD is not None:
            tau += self._hD * a
        if self._friction is not None:
            tau += self._friction * np.tanh(qdot_ref / FRICTION_VELOCITY)
        return cast(np.ndarray, tau)


def check_saturation(log: TrackingLog, summary: dict[str, Any], strict: bool) -> None:
    """Warn (or raise :class:`SaturationError` when ``strict``) if the run sat at a torque
    limit in more than :data:`SATURATION_WARN` of its samples."""
    frac = float(summary.get("saturation_fraction", 0.0))
    if frac <= SATURATION_WARN:
        return
    ratio = np.asarray(summary.get("peak_torque_ratio", []), dtype=np.float64)
    names = [n for n, r in zip(log.joint_names, ratio, strict=False)
             if np.isfinite(r) and r >= 1.0 - 1e-9]
    msg = (f"tracking of {log.robot_name!r} was at a torque limit in {100 * frac:.0f} % of "
           f"the samples (joints {names}): the errors it reports are those of a saturated "
           "controller. Lower kp/kd, slow the motion down, or raise torque_limits.")
    if strict:
        raise SaturationError(msg, partial=log, fraction=frac)
    warnings.warn(msg, SaturationWarning, stacklevel=3)


__all__ = ["ACTUATIONS", "SATURATION_WARN", "Actuator", "InverseDynamics", "SaturationError",
           "SaturationWarning", "check_saturation", "motor_map"]
