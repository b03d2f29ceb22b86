"""Joint-space reference motions θ(t): lines and splines through joint waypoints."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import cast

import numpy as np

from qprr import lie
from qprr.errors import InputError
from qprr.timing import TimeScaling, TimingSpec, check_duration, sample_times, time_scaling
from qprr.trajectory import JointTrajectory, PiecewiseReference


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
        return cast(np.ndarray, self.q0 + s[..., None] * self._dq)

    def qdot(self, t: float | np.ndarray) -> np.ndarray:
        """ṡ(t)(θ1 − θ0)."""
        return cast(np.ndarray, np.asarray(self.timing.sdot(self._clamp(t)))[..., None] * self._dq)

    def qddot(self, t: float | np.ndarray) -> np.ndarray:
        """s̈(t)(θ1 − θ0)."""
        return cast(np.ndarray, np.asarray(self.timing.sddot(self._clamp(t)))[..., None] * self._dq)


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
        from scipy.interpolate import CubicSpline  # (not with import qprr)

        self._set_spline(CubicSpline(ta, qa, axis=0, bc_type=((1, v0), (1, v1))), ta[0], ta[-1])


__all__ = ["JointLine", "JointSplineMotion"]
