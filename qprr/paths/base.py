"""The task-space path contract: g(t), its body and spatial twists, and its samples."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import cast

import numpy as np

from qprr import lie
from qprr.errors import InputError
from qprr.timing import sample_times
from qprr.validation import FRAMES, check_choice
from qprr.waypoints import Waypoints

#: A relative rotation this close to π (rad) between a line's end poses is rejected.
LINE_PI_TOL = 1e-6

#: Default tolerance on max |g_end − g_start| at the joins of a :class:`PiecewisePath`.
JOIN_TOL = 1e-9


def _rotation(R: np.ndarray, name: str) -> np.ndarray:
    """Validate a 3×3 rotation matrix via :func:`qprr.lie.check_pose`."""
    a = np.asarray(R, dtype=np.float64)
    if a.shape != (3, 3):
        raise InputError(name, f"expected a 3×3 rotation matrix, got shape {a.shape}.")
    g = np.eye(4)
    g[:3, :3] = a
    lie.check_pose(g, name)
    return cast(np.ndarray, a.copy())


def _pose(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    g = np.eye(4)
    g[:3, :3] = R
    g[:3, 3] = p
    return g


class Path(ABC):
    """A continuous task-space path g(t) ∈ SE(3), t ∈ [0, duration].

    Subclasses implement :meth:`pose` and :meth:`body_twist` (exact ξ^b = g⁻¹ġ); the rest
    follows. ``t_start`` is 0 and ``t_end`` is ``duration``.
    """

    duration: float

    @property
    def t_start(self) -> float:
        """0.0."""
        return 0.0

    @property
    def t_end(self) -> float:
        """The duration."""
        return self.duration

    def _time(self, t: float) -> float:
        """t as a finite float clamped to [0, duration]."""
        try:
            x = float(t)
        except (TypeError, ValueError):
            raise InputError("t", f"expected a scalar time in seconds, got {t!r}; use poses() "
                                  "or twists() for arrays.") from None
        if not math.isfinite(x):
            raise InputError("t", f"must be finite, got {x!r}.")
        return min(max(x, 0.0), self.duration)

    @abstractmethod
    def pose(self, t: float) -> np.ndarray:
        """g(t), a 4×4 rigid transform."""

    @abstractmethod
    def body_twist(self, t: float) -> np.ndarray:
        """ξ^b(t) = (v_b, ω_b), [ξ^b] = g⁻¹ġ (Lynch & Park §3.3.2), shape (6,)."""

    def spatial_twist(self, t: float) -> np.ndarray:
        """ξ^s(t) = Ad_{g(t)} ξ^b(t), [ξ^s] = ġg⁻¹ (Lynch & Park §3.3.2), shape (6,)."""
        return cast(np.ndarray, lie.adjoint(self.pose(t)) @ self.body_twist(t))

    def twist(self, t: float, frame: str = "body") -> np.ndarray:
        """:meth:`body_twist` or :meth:`spatial_twist` by ``frame`` ("body" | "spatial")."""
        check_choice(frame, FRAMES, "frame")
        return self.body_twist(t) if frame == "body" else self.spatial_twist(t)

    def poses(self, ts: Sequence[float] | np.ndarray) -> np.ndarray:
        """g(t) at each time of ``ts``, shape (len(ts), 4, 4): the same floats as
        :meth:`pose` at each time (computed in one batch where the path has one)."""
        return self._poses_at(self._times(ts))

    def twists(self, ts: Sequence[float] | np.ndarray, frame: str = "body") -> np.ndarray:
        """ξ(t) at each time of ``ts`` in ``frame``, shape (len(ts), 6): the same floats as
        :meth:`twist` at each time (the body twists in one batch where the path has one)."""
        check_choice(frame, FRAMES, "frame")
        tc = self._times(ts)
        if frame == "body":
            return self._body_twists_at(tc)
        return np.array([self.spatial_twist(t) for t in tc.tolist()]).reshape(tc.size, 6)

    def _times(self, ts: Sequence[float] | np.ndarray) -> np.ndarray:
        """ts as a 1-D float64 array of finite times clamped to [0, duration] (:meth:`_time`
        on each)."""
        a = np.atleast_1d(np.asarray(ts, dtype=np.float64))
        if a.ndim != 1:
            raise InputError("ts", f"expected a 1-D array of times, got shape {a.shape}.")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise InputError("t", f"must be finite, got {float(a[bad[0]])!r}.")
        return np.clip(a, 0.0, self.duration)

    def _poses_at(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`pose` at the clamped times tc: the batch, unless a subclass overrides
        :meth:`pose` below the class that batches it (then one time at a time)."""
        if _batch_is_own(type(self), "pose", "_pose_batch"):
            return self._pose_batch(tc)
        return Path._pose_batch(self, tc)

    def _body_twists_at(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`body_twist` at the clamped times tc, as :meth:`_poses_at`."""
        if _batch_is_own(type(self), "body_twist", "_body_twist_batch"):
            return self._body_twist_batch(tc)
        return Path._body_twist_batch(self, tc)

    def _pose_batch(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`pose` at the clamped times tc (K,), (K, 4, 4); subclasses batch it."""
        return np.array([self.pose(t) for t in tc.tolist()]).reshape(tc.size, 4, 4)

    def _body_twist_batch(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`body_twist` at the clamped times tc (K,), (K, 6); subclasses batch it."""
        return np.array([self.body_twist(t) for t in tc.tolist()]).reshape(tc.size, 6)

    def sample(self, dt: float) -> Waypoints:
        """Waypoints at t = 0, dt, 2dt, …, and exactly ``duration`` last.

        A final step shorter than 1e-6·dt is merged into the previous one
        (see :func:`qprr.timing.sample_times`).

        Raises:
            InputError: If dt is not finite and > 0.
        """
        ts = sample_times(self.duration, dt)
        return Waypoints(ts, self.poses(ts))


def _batch_is_own(cls: type, scalar: str, batch: str) -> bool:
    """Does ``cls``'s batch method come from the class that defines its scalar method, or from
    a subclass of it? (A subclass that overrides only the scalar method is not batched.)"""
    def owner(name: str) -> type:
        return next(c for c in cls.__mro__ if name in c.__dict__)

    return issubclass(owner(batch), owner(scalar))


__all__ = ["JOIN_TOL", "LINE_PI_TOL", "Path"]
