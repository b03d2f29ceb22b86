"""Continuous reference motions: task-space paths g(t) ∈ SE(3) and joint-space motions θ(t).

Every task-space :class:`Path` gives, for t ∈ [0, duration],

* ``pose(t)``: g(t) = [[R, p], [0, 1]], a 4×4 float64 rigid transform;
* ``body_twist(t)``: ξ^b = (v_b, ω_b) with [ξ^b] = g⁻¹ġ (Lynch & Park §3.3.2), exact;
* ``spatial_twist(t)``: ξ^s = (v_s, ω_s) with [ξ^s] = ġg⁻¹ = Ad_g ξ^b;
* ``sample(dt)``: the :class:`qprr.waypoints.Waypoints` at t = 0, dt, 2dt, …, duration.

Times outside [0, duration] are clamped (the pose holds its end value).

Paths: :class:`StraightLine` (screw or decoupled), :class:`Circle`, :class:`FunctionPath`
(any callable, twist by differentiation through the SE(3) log) and :class:`PiecewisePath`
(concatenation). Joint-space motions :class:`JointLine` and :class:`JointSplineMotion` satisfy
:class:`qprr.trajectory.JointReference` and sample to a :class:`qprr.trajectory.JointTrajectory`.
"""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence

import numpy as np
from scipy.interpolate import CubicSpline

from qprr import lie
from qprr.errors import InputError
from qprr.timing import TimeScaling, TimingSpec, check_duration, sample_times, time_scaling
from qprr.trajectory import JointTrajectory, PiecewiseReference
from qprr.waypoints import FRAMES, Waypoints, rotation_angles

#: A relative rotation this close to π (rad) between a line's end poses is rejected.
LINE_PI_TOL = 1e-6

#: Default tolerance on max |g_end − g_start| at the joins of a :class:`PiecewisePath`.
JOIN_TOL = 1e-9


def _check_choice(value: str, valid: tuple[str, ...], name: str) -> str:
    if value not in valid:
        raise InputError(name, f"unknown {name} {value!r}; valid values are {list(valid)}.")
    return value


def _rotation(R: np.ndarray, name: str) -> np.ndarray:
    """Validate a 3×3 rotation matrix via :func:`qprr.lie.check_pose`."""
    a = np.asarray(R, dtype=np.float64)
    if a.shape != (3, 3):
        raise InputError(name, f"expected a 3×3 rotation matrix, got shape {a.shape}.")
    g = np.eye(4)
    g[:3, :3] = a
    lie.check_pose(g, name)
    return a.copy()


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
        return lie.adjoint(self.pose(t)) @ self.body_twist(t)

    def twist(self, t: float, frame: str = "body") -> np.ndarray:
        """:meth:`body_twist` or :meth:`spatial_twist` by ``frame`` ("body" | "spatial")."""
        _check_choice(frame, FRAMES, "frame")
        return self.body_twist(t) if frame == "body" else self.spatial_twist(t)

    def poses(self, ts: Sequence[float] | np.ndarray) -> np.ndarray:
        """g(t) at each time of ``ts``, shape (len(ts), 4, 4)."""
        a = np.atleast_1d(np.asarray(ts, dtype=np.float64))
        if a.ndim != 1:
            raise InputError("ts", f"expected a 1-D array of times, got shape {a.shape}.")
        return np.array([self.pose(float(t)) for t in a]).reshape(a.size, 4, 4)

    def twists(self, ts: Sequence[float] | np.ndarray, frame: str = "body") -> np.ndarray:
        """ξ(t) at each time of ``ts`` in ``frame``, shape (len(ts), 6)."""
        _check_choice(frame, FRAMES, "frame")
        a = np.atleast_1d(np.asarray(ts, dtype=np.float64))
        return np.array([self.twist(float(t), frame) for t in a]).reshape(a.size, 6)

    def sample(self, dt: float) -> Waypoints:
        """Waypoints at t = 0, dt, 2dt, …, and exactly ``duration`` last.

        A final step shorter than 1e-6·dt is merged into the previous one
        (see :func:`qprr.timing.sample_times`).

        Raises:
            InputError: If dt is not finite and > 0.
        """
        ts = sample_times(self.duration, dt)
        return Waypoints(ts, self.poses(ts))


