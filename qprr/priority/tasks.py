r"""The levels of a priority plan: what each task asks of the joint rates along a trajectory.

A :class:`Task` gives, at time t and configuration θ, its Jacobian J_k(θ) and desired rate
ξ_k(t, θ): one level (J_k, ξ_k) of :func:`qprr.solve_priority`. The end-effector tasks are
frame-independent, so that a level that gives way does not move the frame of the others:

* :class:`PositionTask`: ṗ = R J^b_v θ̇ (the world-frame velocity of the end-effector origin),
  ξ = ṗ*(t) + K(p*(t) − p(θ)), with ṗ* = R* v*_b from the path's body twist;
* :class:`OrientationTask`: ω_s = R J^b_ω θ̇ (the spatial angular velocity),
  ξ = R*ω*_b + K·log(R*Rᵀ)^∨;
* :class:`PostureTask`: θ̇ itself, J = I, ξ = K(θ_rest − θ) (a joint-space spring).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qprr.errors import InputError
from qprr.lie import rotation_log
from qprr.validation import check_scalar, finite_array


class Task(ABC):
    """One level of a priority plan: (J_k(θ), ξ_k(t, θ)) (see the module docstring).

    Subclass it and define :meth:`evaluate`; give it a ``path`` attribute (a qprr path) when it
    follows one, so that the plan takes its times and its desired poses from it.
    """

    #: The task's name in reports and plots.
    name: str = "task"
    #: The path it follows, or None.
    path: Any = None

    @abstractmethod
    def evaluate(self, t: float, q: np.ndarray, g: np.ndarray,
                 J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J_k, ξ_k) at time t and configuration q, given the end-effector pose g = g(q) and
        its body Jacobian J = J^b(q) (6×n, rows (v, ω), g⁻¹ġ = J^bθ̇)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


def _check_path(path: Any) -> Any:
    if not (hasattr(path, "pose") and hasattr(path, "body_twist")):
        raise InputError("path", f"expected a qprr path (StraightLine, Circle, ...), got "
                                 f"{type(path).__name__}.")
    return path


class _PathTask(Task):
    """A task that follows a qprr path with a proportional correction of gain K ≥ 0 (1/s)."""

    def __init__(self, path: Any, gain: float = 0.0) -> None:
        self.path = _check_path(path)
        self.gain = check_scalar(gain, "gain", low=0.0, unit="1/s")


class PositionTask(_PathTask):
    """The end-effector origin follows p*(t): J = R J^b_v (3×n), ξ = ṗ*(t) + K(p* − p).

    Args:
        path: The qprr path whose position p*(t) to follow.
        gain: K ≥ 0 (1/s), the closed-loop correction of the position error.
    """

    name = "position"

    def evaluate(self, t: float, q: np.ndarray, g: np.ndarray,
                 J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """ṗ = R J^b_v θ̇ (world-frame velocity of the origin) and ṗ* = R*v*_b + K(p* − p)."""
        g_des = self.path.pose(t)
        xi_b = self.path.body_twist(t)
        target = g_des[:3, :3] @ xi_b[:3] + self.gain * (g_des[:3, 3] - g[:3, 3])
        return g[:3, :3] @ J[:3], target


class OrientationTask(_PathTask):
    """The end-effector orientation follows R*(t): J = R J^b_ω (3×n, the spatial angular
    velocity), ξ = R*ω*_b + K·log(R*Rᵀ)^∨.

    Args:
        path: The qprr path whose orientation R*(t) to follow.
        gain: K ≥ 0 (1/s), the closed-loop correction of the orientation error.
    """

    name = "orientation"

    def evaluate(self, t: float, q: np.ndarray, g: np.ndarray,
                 J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """ω_s = R J^b_ω θ̇ and ω*_s = R*ω*_b + K·log(R*Rᵀ)^∨ (spatial angular velocities)."""
        g_des = self.path.pose(t)
        xi_b = self.path.body_twist(t)
        R, R_des = g[:3, :3], g_des[:3, :3]
        target = R_des @ xi_b[3:]
        if self.gain:
            target = target + self.gain * rotation_log(R_des @ R.T)
        return R @ J[3:], target


class PostureTask(Task):
    """A joint-space spring towards θ_rest: J = I (n×n), ξ = K(θ_rest − θ).

    Args:
        q_rest: The rest configuration (n,).
        gain: K ≥ 0 (1/s).
    """

    name = "posture"

    def __init__(self, q_rest: ArrayLike, gain: float = 1.0) -> None:
        self.q_rest = finite_array(q_rest, "q_rest", ndim=1)
        self.gain = check_scalar(gain, "gain", low=0.0, unit="1/s")

    def evaluate(self, t: float, q: np.ndarray, g: np.ndarray,
                 J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """J = I, ξ = K(θ_rest − θ)."""
        if self.q_rest.shape != q.shape:
            raise InputError("q_rest", f"has {self.q_rest.size} joints, the robot {q.size}.")
        return np.eye(q.size), self.gain * (self.q_rest - q)


__all__ = ["OrientationTask", "PositionTask", "PostureTask", "Task"]
