"""The record of one MuJoCo tracking run (:class:`TrackingLog`): metrics, export, save/load.

:func:`qprr.track` returns it; it lives in its own module so that the tracker
(:mod:`qprr.track`) holds only the simulation.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from qprr.records import Summary, columns, dataframe, load_npz, save_npz, write_csv
from qprr.reprs import short_repr

#: Why the ``*_desired`` metrics are absent from :meth:`TrackingLog.summary` without ``desired``.
NO_DESIRED = ("no desired task-space motion was given: pass track(robot, reference, "
              "desired=path) (a path, Waypoints or a callable t ↦ g*(t))")


def _rms(a: np.ndarray) -> float:
    """Root mean square √(mean a²) over every entry, ignoring NaN; nan when empty."""
    a = np.asarray(a, dtype=np.float64)
    if a.size == 0 or np.all(np.isnan(a)):
        return float("nan")
    return float(np.sqrt(np.nanmean(a**2)))


def _max(a: np.ndarray) -> float:
    """max |a| over every entry, ignoring NaN; nan when empty."""
    a = np.asarray(a, dtype=np.float64)
    if a.size == 0 or np.all(np.isnan(a)):
        return float("nan")
    return float(np.nanmax(np.abs(a)))


@dataclass
class TrackingLog:
    """One MuJoCo tracking run, recorded at every simulation step k = 0..N−1.

    Row k is the state at t_k *before* step k and the torque applied during it (the last row
    is the final state, with the torque the controller would command there).

    Attributes:
        t: Simulation times (N,), s (on the reference's clock: t_0 = reference.t_start).
        q, qdot: Actual joint positions and velocities θ(t_k), θ̇(t_k) (N, n).
        q_ref, qdot_ref: Reference θ*(t_k), θ̇*(t_k) (N, n).
        torque: Joint torques τ_k applied (after saturation) (N, n), N m.
        pose: Actual end-effector poses from MuJoCo's site frame (N, 4, 4).
        pose_planned: g(θ*(t_k)), forward kinematics of the reference (N, 4, 4).
        pose_desired: g*(t_k) from the ``desired`` callable (N, 4, 4), or None.
        position_error_planned: ‖p(θ_k) − p(θ*_k)‖ (N,), m.
        rotation_error_planned: ‖log(R(θ_k)ᵀ R(θ*_k))‖ (N,), rad.
        position_error_desired: ‖p(θ_k) − p*(t_k)‖ (N,), m; nan without ``desired``.
        rotation_error_desired: ‖log(R(θ_k)ᵀ R*(t_k))‖ (N,), rad; nan without ``desired``.
        torque_limit: Saturation limit per joint (n,), N m (inf when unlimited).
        joint_names: Names of the n joints.
        dt: Simulation timestep, s.
        kp, kd: The PD gains used (n,).
        gravity_compensation: Whether c(θ, θ̇) + g(θ) was fed forward.
        wall_time: Wall-clock seconds spent in the simulation loop.
        robot_name: Name of the robot model.
        actuation: How τ entered MuJoCo: ``"motors"`` or ``"applied"`` (``qfrc_applied``).
        feedforward: ``"bias"`` (PD + bias compensation) or ``"inverse_dynamics"``.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    q_ref: np.ndarray
    qdot_ref: np.ndarray
    torque: np.ndarray
    pose: np.ndarray
    pose_planned: np.ndarray
    pose_desired: np.ndarray | None
    position_error_planned: np.ndarray
    rotation_error_planned: np.ndarray
    position_error_desired: np.ndarray
    rotation_error_desired: np.ndarray
    torque_limit: np.ndarray = field(default_factory=lambda: np.zeros(0))
    joint_names: list[str] = field(default_factory=list)
    dt: float = float("nan")
    kp: np.ndarray = field(default_factory=lambda: np.zeros(0))
    kd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gravity_compensation: bool = True
    wall_time: float = float("nan")
    robot_name: str = ""
    actuation: str = "motors"
    feedforward: str = "bias"

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def duration(self) -> float:
        """Simulated time t[-1] − t[0], s."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def joint_error(self) -> np.ndarray:
        """θ*(t_k) − θ(t_k) (N, n)."""
        return np.asarray(self.q_ref - self.q)

    def __repr__(self) -> str:
        values: dict[str, Any] = {"robot": self.robot_name, "samples": len(self), "n": self.n}
        if self.t.size:
            values["t"] = [float(self.t[0]), float(self.t[-1])]
        values["dt"] = self.dt
        values["desired"] = self.pose_desired is not None
        if self.position_error_planned.size and np.isfinite(self.position_error_planned).any():
            values["max_position_error_planned"] = float(np.nanmax(self.position_error_planned))
        return short_repr(self, values)

    # -- export ---------------------------------------------------------------------------

    def columns(self) -> dict[str, np.ndarray]:
        """Named (N,) columns: ``t``, ``q_<joint>``, ``qdot_<joint>``, ``q_ref_<joint>``,
        ``qdot_ref_<joint>``, ``torque_<joint>`` and the four end-effector errors."""
        blocks = {"t": self.t, "q": self.q, "qdot": self.qdot, "q_ref": self.q_ref,
                  "qdot_ref": self.qdot_ref, "torque": self.torque,
                  "position_error_planned": self.position_error_planned,
                  "rotation_error_planned": self.rotation_error_planned,
                  "position_error_desired": self.position_error_desired,
                  "rotation_error_desired": self.rotation_error_desired}
        return columns(blocks, self.joint_names, self.n)

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`columns` as CSV (17 significant digits: an exact float64 round trip)."""
        return write_csv(self.columns(), path)

    def to_dataframe(self) -> Any:
        """:meth:`columns` as a ``pandas.DataFrame`` (needs pandas: ``qprr[dataframe]``)."""
        return dataframe(self.columns(), "TrackingLog.to_dataframe()")

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save every field to an ``.npz`` file (no pickle); :meth:`load` restores it bitwise."""
        return save_npz(self, path, "TrackingLog")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TrackingLog:
        """Read a log written by :meth:`save`."""
        return load_npz(cls, path, "TrackingLog")

    def head(self, k: int) -> TrackingLog:
        """The first k samples (every per-sample array cut alike)."""
        cut: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == self.t.size:
                cut[f.name] = v[:k]
        return replace(self, **cut)

    def summary(self) -> Summary:
        """Tracking metrics as plain floats (and per-joint lists).

        Keys: ``rms_joint_error``/``max_joint_error`` (rad, over all joints and samples),
        ``rms_position_error_planned``/``max_position_error_planned`` (m),
        ``rms_rotation_error_planned``/``max_rotation_error_planned`` (rad), the same with
        ``_desired`` (absent without a desired motion: ``summary.missing`` and the KeyError
        of ``summary[key]`` say why), ``peak_torque`` (max |τ|, N m),
        ``peak_torque_per_joint`` and ``peak_torque_ratio`` (max_k |τ_i| / τ_max,i per joint;
        nan for unlimited joints), ``max_torque_ratio``, ``saturation_fraction`` (share of
        samples with some joint at its limit), ``samples``, ``dt``, ``duration`` (simulated s),
        ``wall_time`` (s) and ``real_time_factor`` (simulated s per wall-clock s).
        """
        e = self.joint_error
        peak = np.max(np.abs(self.torque), axis=0) if len(self) else np.full(self.n, np.nan)
        lim = self.torque_limit if self.torque_limit.size == self.n else np.full(self.n, np.inf)
        finite = np.isfinite(lim) & (lim > 0)
        ratio = np.where(finite, peak / np.where(finite, lim, 1.0), np.nan)
        if len(self) and np.any(finite):
            at_limit = np.abs(self.torque[:, finite]) >= lim[finite] * (1.0 - 1e-9)
            saturation = float(np.mean(np.any(at_limit, axis=1)))
        else:
            saturation = 0.0
        wall = self.wall_time
        values: dict[str, Any] = {
            "samples": len(self),
            "dt": self.dt,
            "duration": self.duration,
            "rms_joint_error": _rms(e),
            "max_joint_error": _max(e),
            "rms_position_error_planned": _rms(self.position_error_planned),
            "max_position_error_planned": _max(self.position_error_planned),
            "rms_rotation_error_planned": _rms(self.rotation_error_planned),
            "max_rotation_error_planned": _max(self.rotation_error_planned),
            "peak_torque": _max(self.torque),
            "peak_torque_per_joint": [float(x) for x in peak],
            "peak_torque_ratio": [float(x) for x in ratio],
            "max_torque_ratio": float(np.nanmax(ratio)) if np.any(finite) else float("nan"),
            "saturation_fraction": saturation,
            "wall_time": wall,
            "real_time_factor": self.duration / wall if wall > 0 else float("nan"),
        }
        desired = ("rms_position_error_desired", "max_position_error_desired",
                   "rms_rotation_error_desired", "max_rotation_error_desired")
        missing: dict[str, str] = {}
        if self.pose_desired is None:
            missing.update(dict.fromkeys(desired, NO_DESIRED))
        else:
            values["rms_position_error_desired"] = _rms(self.position_error_desired)
            values["max_position_error_desired"] = _max(self.position_error_desired)
            values["rms_rotation_error_desired"] = _rms(self.rotation_error_desired)
            values["max_rotation_error_desired"] = _max(self.rotation_error_desired)
        return Summary(values, missing)


__all__ = ["NO_DESIRED", "TrackingLog"]