class StraightLine(Path):
    """A straight-line motion from g0 to g1 in ``duration`` seconds.

    With s = s(t) the time scaling (:func:`qprr.timing.time_scaling`):

    * ``interpolation="screw"``: the constant-screw motion (Lynch & Park §9.2.1, screw path)

          g(t) = g0 e^{s(t)[ξ]},  ξ = log(g0⁻¹g1),   ξ^b(t) = ṡ(t)·ξ  (exact).

      The origin moves along a helix (a straight line only when the rotation is about an
      axis through it, or absent).
    * ``interpolation="decoupled"``: straight origin, rotation about a constant axis
      (Lynch & Park §9.2.1, decoupled rotation and translation)

          p(t) = p0 + s(p1 − p0),   R(t) = R0 e^{s[r]},  r = log(R0ᵀR1),
          ξ^b(t) = (v_b, ω_b) = (ṡ·R(t)ᵀ(p1 − p0), ṡ·r)  (exact).

    Both agree at the ends and differ in between whenever R0 ≠ R1 and p0 ≠ p1.

    Args:
        g0: Start pose (4×4).
        g1: End pose (4×4).
        duration: T > 0, s.
        timing: Time scaling name (``"linear"``, ``"cubic"``, ``"quintic"``), profile or
            callable; default ``"quintic"`` (rest to rest with zero end accelerations).
        interpolation: ``"screw"`` or ``"decoupled"``.

    Raises:
        NotRigidTransformError: If g0 or g1 is not a rigid transform (argument "g0"/"g1").
        InputError: For a non-positive duration, an unknown timing/interpolation, or a
            rotation between g0 and g1 within 1e-6 rad of π (the log is ambiguous; insert an
            intermediate waypoint and join two lines with :class:`PiecewisePath`).
    """

    INTERPOLATIONS = ("screw", "decoupled")

    def __init__(self, g0: np.ndarray, g1: np.ndarray, duration: float,
                 timing: TimingSpec | TimeScaling = "quintic",
                 interpolation: str = "screw") -> None:
        self.g0 = lie.check_pose(g0, "g0").copy()
        self.g1 = lie.check_pose(g1, "g1").copy()
        self.duration = check_duration(duration)
        self.interpolation = _check_choice(interpolation, self.INTERPOLATIONS, "interpolation")
        self.timing = time_scaling(timing, self.duration)
        R0, R1 = self.g0[:3, :3], self.g1[:3, :3]
        self.angle = float(rotation_angles(R0.T @ R1))
        if abs(self.angle - math.pi) < LINE_PI_TOL:
            raise InputError(
                "g1", f"the rotation from g0 to g1 is {self.angle:.9f} rad, within "
                f"{LINE_PI_TOL:g} of π, where the log (hence the rotation axis) is ambiguous. "
                "Insert an intermediate pose rotated the way you mean and join two "
                "StraightLines with PiecewisePath.")
        self._dp = self.g1[:3, 3] - self.g0[:3, 3]
        self._r = lie.rotation_log(R0.T @ R1)  # r = log(R0ᵀR1) (Lynch & Park eq. 3.58)
        self._xi = lie.log(lie.inverse(self.g0) @ self.g1)  # ξ = log(g0⁻¹g1) (§3.3.3.2)

    def pose(self, t: float) -> np.ndarray:
        """g(t) (see the class docstring for the two interpolations)."""
        s = self.timing.s(self._time(t))
        if self.interpolation == "screw":
            return self.g0 @ lie.exp(s * self._xi)  # g0 e^{s[ξ]}
        R = self.g0[:3, :3] @ lie.rotation_exp(s * self._r)  # R0 e^{s[r]}
        return _pose(R, self.g0[:3, 3] + s * self._dp)  # p0 + s(p1 − p0)

    def body_twist(self, t: float) -> np.ndarray:
        """ξ^b(t) = g⁻¹ġ: ṡ·ξ (screw) or (ṡ·Rᵀ(p1 − p0), ṡ·r) (decoupled)."""
        tc = self._time(t)
        sd = self.timing.sdot(tc)
        if self.interpolation == "screw":
            return sd * self._xi
        R = self.pose(tc)[:3, :3]
        return np.concatenate([sd * (R.T @ self._dp), sd * self._r])

    def __repr__(self) -> str:
        return (f"StraightLine(duration={self.duration:g}, timing={self.timing.name!r}, "
                f"interpolation={self.interpolation!r}, angle={self.angle:.4g})")


