"""Paths from a function g(t), and the concatenation of paths."""

from __future__ import annotations

import bisect
from collections.abc import Callable, Sequence
from typing import cast

import numpy as np

from qprr import lie
from qprr.errors import InputError
from qprr.lie import rotation_angles
from qprr.paths.base import JOIN_TOL, Path
from qprr.timing import check_duration


class FunctionPath(Path):
    """A path given by a callable t ↦ g(t), with an analytic or numerical body twist.

    Without ``body_twist`` the twist is differentiated through the SE(3) log (second-order
    accurate, error O(h²) plus rounding ~ε·|p|/h):

        interior       ξ^b(t) ≈ log(g(t−h)⁻¹ g(t+h)) / 2h
        near t = 0     ξ^b(t) ≈ (4 log(g(t)⁻¹g(t+h)) − log(g(t)⁻¹g(t+2h))) / 2h
        near t = T     ξ^b(t) ≈ −(4 log(g(t)⁻¹g(t−h)) − log(g(t)⁻¹g(t−2h))) / 2h

    (the one-sided forms are the second-order differences of f(τ) = log(g(t)⁻¹g(t+τ)),
    f(0) = 0, f′(0) = ξ^b(t)), so ``pose`` is only called on [0, T].

    Args:
        pose: t ↦ 4×4 rigid transform, for t ∈ [0, duration].
        duration: T > 0, s.
        body_twist: Optional t ↦ (6,) exact body twist (v_b, ω_b), [ξ^b] = g⁻¹ġ.
        step: Difference step h, s; default 1e-6·max(1, T) (at most T/4).

    Raises:
        InputError: If ``pose``/``body_twist`` is not callable, or the duration/step is bad.
        NotRigidTransformError: When ``pose(t)`` returns a non-rigid matrix (the argument
            names t, e.g. ``"pose(t=0.35)"``).
    """

    def __init__(self, pose: Callable[[float], np.ndarray], duration: float,
                 body_twist: Callable[[float], np.ndarray] | None = None, *,
                 step: float | None = None) -> None:
        if not callable(pose):
            raise InputError("pose", f"expected a callable t ↦ 4×4 pose, got "
                                     f"{type(pose).__name__}.")
        if body_twist is not None and not callable(body_twist):
            raise InputError("body_twist", f"expected a callable t ↦ (6,) twist or None, got "
                                           f"{type(body_twist).__name__}.")
        self._pose_fn = pose
        self._twist_fn = body_twist
        self.duration = check_duration(duration)
        h = 1e-6 * max(1.0, self.duration) if step is None else check_duration(step, "step")
        self.step = min(h, self.duration / 4.0)

    def pose(self, t: float) -> np.ndarray:
        """g(t) from the callable, validated with :func:`qprr.lie.check_pose`."""
        tc = self._time(t)
        return cast(np.ndarray, lie.check_pose(self._pose_fn(tc), f"pose(t={tc:.9g})").copy())

    def body_twist(self, t: float) -> np.ndarray:
        """ξ^b(t): the given callable's, or the log difference of the class docstring."""
        tc = self._time(t)
        if self._twist_fn is not None:
            return cast(np.ndarray, lie.check_vector(self._twist_fn(tc), 6,
                                                     f"body_twist(t={tc:.9g})").copy())
        h, T = self.step, self.duration
        if tc - h >= 0.0 and tc + h <= T:
            # central: log(g(t−h)⁻¹ g(t+h)) / 2h
            return lie.log(lie.inverse(self.pose(tc - h)) @ self.pose(tc + h)) / (2.0 * h)
        g_inv = lie.inverse(self.pose(tc))
        sign = 1.0 if tc + 2.0 * h <= T else -1.0
        f1 = lie.log(g_inv @ self.pose(tc + sign * h))
        f2 = lie.log(g_inv @ self.pose(tc + sign * 2.0 * h))
        # one-sided second-order difference
        return cast(np.ndarray, sign * (4.0 * f1 - f2) / (2.0 * h))


