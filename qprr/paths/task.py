"""Straight lines (screw or decoupled) and circles in SE(3)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import numpy as np

from qprr import lie
from qprr.errors import InputError
from qprr.lie import rotation_angles
from qprr.paths.base import JOIN_TOL, LINE_PI_TOL, Path, _pose, _rotation
from qprr.timing import TimeScaling, TimingSpec, check_duration, time_scaling
from qprr.validation import check_choice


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
        self.interpolation = check_choice(interpolation, self.INTERPOLATIONS, "interpolation")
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
            return cast(np.ndarray, self.g0 @ lie.exp(s * self._xi))  # g0 e^{s[ξ]}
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

    def _pose_batch(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`pose` at K clamped times: g0 e^{s_k[ξ]} or (R0 e^{s_k[r]}, p0 + s_k Δp)."""
        s = _scaling(self.timing, tc)[0][:, None]
        if self.interpolation == "screw":
            return cast(np.ndarray, self.g0 @ lie.exp_each(s * self._xi))
        out = np.zeros((tc.size, 4, 4))
        out[:, :3, :3] = self.g0[:3, :3] @ lie.rotation_exp_each(s * self._r)
        out[:, :3, 3] = self.g0[:3, 3] + s * self._dp
        out[:, 3, 3] = 1.0
        return out

    def _body_twist_batch(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`body_twist` at K clamped times: ṡ_k ξ or (ṡ_k R_kᵀΔp, ṡ_k r)."""
        sd = _scaling(self.timing, tc)[1][:, None]
        if self.interpolation == "screw":
            return cast(np.ndarray, sd * self._xi)
        Rt = np.swapaxes(self._poses_at(tc)[:, :3, :3], 1, 2)
        return np.hstack([sd * (Rt @ self._dp), sd * self._r])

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
        self.orientation = check_choice(orientation, self.ORIENTATIONS, "orientation")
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
        # e^{α[n]} R0
        return cast(np.ndarray, lie.rotation_exp(alpha * self.normal) @ self.rotation)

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

    def _angles_batch(self, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`_angles` at K clamped times (α, α̇, φ), each from the scalar time scaling."""
        k = 2.0 * math.pi * self.turns
        s, sdot = _scaling(self.timing, tc)
        return k * s, k * sdot, self.start_angle + k * s

    def _R_batch(self, alpha: np.ndarray) -> np.ndarray:
        """:meth:`_R` of K angles, (K, 3, 3)."""
        if self.orientation == "fixed":
            return np.broadcast_to(self.rotation, (alpha.size, 3, 3))
        return cast(np.ndarray, lie.rotation_exp_each(alpha[:, None] * self.normal)
                    @ self.rotation)

    def _pose_batch(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`pose` at K clamped times."""
        alpha, _, phi = self._angles_batch(tc)
        cos, sin = _cos_sin(phi)
        out = np.zeros((tc.size, 4, 4))
        out[:, :3, :3] = self._R_batch(alpha)
        out[:, :3, 3] = self.center + self.radius * (cos * self.u + sin * self.w)
        out[:, 3, 3] = 1.0
        return out

    def _body_twist_batch(self, tc: np.ndarray) -> np.ndarray:
        """:meth:`body_twist` at K clamped times."""
        alpha, alpha_dot, phi = self._angles_batch(tc)
        cos, sin = _cos_sin(phi)
        pdot = (self.radius * alpha_dot)[:, None] * (-sin * self.u + cos * self.w)
        Rt = np.swapaxes(self._R_batch(alpha), 1, 2)
        w_b = np.zeros((tc.size, 3)) if self.orientation == "fixed" else \
            alpha_dot[:, None] * (Rt @ self.normal)
        return np.hstack([Rt @ pdot[:, :, None], w_b[:, :, None]]).reshape(tc.size, 6)

    def __repr__(self) -> str:
        center = [round(float(c), 4) for c in self.center]
        return (f"Circle(center={center}, radius={self.radius:.4g}, "
                f"duration={self.duration:g}, orientation={self.orientation!r}, "
                f"turns={self.turns:g})")


def _scaling(timing: TimeScaling, tc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """s(t) = σ(τ) and ṡ(t) = σ′(τ)/T at K times, τ = clip(t/T, 0, 1), with the profile
    evaluated on each τ as a float: the floats of ``timing.s(t)`` and ``timing.sdot(t)``."""
    tau = np.clip(tc / timing.duration, 0.0, 1.0).tolist()
    profile, T = timing.profile, timing.duration
    return (np.array([float(profile.s(x)) for x in tau]),
            np.array([float(profile.ds(x)) / T for x in tau]))


def _cos_sin(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos φ_k and sin φ_k (K, 1) from :mod:`math`, as the scalar paths compute them."""
    angles = phi.tolist()
    return (np.array([math.cos(x) for x in angles])[:, None],
            np.array([math.sin(x) for x in angles])[:, None])


__all__ = ["Circle", "StraightLine"]