class Circle(Path):
    """A circular motion of the origin in a plane, with fixed or following orientation.

    The plane passes through ``center`` with unit normal n; (u, w = n × u) is an in-plane
    basis with u the direction of angle 0. With s = s(t) the time scaling,

        α(t) = 2π·turns·s(t),  φ(t) = start_angle + α(t),
        p(t) = c + r(cos φ·u + sin φ·w),   ṗ = α̇ n × (p − c),

    and the orientation is

    * ``"fixed"``: R(t) = R0, so ξ^b = (R0ᵀṗ, 0);
    * ``"following"``: R(t) = e^{α[n]} R0, turning with the radius about n (a body fixed to a
      turntable): the motion is the zero-pitch screw g(t) = e^{α[S]} g(0), S = (c × n, n),
      and ξ^b = (R(t)ᵀṗ, α̇·R(t)ᵀn) = α̇·Ad_{g(0)⁻¹} S, ξ^s = α̇·S (Lynch & Park §3.3.2).

    After the motion the orientation has turned by 2π·turns about n ("following").

    Args:
        center: Circle center c (3,), m.
        radius: r > 0, m.
        duration: T > 0, s.
        normal: Plane normal n (3,); normalized (it must be nonzero). Positive turns go
            counter-clockwise about n.
        start_angle: φ(0), rad, measured from u towards w.
        rotation: R0, the orientation at t = 0 (3×3); identity by default.
        orientation: ``"fixed"`` or ``"following"``.
        timing: Time scaling (name, profile or callable); default ``"linear"`` (constant speed).
        turns: Number of revolutions (any finite number; negative goes clockwise about n).
        reference: Direction of angle 0, projected onto the plane to give u. Default: world
            x, or world y if the normal is within ~25° of x.

    Raises:
        InputError: For a non-positive radius/duration, a zero normal, a reference parallel
            to the normal, an unknown orientation/timing, or non-finite values.
        NotRigidTransformError: If ``rotation`` is not a rotation matrix.
    """

    ORIENTATIONS = ("fixed", "following")

    def __init__(self, center: np.ndarray, radius: float, duration: float, *,
                 normal: np.ndarray | Sequence[float] = (0.0, 0.0, 1.0),
                 start_angle: float = 0.0, rotation: np.ndarray | None = None,
                 orientation: str = "fixed", timing: TimingSpec | TimeScaling = "linear",
                 turns: float = 1.0,
                 reference: np.ndarray | Sequence[float] | None = None) -> None:
        self.center = lie.check_vector(center, 3, "center").copy()
        self.radius = lie.check_positive(radius, "radius", "m")
        self.duration = check_duration(duration)
        n = lie.check_vector(np.asarray(normal), 3, "normal")
        nn = float(np.linalg.norm(n))
        if nn < 1e-12:
            raise InputError("normal", "must be a nonzero vector (the circle's plane normal).")
        self.normal = n / nn
        if reference is None:
            reference = (1.0, 0.0, 0.0) if abs(self.normal[0]) < 0.9 else (0.0, 1.0, 0.0)
        ref = lie.check_vector(np.asarray(reference), 3, "reference")
        u = ref - (ref @ self.normal) * self.normal
        nu = float(np.linalg.norm(u))
        if nu < 1e-9 * max(1.0, float(np.linalg.norm(ref))):
            raise InputError("reference", "is parallel to the normal; pass an in-plane "
                                          "direction for angle 0.")
        self.u = u / nu
        self.w = np.cross(self.normal, self.u)
        self.start_angle = float(lie.check_finite(np.asarray(start_angle), "start_angle"))
        self.rotation = np.eye(3) if rotation is None else _rotation(rotation, "rotation")
        self.orientation = _check_choice(orientation, self.ORIENTATIONS, "orientation")
        self.turns = float(lie.check_finite(np.asarray(turns), "turns"))
        self.timing = time_scaling(timing, self.duration)

    @classmethod
    def from_start(cls, start_pose: np.ndarray, center: np.ndarray, duration: float, *,
                   normal: np.ndarray | Sequence[float] = (0.0, 0.0, 1.0),
                   orientation: str = "fixed", timing: TimingSpec | TimeScaling = "linear",
                   turns: float = 1.0, tol: float = JOIN_TOL) -> Circle:
        """The circle about ``center`` that starts exactly at ``start_pose``.

        The radius is ‖p_start − c‖, angle 0 is the direction of p_start − c, and R0 is the
        start rotation; so it joins a previous path ending at ``start_pose`` continuously
        (e.g. in a :class:`PiecewisePath`).

        Args:
            start_pose: The pose at t = 0 (4×4).
            center: Circle center (3,); p_start − c must be perpendicular to the normal.
            duration: T > 0, s.
            normal: Plane normal (3,), nonzero.
            orientation: ``"fixed"`` or ``"following"``.
            timing: Time scaling; default ``"linear"``.
            turns: Number of revolutions.
            tol: Largest accepted out-of-plane distance n·(p_start − c), m.

        Raises:
            InputError: If the start position is off the plane through ``center`` by more than
                ``tol`` or coincides with the center.
        """
        g = lie.check_pose(start_pose, "start_pose")
        c = lie.check_vector(center, 3, "center")
        n = lie.check_vector(np.asarray(normal), 3, "normal")
        nn = float(np.linalg.norm(n))
        if nn < 1e-12:
            raise InputError("normal", "must be a nonzero vector (the circle's plane normal).")
        n = n / nn
        d = g[:3, 3] - c
        off = float(d @ n)
        if abs(off) > tol:
            raise InputError("center", f"the start position is {off:.3e} m off the circle's "
                                       f"plane (normal {n}, through the center); move the "
                                       f"center by {off:.3e} m along the normal.")
        radial = d - off * n
        r = float(np.linalg.norm(radial))
        if r <= tol:
            raise InputError("center", "coincides with the start position; a circle needs a "
                                       "positive radius.")
        return cls(c, r, duration, normal=n, start_angle=0.0, rotation=g[:3, :3],
                   orientation=orientation, timing=timing, turns=turns, reference=radial)

    def _angles(self, t: float) -> tuple[float, float, float]:
        """(α, α̇, φ) at the clamped time t."""
        tc = self._time(t)
        k = 2.0 * math.pi * self.turns
        alpha = k * float(self.timing.s(tc))
        return alpha, k * float(self.timing.sdot(tc)), self.start_angle + alpha

    def _R(self, alpha: float) -> np.ndarray:
        if self.orientation == "fixed":
            return self.rotation
        return lie.rotation_exp(alpha * self.normal) @ self.rotation  # e^{α[n]} R0

    def pose(self, t: float) -> np.ndarray:
        """g(t) = (R(t), c + r(cos φ u + sin φ w))."""
        alpha, _, phi = self._angles(t)
        p = self.center + self.radius * (math.cos(phi) * self.u + math.sin(phi) * self.w)
        return _pose(self._R(alpha), p)

    def body_twist(self, t: float) -> np.ndarray:
        """ξ^b(t) = (R(t)ᵀṗ, ω_b): ω_b = 0 (fixed) or α̇·R(t)ᵀn (following)."""
        alpha, alpha_dot, phi = self._angles(t)
        # ṗ = r α̇ (−sin φ u + cos φ w) = α̇ n × (p − c)
        pdot = self.radius * alpha_dot * (-math.sin(phi) * self.u + math.cos(phi) * self.w)
        R = self._R(alpha)
        w_b = np.zeros(3) if self.orientation == "fixed" else alpha_dot * (R.T @ self.normal)
        return np.concatenate([R.T @ pdot, w_b])

    def __repr__(self) -> str:
        center = [round(float(c), 4) for c in self.center]
        return (f"Circle(center={center}, radius={self.radius:.4g}, "
                f"duration={self.duration:g}, orientation={self.orientation!r}, "
                f"turns={self.turns:g})")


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
        return lie.check_pose(self._pose_fn(tc), f"pose(t={tc:.9g})").copy()

    def body_twist(self, t: float) -> np.ndarray:
        """ξ^b(t): the given callable's, or the log difference of the class docstring."""
        tc = self._time(t)
        if self._twist_fn is not None:
            return lie.check_vector(self._twist_fn(tc), 6, f"body_twist(t={tc:.9g})").copy()
        h, T = self.step, self.duration
        if tc - h >= 0.0 and tc + h <= T:
            # central: log(g(t−h)⁻¹ g(t+h)) / 2h
            return lie.log(lie.inverse(self.pose(tc - h)) @ self.pose(tc + h)) / (2.0 * h)
        g_inv = lie.inverse(self.pose(tc))
        sign = 1.0 if tc + 2.0 * h <= T else -1.0
        f1 = lie.log(g_inv @ self.pose(tc + sign * h))
        f2 = lie.log(g_inv @ self.pose(tc + sign * 2.0 * h))
        return sign * (4.0 * f1 - f2) / (2.0 * h)  # one-sided second-order difference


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
        return self.starts[1:].copy()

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

    def __repr__(self) -> str:
        kinds = [type(s).__name__ for s in self.segments]
        text = ", ".join(kinds) if len(kinds) <= 4 else f"{kinds[0]}, ... ({len(kinds)} segments)"
        return f"PiecewisePath([{text}], duration={self.duration:.6g})"