class PiecewisePath(Path):
    """Paths played one after the other; each must start where the previous one ends.

    Segment i covers [T_i, T_i + duration_i) with T_i the sum of the earlier durations;
    the pose and twists are the segment's at the local time t − T_i. At a join the twist is
    the next segment's (right-continuous); t = duration belongs to the last segment.

    Args:
        paths: One or more :class:`Path` objects.
        tol: Largest accepted max |g_end − g_start| (entries of the 4×4 matrices) at a join.

    Raises:
        InputError: If ``paths`` is empty or holds a non-Path (argument ``"paths[i]"``), or
            a join is discontinuous (argument ``"paths[i]"``, the segment that starts off).
    """

    def __init__(self, paths: Sequence[Path], *, tol: float = JOIN_TOL) -> None:
        segments = list(paths)
        if not segments:
            raise InputError("paths", "need at least one path.")
        for i, p in enumerate(segments):
            if not isinstance(p, Path):
                raise InputError(f"paths[{i}]", f"expected a qprr.paths.Path, got "
                                                f"{type(p).__name__}.")
        durations = np.array([p.duration for p in segments])
        starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
        for i in range(1, len(segments)):
            g_end = segments[i - 1].pose(segments[i - 1].duration)
            g_start = segments[i].pose(0.0)
            gap = float(np.max(np.abs(g_end - g_start)))
            if not gap <= tol:
                dp = float(np.linalg.norm(g_end[:3, 3] - g_start[:3, 3]))
                dth = float(rotation_angles(g_end[:3, :3].T @ g_start[:3, :3]))
                raise InputError(
                    f"paths[{i}]",
                    f"join {i} (t = {starts[i]:.6g} s) is discontinuous: paths[{i - 1}] ends at "
                    f"p = {np.round(g_end[:3, 3], 9).tolist()} but paths[{i}] starts at "
                    f"p = {np.round(g_start[:3, 3], 9).tolist()} (position gap {dp:.3e} m, "
                    f"rotation gap {dth:.3e} rad, max |Δg| = {gap:.3e} > tol = {tol:.0e}). "
                    "Start each path at the previous one's end pose, e.g. "
                    "StraightLine(prev.pose(prev.duration), ...) or Circle.from_start(...).")
        self.segments: tuple[Path, ...] = tuple(segments)
        self.starts = starts
        self._start_list = starts.tolist()
        self.duration = float(np.sum(durations))

    @property
    def join_times(self) -> np.ndarray:
        """Times of the joins T_1, …, T_{m−1}, s."""
        return cast(np.ndarray, self.starts[1:].copy())

    def locate(self, t: float) -> tuple[int, float]:
        """(segment index i, local time t − T_i clamped to [0, duration_i]) for time t."""
        tc = self._time(t)
        i = min(max(bisect.bisect_right(self._start_list, tc) - 1, 0), len(self.segments) - 1)
        seg = self.segments[i]
        return i, min(max(tc - float(self.starts[i]), 0.0), seg.duration)

    def pose(self, t: float) -> np.ndarray:
        """g(t) of the segment containing t."""
        i, tl = self.locate(t)
        return self.segments[i].pose(tl)

    def body_twist(self, t: float) -> np.ndarray:
        """ξ^b(t) of the segment containing t (right-continuous at joins)."""
        i, tl = self.locate(t)
        return self.segments[i].body_twist(tl)

    def spatial_twist(self, t: float) -> np.ndarray:
        """ξ^s(t) of the segment containing t (right-continuous at joins)."""
        i, tl = self.locate(t)
        return self.segments[i].spatial_twist(tl)

    def _locate_batch(self, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`locate` at K clamped times: segment indices (K,) and local times (K,)."""
        i = np.clip(np.searchsorted(self.starts, tc, side="right") - 1, 0,
                    len(self.segments) - 1)
        durations = np.array([seg.duration for seg in self.segments])
        return i, np.minimum(np.maximum(tc - self.starts[i], 0.0), durations[i])

    def _pose_batch(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`pose` at K clamped times, each segment's times in one batch."""
        return self._per_segment(tc, (4, 4), lambda seg, tl: seg._poses_at(tl))

    def _body_twist_batch(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`body_twist` at K clamped times, each segment's times in one batch."""
        return self._per_segment(tc, (6,), lambda seg, tl: seg._body_twists_at(tl))

    def _per_segment(self, tc: np.ndarray, shape: tuple[int, ...],
                     batch: Callable[[Path, np.ndarray], np.ndarray]) -> np.ndarray:
        index, local = self._locate_batch(tc)
        out = np.empty((tc.size, *shape))
        for i in np.unique(index).tolist():
            rows = index == i
            out[rows] = batch(self.segments[i], local[rows])
        return out

    def __repr__(self) -> str:
        kinds = [type(s).__name__ for s in self.segments]
        text = ", ".join(kinds) if len(kinds) <= 4 else f"{kinds[0]}, ... ({len(kinds)} segments)"
        return f"PiecewisePath([{text}], duration={self.duration:.6g})"


# ---------------------------------------------------------------------- joint space


__all__ = ["FunctionPath", "PiecewisePath"]
