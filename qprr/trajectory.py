"""Joint trajectories θ(t_k), θ̇(t_k) and the smooth cubic reference through them.

:class:`JointTrajectory` is what the planners (:func:`qprr.resolved_rate`,
:func:`qprr.waypoint_ik`) return: samples of θ and θ̇, with the task error and conditioning of
J at every sample and the solver's diagnostics per step. :meth:`JointTrajectory.spline` gives
the piecewise cubic Hermite θ*(t) through (t_k, θ_k, θ̇_k) that MuJoCo tracks.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from qprr.errors import InputError
from qprr.records import Summary, columns, dataframe, load_npz, save_npz, write_csv
from qprr.reprs import short_repr

if TYPE_CHECKING:  # SciPy's interpolate is imported when a spline is built
    from scipy.interpolate import PPoly


@runtime_checkable
class JointReference(Protocol):
    """Anything a tracker can follow: θ*(t) and θ̇*(t) on [t_start, t_end]."""

    n: int
    t_start: float
    t_end: float

    def q(self, t: float | np.ndarray) -> np.ndarray: ...

    def qdot(self, t: float | np.ndarray) -> np.ndarray: ...


class PiecewiseReference:
    """θ*(t), θ̇*(t), θ̈*(t) from a SciPy piecewise polynomial on [t_start, t_end].

    Outside [t_start, t_end] the reference holds its end values (times are clamped).
    Subclasses call :meth:`_set_spline`.
    """

    n: int
    t_start: float
    t_end: float

    def _set_spline(self, spline: PPoly, t_start: float, t_end: float) -> None:
        self._spline = spline
        self._d1 = spline.derivative(1)
        self._d2 = spline.derivative(2)
        self.t_start = float(t_start)
        self.t_end = float(t_end)

    @property
    def duration(self) -> float:
        """t_end − t_start."""
        return self.t_end - self.t_start

    def _clamp(self, t: ArrayLike) -> np.ndarray:
        a = np.asarray(t, dtype=np.float64)
        if not np.isfinite(a).all():
            raise InputError("t", "contains NaN or inf; pass finite times.")
        return np.clip(a, self.t_start, self.t_end)

    def q(self, t: ArrayLike) -> np.ndarray:
        """θ*(t), shape (n,) for a scalar t or (len(t), n)."""
        return np.asarray(self._spline(self._clamp(t)))

    def qdot(self, t: ArrayLike) -> np.ndarray:
        """θ̇*(t), the polynomial's analytic derivative."""
        return np.asarray(self._d1(self._clamp(t)))

    def qddot(self, t: ArrayLike) -> np.ndarray:
        """θ̈*(t), the second derivative (also clamped to the end values outside the range)."""
        return np.asarray(self._d2(self._clamp(t)))

    def __call__(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(θ*(t), θ̇*(t))."""
        return self.q(t), self.qdot(t)

    def __repr__(self) -> str:
        pieces = int(self._spline.x.size - 1)
        return short_repr(self, {"n": self.n, "t": [self.t_start, self.t_end],
                                 "pieces": pieces})


class JointSpline(PiecewiseReference):
    """Piecewise cubic Hermite θ*(t) through (t_k, θ_k, θ̇_k) (SciPy's CubicHermiteSpline).

    Each piece is the cubic with θ(t_k) = θ_k, θ̇(t_k) = θ̇_k, θ(t_{k+1}) = θ_{k+1},
    θ̇(t_{k+1}) = θ̇_{k+1}; so θ* is C¹ and θ̈* is piecewise linear. Outside [t_start, t_end]
    the reference holds its end values (times are clamped).

    Args:
        t: Strictly increasing sample times (N,), N ≥ 2.
        q: Joint positions (N, n).
        qdot: Joint velocities (N, n).
    """

    def __init__(self, t: ArrayLike, q: ArrayLike, qdot: ArrayLike) -> None:
        t = np.asarray(t, dtype=np.float64)
        q = np.asarray(q, dtype=np.float64)
        qdot = np.asarray(qdot, dtype=np.float64)
        if t.ndim != 1 or t.size < 2:
            raise InputError("t", f"need at least 2 sample times, got shape {t.shape}.")
        if q.shape != (t.size, q.shape[-1]) or qdot.shape != q.shape:
            raise InputError("q/qdot", f"expected shapes ({t.size}, n), got {q.shape} and "
                                       f"{qdot.shape}.")
        if np.any(np.diff(t) <= 0.0):
            k = int(np.flatnonzero(np.diff(t) <= 0.0)[0])
            raise InputError("t", f"times must increase strictly (t[{k + 1}] ≤ t[{k}]).")
        for name, a in (("t", t), ("q", q), ("qdot", qdot)):
            if not np.all(np.isfinite(a)):
                raise InputError(name, "contains NaN or inf.")
        self.n = q.shape[1]
        from scipy.interpolate import CubicHermiteSpline

        self._set_spline(CubicHermiteSpline(t, q, qdot, axis=0), t[0], t[-1])


@dataclass
class JointTrajectory:
    """Samples of a planned joint trajectory and its diagnostics.

    Arrays have one row per sample k = 0..N−1 (per-step diagnostics have N entries too: entry k
    describes the solve made at sample k; the last entry is nan where no step followed).

    Attributes:
        t: Sample times (N,), s.
        q: Joint positions θ_k (N, n), rad (m for slide joints).
        qdot: Joint rates θ̇_k (N, n).
        joint_names: Names of the n joints.
        pose: End-effector poses g(θ_k) (N, 4, 4).
        pose_desired: Desired poses g*(t_k) (N, 4, 4), or None for a joint-space motion.
        position_error: ‖p(θ_k) − p*(t_k)‖ (N,), m.
        rotation_error: Rotation angle of R(θ_k)ᵀR*(t_k) (N,), rad.
        sigma_min: Smallest singular value of J(θ_k) (N,).
        manipulability: √det(JJᵀ) at θ_k (N,) (Yoshikawa).
        deviation: Cross-check deviation |θ̇_QP − θ̇_closed|∞ of each solve (N,).
        n_active: Number of joints at a bound in each solve (N,).
        solve_time: Seconds in the QP backend per sample (summed over integrator stages) (N,).
        method: How it was made, e.g. ``"resolved_rate/euler/damped"``.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    joint_names: list[str] = field(default_factory=list)
    pose: np.ndarray | None = None
    pose_desired: np.ndarray | None = None
    position_error: np.ndarray | None = None
    rotation_error: np.ndarray | None = None
    sigma_min: np.ndarray | None = None
    manipulability: np.ndarray | None = None
    deviation: np.ndarray | None = None
    n_active: np.ndarray | None = None
    solve_time: np.ndarray | None = None
    method: str = ""

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=np.float64)
        self.q = np.asarray(self.q, dtype=np.float64)
        self.qdot = np.asarray(self.qdot, dtype=np.float64)
        if self.q.ndim != 2 or self.q.shape[0] != self.t.size or self.qdot.shape != self.q.shape:
            raise InputError("q/qdot", f"expected ({self.t.size}, n) arrays, got {self.q.shape} "
                                       f"and {self.qdot.shape}.")

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def duration(self) -> float:
        """t[-1] − t[0]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def spline(self) -> JointSpline:
        """The cubic Hermite reference θ*(t), θ̇*(t), θ̈*(t) through (t_k, θ_k, θ̇_k)."""
        return JointSpline(self.t, self.q, self.qdot)

    def head(self, k: int) -> JointTrajectory:
        """The first k samples (every per-sample array cut alike)."""
        cut: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == self.t.size:
                cut[f.name] = v[:k]
        return replace(self, **cut)

    def __repr__(self) -> str:
        values: dict[str, Any] = {"samples": len(self), "n": self.n}
        if self.t.size:
            values["t"] = [float(self.t[0]), float(self.t[-1])]
        values["method"] = self.method
        if self.position_error is not None and np.isfinite(self.position_error).any():
            values["max_position_error"] = float(np.nanmax(self.position_error))
        return short_repr(self, values)

    # -- export ---------------------------------------------------------------------------

    def columns(self) -> dict[str, np.ndarray]:
        """``t``, ``q_<joint>``, ``qdot_<joint>`` as named (N,) columns."""
        return columns({"t": self.t, "q": self.q, "qdot": self.qdot}, self.joint_names, self.n)

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write columns ``t``, ``q_<joint>``, ``qdot_<joint>`` (header line, comma-separated).

        Every number has 17 significant digits, so reading the file back (``np.loadtxt``,
        ``pandas.read_csv(..., float_precision="round_trip")``) gives the float64 values exactly.
        Returns the path written.
        """
        return write_csv(self.columns(), path)

    def to_dataframe(self) -> Any:
        """The CSV columns as a ``pandas.DataFrame`` (needs pandas: ``qprr[dataframe]``)."""
        return dataframe(self.columns(), "JointTrajectory.to_dataframe()")

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Save every field to an ``.npz`` file (no pickle); :meth:`load` restores it bitwise.

        Returns the path written (``.npz`` appended when missing).
        """
        return save_npz(self, path, "JointTrajectory")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> JointTrajectory:
        """Read a trajectory written by :meth:`save`."""
        return load_npz(cls, path, "JointTrajectory")

    def summary(self) -> Summary:
        """Max task errors, peak joint rate, min σ and cross-check deviation, as plain floats.

        A joint-space motion has no task-space error: those keys are absent and
        ``summary.missing`` (or the KeyError of ``summary[key]``) says why.
        """
        def mx(a: np.ndarray | None) -> float:
            if a is None or not a.size or not np.isfinite(a).any():
                return float("nan")
            return float(np.nanmax(a))

        def mn(a: np.ndarray | None) -> float:
            if a is None or not a.size or not np.isfinite(a).any():
                return float("nan")
            return float(np.nanmin(a))

        values: dict[str, float] = {
            "samples": float(len(self)),
            "duration": self.duration,
            "peak_joint_rate": mx(np.abs(self.qdot)) if self.qdot.size else float("nan"),
            "min_sigma": mn(self.sigma_min),
            "max_deviation": mx(self.deviation),
            "max_active": mx(self.n_active),
            "total_solve_time": float(np.nansum(self.solve_time))
            if self.solve_time is not None else float("nan"),
        }
        missing: dict[str, str] = {}
        task = ("max_position_error", "final_position_error", "max_rotation_error")
        if self.position_error is None or not self.position_error.size:
            why = ("the trajectory has no task-space error (a joint-space motion, or made "
                   "without a desired path)")
            missing.update(dict.fromkeys(task, why))
        else:
            values["max_position_error"] = mx(self.position_error)
            values["final_position_error"] = float(self.position_error[-1])
            values["max_rotation_error"] = mx(self.rotation_error)
        return Summary(values, missing)
