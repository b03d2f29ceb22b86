"""Timed pose waypoints g_k = g(t_k) ∈ SE(3) and the twists that connect them.

:class:`Waypoints` holds N ≥ 2 poses at strictly increasing times and turns consecutive pairs
into the piecewise-constant twist a resolved-rate planner feeds to its pseudo-inverse:

* ``method="log"``: the exact twist of the screw motion from g_k to g_{k+1},
  ξ^b_k = log(g_k⁻¹ g_{k+1}) / Δt_k (body, ξ^b = g⁻¹ġ) or ξ^s_k = log(g_{k+1} g_k⁻¹) / Δt_k
  (spatial, ξ^s = ġg⁻¹). Integrating it exactly, g_{k+1} = g_k e^{[ξ^b_k]Δt_k}, lands on the
  next waypoint.
* ``method="naive"``: the finite difference of the vectorized pose x = (p, r), r the rotation
  vector, with ṙ used as if it were the angular velocity. Kept as the baseline it is: it is
  only first-order right for small rotations about a constant axis (see :meth:`twists`).

Twists are (v, ω), SI units.
"""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike

from qprr import lie
from qprr.errors import InputError
from qprr.lie import rotation_angles
from qprr.validation import FRAMES, check_choice

#: Default closeness to π (rad) at which a step's relative rotation is rejected by the log.
PI_TOL = 1e-3

METHODS = ("log", "naive")