# ---------------------------------------------------------------------- joint space
class _JointMotion(ABC):
    """Common part of the joint-space motions: θ(t), θ̇(t), θ̈(t) on [t_start, t_end]."""

    n: int
    t_start: float
    t_end: float
    joint_names: list[str]
    _method: str

    @property
    def duration(self) -> float:
        """t_end − t_start, s."""
        return self.t_end - self.t_start

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(n={self.n}, t=[{self.t_start:.6g}, {self.t_end:.6g}], "
                f"method={self._method!r})")

    def _clamp(self, t: float | np.ndarray) -> np.ndarray:
        a = np.asarray(t, dtype=np.float64)
        if not np.all(np.isfinite(a)):
            raise InputError("t", "contains NaN or inf; pass finite times.")
        return np.clip(a, self.t_start, self.t_end)

    @abstractmethod
    def q(self, t: float | np.ndarray) -> np.ndarray:
        """θ(t): (n,) for a scalar t, else (len(t), n)."""

    @abstractmethod
    def qdot(self, t: float | np.ndarray) -> np.ndarray:
        """θ̇(t), analytic."""

    @abstractmethod
    def qddot(self, t: float | np.ndarray) -> np.ndarray:
        """θ̈(t), analytic."""

    def trajectory(self, dt: float) -> JointTrajectory:
        """Samples t_start, t_start + dt, …, t_end with θ and the analytic θ̇.

        Raises:
            InputError: If dt is not finite and > 0.
        """
        ts = sample_times(self.duration, dt, self.t_start)
        return JointTrajectory(t=ts, q=self.q(ts), qdot=self.qdot(ts),
                               joint_names=list(self.joint_names), method=self._method)


def _joint_names(names: Sequence[str] | None, n: int) -> list[str]:
    if names is None:
        return [f"q{i}" for i in range(n)]
    out = [str(x) for x in names]
    if len(out) != n:
        raise InputError("joint_names", f"expected {n} names, got {len(out)}.")
    return out


class JointLine(_JointMotion):
    """Straight line in joint space, θ(t) = θ0 + s(t)(θ1 − θ0) (Lynch & Park §9.2.1).

    θ̇ = ṡ(θ1 − θ0) and θ̈ = s̈(θ1 − θ0) (chain rule, §9.2.2). Satisfies
    :class:`qprr.trajectory.JointReference` on [0, duration]; times are clamped outside.

    Args:
        q0: Start configuration (n,).
        q1: End configuration (n,).
        duration: T > 0, s.
        timing: Time scaling; default ``"quintic"``.
        joint_names: Optional names of the n joints.
    """

    def __init__(self, q0: np.ndarray, q1: np.ndarray, duration: float,
                 timing: TimingSpec | TimeScaling = "quintic", *,
                 joint_names: Sequence[str] | None = None) -> None:
        a0 = np.atleast_1d(np.asarray(q0, dtype=np.float64))
        if a0.ndim != 1 or a0.size == 0:
            raise InputError("q0", f"expected a vector of joint positions, got shape {a0.shape}.")
        self.q0 = lie.check_vector(a0, a0.size, "q0").copy()
        self.q1 = lie.check_vector(np.atleast_1d(np.asarray(q1, dtype=np.float64)),
                                   a0.size, "q1").copy()
        self.n = int(a0.size)
        self.t_start = 0.0
        self.t_end = check_duration(duration)
        self.timing = time_scaling(timing, self.t_end)
        self.joint_names = _joint_names(joint_names, self.n)
        self._method = f"joint_line/{self.timing.name}"
        self._dq = self.q1 - self.q0

    def q(self, t: float | np.ndarray) -> np.ndarray:
        """θ0 + s(t)(θ1 − θ0)."""
        s = np.asarray(self.timing.s(self._clamp(t)))
        return self.q0 + s[..., None] * self._dq

    def qdot(self, t: float | np.ndarray) -> np.ndarray:
        """ṡ(t)(θ1 − θ0)."""
        return np.asarray(self.timing.sdot(self._clamp(t)))[..., None] * self._dq

    def qddot(self, t: float | np.ndarray) -> np.ndarray:
        """s̈(t)(θ1 − θ0)."""
        return np.asarray(self.timing.sddot(self._clamp(t)))[..., None] * self._dq