class Waypoints:
    """N ≥ 2 rigid transforms g_k at strictly increasing times t_k.

    Args:
        t: Times (N,), s, strictly increasing.
        poses: Poses (N, 4, 4), each a rigid transform.
        pi_tol: A step whose relative rotation angle θ_k = ∠(R_kᵀR_{k+1}) satisfies
            |θ_k − π| < pi_tol is rejected by the log-based methods (the SE(3) log, hence
            the screw between the two poses, is ambiguous at θ = π). Default 1e-3 rad.

    Raises:
        InputError: For wrong shapes, N < 2, NaN/inf times (argument ``"t[k]"``), or times
            that do not increase strictly (argument ``"t[k]"``, the first offending index).
        NotRigidTransformError: If a pose is not rigid or holds NaN (argument
            ``"poses[k]"``, the first offending index).
    """

    def __init__(self, t: ArrayLike, poses: ArrayLike, *, pi_tol: float = PI_TOL) -> None:
        t = np.asarray(t, dtype=np.float64)
        poses = np.asarray(poses, dtype=np.float64)
        if t.ndim != 1:
            raise InputError("t", f"expected a 1-D array of times, got shape {t.shape}.")
        if poses.ndim != 3 or poses.shape[1:] != (4, 4):
            raise InputError("poses", f"expected an (N, 4, 4) stack of poses, got shape "
                                      f"{poses.shape}.")
        if poses.shape[0] != t.size:
            raise InputError("poses", f"got {poses.shape[0]} poses for {t.size} times; pass one "
                                      "pose per time.")
        if t.size < 2:
            raise InputError("t", f"need at least 2 waypoints, got {t.size}.")
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            k = int(bad[0])
            raise InputError(f"t[{k}]", f"is {t[k]}; times must be finite.")
        steps = np.diff(t)
        bad = np.flatnonzero(steps <= 0.0)
        if bad.size:
            k = int(bad[0])
            raise InputError(f"t[{k + 1}]", f"times must increase strictly, but t[{k + 1}] = "
                                            f"{t[k + 1]!r} ≤ t[{k}] = {t[k]!r}; remove the "
                                            "repeated waypoint or fix its time.")
        _check_rigid(poses)
        pi_tol = float(pi_tol)
        if not math.isfinite(pi_tol) or not 0.0 <= pi_tol < math.pi:
            raise InputError("pi_tol", f"must be in [0, π), got {pi_tol!r}.")
        self._t = t.copy()
        self._poses = poses.copy()
        self._t.flags.writeable = False
        self._poses.flags.writeable = False
        self._dt = np.diff(self._t)
        self._dt.flags.writeable = False
        self.pi_tol = pi_tol
        self._log_body: np.ndarray | None = None
        self._log_spatial: np.ndarray | None = None
        self._naive: dict[str, np.ndarray] = {}

    # ------------------------------------------------------------------ properties
    @property
    def t(self) -> np.ndarray:
        """Times t_k (N,), s (read-only)."""
        return cast(np.ndarray, self._t)

    @property
    def poses(self) -> np.ndarray:
        """Poses g_k (N, 4, 4) (read-only)."""
        return cast(np.ndarray, self._poses)

    @property
    def n(self) -> int:
        """Number of waypoints N."""
        return int(self._t.size)

    @property
    def duration(self) -> float:
        """t_{N−1} − t_0, s."""
        return float(self._t[-1] - self._t[0])

    @property
    def dt(self) -> np.ndarray:
        """Step lengths Δt_k = t_{k+1} − t_k (N−1,), s (read-only)."""
        return cast(np.ndarray, self._dt)

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        return (f"Waypoints(n={self.n}, t=[{self._t[0]:.6g}, {self._t[-1]:.6g}], "
                f"pi_tol={self.pi_tol:g})")

    @classmethod
    def from_path(cls, path: Any, dt: float) -> Waypoints:
        """Sample a continuous path: the same as ``path.sample(dt)``.

        Args:
            path: A :class:`qprr.paths.Path`.
            dt: Sample spacing, > 0, s (the last sample is exactly at ``path.duration``).
        """
        if not hasattr(path, "sample"):
            raise InputError("path", f"expected a qprr.paths.Path, got {type(path).__name__}.")
        return cast(Waypoints, path.sample(dt))

    # ------------------------------------------------------------------ twists
    def _step_logs(self, frame: str) -> np.ndarray:
        """log(g_k⁻¹g_{k+1}) ("body") or log(g_{k+1}g_k⁻¹) ("spatial"), (N−1, 6), unscaled."""
        if frame == "body" and self._log_body is not None:
            return self._log_body
        if frame == "spatial" and self._log_spatial is not None:
            return self._log_spatial
        g = self._poses
        rel_R = np.einsum("kji,kjl->kil", g[:-1, :3, :3], g[1:, :3, :3])  # R_kᵀ R_{k+1}
        theta = rotation_angles(rel_R)
        bad = np.flatnonzero(np.abs(theta - math.pi) < self.pi_tol)
        if bad.size:
            k = int(bad[0])
            raise InputError(
                f"poses[{k + 1}]",
                f"step {k} → {k + 1} (t = {self._t[k]:.6g} → {self._t[k + 1]:.6g} s) rotates "
                f"by {theta[k]:.6f} rad, within pi_tol = {self.pi_tol:g} of π: the SE(3) log "
                "is ambiguous there (the screw axis may flip). Sample the motion more densely "
                "so that no step rotates by nearly a half-turn.")
        if frame == "body":
            # ξ^b_k Δt_k = log(g_k⁻¹ g_{k+1}) (Lynch & Park §3.3.3.2, matrix log of SE(3))
            logs = lie.log_batch(lie.inverse_batch(g[:-1]) @ g[1:])
            logs.flags.writeable = False
            self._log_body = logs
        else:
            # ξ^s_k Δt_k = log(g_{k+1} g_k⁻¹) = Ad_{g_k} log(g_k⁻¹ g_{k+1})
            logs = lie.log_batch(g[1:] @ lie.inverse_batch(g[:-1]))
            logs.flags.writeable = False
            self._log_spatial = logs
        return logs

    def _naive_twists(self, frame: str) -> np.ndarray:
        if frame in self._naive:
            return self._naive[frame]
        g = self._poses
        p = g[:, :3, 3]
        R = g[:, :3, :3]
        # r_k: exponential coordinates of R_k, ‖r‖ ≤ π (Lynch & Park eq. 3.58). SciPy's rotvec
        # is used because lie.rotation_log returns 0 for an exact half-turn.
        from scipy.spatial.transform import Rotation  # (naive twists only)

        r = Rotation.from_matrix(np.array(R)).as_rotvec()  # copy: SciPy 1.10–1.11 reject read-only
        dt = self._dt[:, None]
        pdot = np.diff(p, axis=0) / dt  # ṗ ≈ (p_{k+1} − p_k)/Δt_k
        w = np.diff(r, axis=0) / dt  # ω̃ = (r_{k+1} − r_k)/Δt_k, ṙ taken as the angular velocity
        if frame == "spatial":
            # ξ^s = (ṗ − ω × p, ω) with ω ← ω̃ and p ← p_k (spatial twist of a moving frame)
            out = np.hstack([pdot - np.cross(w, p[:-1]), w])
        else:
            # ξ^b = (Rᵀṗ, Rᵀω) with ω ← ω̃ and R ← R_k
            Rk = R[:-1]
            out = np.hstack([np.einsum("kji,kj->ki", Rk, pdot), np.einsum("kji,kj->ki", Rk, w)])
        out.flags.writeable = False
        self._naive[frame] = out
        return out

    def twists(self, method: str = "log", frame: str = "body") -> np.ndarray:
        """The piecewise-constant twist of each step k → k+1, shape (N−1, 6), (v, ω).

        ``method="log"`` (exact for the screw motion between consecutive waypoints):

            body     ξ^b_k = log(g_k⁻¹ g_{k+1}) / Δt_k      (ξ^b = g⁻¹ġ)
            spatial  ξ^s_k = log(g_{k+1} g_k⁻¹) / Δt_k      (ξ^s = ġg⁻¹)

        with ξ^s_k = Ad_{g_k} ξ^b_k exactly, and g_{k+1} = g_k e^{[ξ^b_k]Δt_k}
        = e^{[ξ^s_k]Δt_k} g_k. A step whose relative rotation angle is within ``pi_tol``
        of π raises :class:`InputError` naming the waypoint.

        ``method="naive"`` differentiates the vectorized pose x = (p, r), with r the rotation
        vector (exponential coordinates) of R:

            ṗ ≈ (p_{k+1} − p_k)/Δt_k,   ω̃ = (r_{k+1} − r_k)/Δt_k,

        and then treats ω̃ = ṙ as if it were the angular velocity — the "analytic" vs
        "geometric" Jacobian mismatch. The correct map is ω_s = B(r)ṙ with B(r) the Jacobian
        of the exponential map (the left Jacobian of SO(3),
        B = I + (1 − cos θ)/θ²·[r] + (θ − sin θ)/θ³·[r]², θ = ‖r‖; the body angular velocity
        is Bᵀṙ; cf. Lynch & Park §5.1.5, the analytic Jacobian), which is I only at r = 0.
        What is returned:

            spatial  ξ^s_naive = (ṗ − ω̃ × p_k, ω̃)
            body     ξ^b_naive = (R_kᵀ ṗ, R_kᵀ ω̃)

        (the twist of a frame moving with ṗ and angular velocity ω̃; the two are related by
        Ad_{g_k} like the true ones). It agrees with ``"log"`` to first order in Δt only when
        B(r) ≈ I along the motion — small rotations, or a constant rotation axis through
        r = 0 — and otherwise has an O(1) error that does not vanish as Δt → 0. It also jumps
        where the rotation vector wraps at ‖r‖ = π (r flips to the antipode), giving a huge
        ω̃ for that step. That is exactly why it is worse; it is provided for comparison.

        Args:
            method: ``"log"`` or ``"naive"``.
            frame: ``"body"`` or ``"spatial"``.

        Returns:
            Twists (N−1, 6), read-only.

        Raises:
            InputError: For an unknown method/frame, or (``"log"``) a near-π step.
        """
        check_choice(method, METHODS, "method")
        check_choice(frame, FRAMES, "frame")
        if method == "naive":
            return self._naive_twists(frame)
        logs = self._step_logs(frame)
        out = logs / self._dt[:, None]
        out.flags.writeable = False
        return cast(np.ndarray, out)

    # ------------------------------------------------------------------ continuous access
    def segment_index(self, t: float | np.ndarray) -> int | np.ndarray:
        """Index k of the step [t_k, t_{k+1}) containing t (right-continuous).

        t_N belongs to the last step N−2; times outside [t_0, t_N] are clamped.
        """
        a = self._clamp(t)
        k = np.clip(np.searchsorted(self._t, a, side="right") - 1, 0, self.n - 2)
        return int(k) if np.ndim(t) == 0 else k

    def _clamp(self, t: ArrayLike) -> np.ndarray:
        a = np.asarray(t, dtype=np.float64)
        if not np.all(np.isfinite(a)):
            raise InputError("t", "contains NaN or inf; pass finite times.")
        return np.clip(a, self._t[0], self._t[-1])

    @property
    def t_start(self) -> float:
        """t_0, s (as a path's ``t_start``)."""
        return float(self._t[0])

    @property
    def t_end(self) -> float:
        """t_{N−1}, s."""
        return float(self._t[-1])

    def pose(self, t: ArrayLike) -> np.ndarray:
        """g(t): the same as a path's ``pose(t)`` (see :meth:`interpolate`).

        So that Waypoints go wherever a path does (``track(desired=waypoints)``).
        """
        return self.interpolate(t)

    def interpolate(self, t: ArrayLike) -> np.ndarray:
        """Pose at any time by the screw motion within its step.

        g(t) = g_k e^{τ·log(g_k⁻¹ g_{k+1})}, τ = (t − t_k)/Δt_k ∈ [0, 1] (Lynch & Park §9.2.1,
        screw path), whose body twist g⁻¹ġ is exactly ξ^b_k and spatial twist ġg⁻¹ exactly
        ξ^s_k on the whole step (a twist commutes with its own exponential). Times outside
        [t_0, t_N] are clamped.

        Args:
            t: A time or an array of times, s.

        Returns:
            (4, 4) for a scalar t, else (len(t), 4, 4).

        Raises:
            InputError: If a near-π step is involved (see :meth:`twists`) or t is not finite.
        """
        a = np.atleast_1d(self._clamp(t))
        k = np.atleast_1d(self.segment_index(a))
        logs = self._step_logs("body")
        tau = (a - self._t[k]) / self._dt[k]
        # g_k e^{τ ξ_k Δt_k}, the same floats as lie.exp one time at a time
        out: np.ndarray = self._poses[k] @ lie.exp_each(tau[:, None] * logs[k])
        return out[0] if np.ndim(t) == 0 else out

    def twist_at(self, t: float | np.ndarray, method: str = "log",
                 frame: str = "body") -> np.ndarray:
        """The piecewise-constant twist at time t: ``twists(method, frame)[segment_index(t)]``.

        Right-continuous (at t_k it is step k's twist); t_N gives the last step's.

        Returns:
            (6,) for a scalar t, else (len(t), 6).
        """
        tw = self.twists(method, frame)
        return np.array(tw[self.segment_index(t)])


def _check_rigid(poses: np.ndarray) -> None:
    """Raise :class:`NotRigidTransformError` naming the first non-rigid pose ``poses[k]``."""
    R = poses[:, :3, :3]
    with np.errstate(invalid="ignore", over="ignore"):
        finite = np.all(np.isfinite(poses), axis=(1, 2))
        orth = np.linalg.norm(np.einsum("kji,kjl->kil", R, R) - np.eye(3), axis=(1, 2))
        det = np.linalg.det(np.where(finite[:, None, None], R, np.eye(3)))
        last = np.max(np.abs(poses[:, 3, :] - [0.0, 0.0, 0.0, 1.0]), axis=1)
    tol = lie.RIGID_TOL
    suspect = np.flatnonzero(~finite | ~(orth <= tol) | ~(np.abs(det - 1.0) <= tol)
                             | ~(last <= tol))
    for k in suspect:  # same criteria as lie.check_pose, which writes the message
        lie.check_pose(poses[k], f"poses[{int(k)}]")


__all__ = ["METHODS", "PI_TOL", "Waypoints"]