class JointSplineMotion(PiecewiseReference, _JointMotion):
    """C² cubic spline through joint waypoints (t_k, θ_k) (SciPy's CubicSpline).

    Each joint is the cubic spline with θ(t_k) = θ_k, continuous θ̇ and θ̈, and clamped end
    velocities θ̇(t_0) = ``qdot_start``, θ̇(t_{N−1}) = ``qdot_end`` (zero by default: rest to
    rest). Satisfies :class:`qprr.trajectory.JointReference`; times are clamped outside
    [t_0, t_{N−1}].

    Args:
        t: Strictly increasing times (N,), N ≥ 2, s.
        q: Joint waypoints (N, n) (or (N,) for one joint).
        qdot_start: θ̇ at t_0 (n,), default zeros.
        qdot_end: θ̇ at t_{N−1} (n,), default zeros.
        joint_names: Optional names of the n joints.

    Raises:
        InputError: For wrong shapes, NaN/inf, or times that do not increase strictly
            (argument ``"t[k]"``, the first offending index).
    """

    def __init__(self, t: np.ndarray, q: np.ndarray, *, qdot_start: np.ndarray | None = None,
                 qdot_end: np.ndarray | None = None,
                 joint_names: Sequence[str] | None = None) -> None:
        ta = np.asarray(t, dtype=np.float64)
        qa = np.asarray(q, dtype=np.float64)
        if ta.ndim != 1 or ta.size < 2:
            raise InputError("t", f"need a 1-D array of at least 2 times, got shape {ta.shape}.")
        if qa.ndim == 1:
            qa = qa[:, None]
        if qa.ndim != 2 or qa.shape[0] != ta.size or qa.shape[1] == 0:
            raise InputError("q", f"expected shape ({ta.size}, n), got {np.shape(q)}.")
        lie.check_finite(ta, "t")
        lie.check_finite(qa, "q")
        bad = np.flatnonzero(np.diff(ta) <= 0.0)
        if bad.size:
            k = int(bad[0])
            raise InputError(f"t[{k + 1}]", f"times must increase strictly, but t[{k + 1}] = "
                                            f"{ta[k + 1]!r} ≤ t[{k}] = {ta[k]!r}.")
        self.n = int(qa.shape[1])
        v0 = np.zeros(self.n) if qdot_start is None else lie.check_vector(
            np.atleast_1d(qdot_start), self.n, "qdot_start")
        v1 = np.zeros(self.n) if qdot_end is None else lie.check_vector(
            np.atleast_1d(qdot_end), self.n, "qdot_end")
        self.t_knots = ta.copy()
        self.q_knots = qa.copy()
        self.joint_names = _joint_names(joint_names, self.n)
        self._method = "joint_spline"
        # clamped ("first derivative given") end conditions
        self._set_spline(CubicSpline(ta, qa, axis=0, bc_type=((1, v0), (1, v1))), ta[0], ta[-1])


__all__ = [
    "Circle",
    "FunctionPath",
    "JointLine",
    "JointSplineMotion",
    "Path",
    "PiecewisePath",
    "StraightLine",
]
