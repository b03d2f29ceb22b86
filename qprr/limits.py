"""Joint position, velocity and acceleration limits as box constraints on θ̇.

At a configuration q and step dt, the limits become the box (mink's ConfigurationLimit does
the same for positions)

    max(−q̇_max, γ(q_min − q)/dt) ≤ θ̇ ≤ min(q̇_max, γ(q_max − q)/dt),

with a gain γ ∈ (0, 1]: after an Euler step q + dt·θ̇ the joint lands at most the fraction γ of
the remaining distance towards its limit, never beyond it. With acceleration limits q̈_max and
the previous step's rate θ̇_prev, the box is intersected with

    θ̇_prev − q̈_max·dt ≤ θ̇ ≤ θ̇_prev + q̈_max·dt

(no acceleration bound when there is no θ̇_prev); an empty intersection is an
:class:`~qprr.errors.InfeasibleError` naming the joints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike

from qprr.constraints import Constraint
from qprr.errors import InfeasibleError, InputError
from qprr.reprs import short_repr
from qprr.validation import (
    check_positive,
    check_scalar,
    check_vector,
    frozen,
    real_array,
    surely_finite,
)

if TYPE_CHECKING:
    from qprr.robot import Robot

#: Slack on "q within its limits": floating-point round-off of an integration step.
POSITION_SLACK = 1e-9


@dataclass(frozen=True, repr=False)
class JointLimits(Constraint):
    """Joint position limits (and optionally velocity and acceleration limits) for the QP.

    Args:
        q_min: Lower position limits (n,), rad or m; −inf for none.
        q_max: Upper position limits (n,); +inf for none.
        qdot_max: Velocity limits (n,) or a scalar, > 0; None for none.
        gain: γ ∈ (0, 1], the fraction of the distance to a limit one step may cover.
        names: Joint names, for error messages.
        qddot_max: Acceleration limits (n,) or a scalar, > 0 (rad/s² or m/s², inf for none);
            None for none. They bound |θ̇ − θ̇_prev| ≤ q̈_max·dt whenever the previous rate
            θ̇_prev is known (``qdot_prev=`` of :func:`qprr.solve`; carried by the planners).
    """

    q_min: np.ndarray
    q_max: np.ndarray
    qdot_max: np.ndarray | None = None
    gain: float = 0.95
    names: Sequence[str] | None = field(default=None, compare=False)
    qddot_max: np.ndarray | None = None

    def __post_init__(self) -> None:
        q_min = real_array(self.q_min, "q_min")
        q_max = real_array(self.q_max, "q_max")
        if q_min.ndim != 1 or q_min.shape != q_max.shape:
            raise InputError("q_min/q_max", f"expected two vectors of shape (n,), got "
                                            f"{q_min.shape} and {q_max.shape}.")
        if np.any(np.isnan(q_min)) or np.any(np.isnan(q_max)):
            raise InputError("q_min/q_max", "contain NaN; use ±inf for an unlimited joint.")
        if np.any(q_min > q_max):
            bad = np.flatnonzero(q_min > q_max).tolist()
            raise InputError("q_min/q_max", f"q_min > q_max at joints {bad}.")
        n = q_min.size
        object.__setattr__(self, "q_min", frozen(q_min))
        object.__setattr__(self, "q_max", frozen(q_max))
        for attr, what in (("qdot_max", "velocity"), ("qddot_max", "acceleration")):
            if getattr(self, attr) is not None:
                object.__setattr__(self, attr, frozen(_per_joint(getattr(self, attr), n, attr,
                                                                 what)))
        object.__setattr__(self, "gain", check_scalar(self.gain, "gain", low=0.0, low_open=True,
                                                      high=1.0))
        if self.names is not None:
            if isinstance(self.names, str) or len(self.names) != n:
                raise InputError("names", f"expected {n} joint names, got {self.names!r}.")
            object.__setattr__(self, "names", tuple(str(x) for x in self.names))

    def __repr__(self) -> str:
        return short_repr(self, ["n", "q_min", "q_max", "qdot_max", "gain", "qddot_max"])

    @classmethod
    def from_robot(cls, robot: Robot, *, velocity: bool = True, acceleration: bool = True,
                   gain: float = 0.95) -> JointLimits:
        """The robot's published position limits, its velocity limits when ``velocity`` and its
        acceleration limits when ``acceleration`` (:attr:`qprr.Robot.qddot_max`: the model's
        custom numeric ``qprr_qddot_max``, one value per planned joint or per joint of the
        chain, rad/s²; none when the model has no such numeric)."""
        qd = robot.qdot_max if velocity and np.any(np.isfinite(robot.qdot_max)) else None
        qdd = robot.qddot_max if acceleration else None
        return cls(robot.q_min, robot.q_max, qd, gain=gain, names=list(robot.joint_names),
                   qddot_max=qdd)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q_min.size)

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_min, q_max)."""
        return self.q_min, self.q_max

    def check_configuration(self, q: np.ndarray) -> np.ndarray:
        """q clipped by round-off into its limits; InfeasibleError when q is really outside."""
        lo, hi = self.q_min - POSITION_SLACK, self.q_max + POSITION_SLACK
        out = np.flatnonzero((q < lo) | (q > hi))
        if out.size:
            joints = [self.joint_name(i) for i in out]
            detail = ", ".join(
                f"{self.joint_name(i)} = {q[i]:.6f} ∉ [{self.q_min[i]:.4f}, {self.q_max[i]:.4f}]"
                for i in out
            )
            raise InfeasibleError(
                f"configuration outside its joint limits: {detail}. Start from a configuration "
                "inside the limits (for instance robot.home).", joints, q[out])
        return cast(np.ndarray, np.clip(q, self.q_min, self.q_max))

    @cached_property
    def uses_qdot_prev(self) -> bool:  # type: ignore[override]
        """True when acceleration limits are set (the box then depends on θ̇_prev)."""
        return self.qddot_max is not None

    def bounds(
        self, q: ArrayLike | None = None, dt: float | None = None,
        qdot_prev: ArrayLike | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Box lb ≤ θ̇ ≤ ub at configuration q for a step dt.

        lb = max(−q̇_max, γ(q_min − q)/dt, θ̇_prev − q̈_max·dt), ub = min(q̇_max,
        γ(q_max − q)/dt, θ̇_prev + q̈_max·dt) (position terms only when q and dt are given,
        velocity terms only when q̇_max is set, acceleration terms only when q̈_max and
        θ̇_prev are).

        Raises:
            InputError: Position and acceleration limits need q and dt, and dt must be > 0.
            InfeasibleError: q lies outside its limits, or the acceleration bound leaves some
                joint no rate within the others.
        """
        if qdot_prev is not None and self.qddot_max is not None:
            if q is None or dt is None:
                raise InputError("q/dt", "acceleration limits turn into rate bounds only with "
                                         "the configuration q and the step dt; pass both.")
            prev = check_vector(qdot_prev, self.n, "qdot_prev", bounded=True)
            lb, ub = self.bounds(q, dt)
            return self._accelerated(lb, ub, prev, check_positive(dt, "dt", "s"))
        if not self._has_position:
            if q is not None:
                q = np.asarray(q, dtype=np.float64)
                if q.shape != (self.n,) or not np.isfinite(q).all():
                    raise InputError("q", f"expected a finite vector of shape ({self.n},), "
                                          f"got {q.shape}.")
            return self._vel_lb.copy(), self._vel_ub.copy()
        if q is None or dt is None:
            raise InputError("q/dt", "position limits turn into rate bounds only with the "
                                     "configuration q and the step dt; pass both to solve().")
        dt = check_positive(dt, "dt", "s")
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.n,):
            raise InputError("q", f"expected shape ({self.n},), got {q.shape}.")
        if not surely_finite(q) and not np.isfinite(q).all():
            raise InputError("q", "contains NaN or inf.")
        if (q < self.q_min).any() or (q > self.q_max).any():
            q = self.check_configuration(q)
        return self.rate_bounds(q, dt)

    def rate_bounds(self, q: np.ndarray, dt: float, out: np.ndarray | None = None, *,
                    qdot_prev: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`bounds` for a finite float64 q of shape (n,) and a float dt > 0, checked only
        as far as the box itself shows: the per-step kernel of :class:`qprr.stepper.Stepper`.

        A q outside its limits turns the sign of a position term; such a q goes through
        :meth:`bounds`, which clips round-off or raises InfeasibleError.
        Without position limits q does not enter the box and is not looked at. (A q that
        :meth:`bounds` has checked and clipped always passes the sign test.) ``out``, a 2×n
        buffer, receives (lb, ub) as its rows; they are returned as views of it. With
        ``qdot_prev`` and acceleration limits the box is intersected with
        θ̇_prev ± q̈_max·dt (:meth:`bounds`).
        """
        if qdot_prev is not None and self.qddot_max is not None:
            lb, ub = self.rate_bounds(q, dt, out)
            return self._accelerated(lb, ub, qdot_prev, dt)
        has_position, vel_lb, vel_ub, q_box = self._cache
        box = np.empty((2, self.n)) if out is None else out
        if not has_position:
            box[0], box[1] = vel_lb, vel_ub
            return box[0], box[1]
        # lb = max(−q̇_max, γ(q_min − q)/dt), ub = min(q̇_max, γ(q_max − q)/dt), both rows of one
        # array (fewer numpy calls: this runs once per step).
        np.subtract(q_box, q, out=box)
        box *= self.gain / dt
        lb, ub = box[0], box[1]
        if not (max(lb.tolist()) <= 0.0 <= min(ub.tolist())):  # (lists: cheaper at n ≈ 7)
            lb, ub = self.bounds(q, dt)
            box[0], box[1] = lb, ub
            return box[0], box[1]
        np.maximum(lb, vel_lb, out=lb)
        np.minimum(ub, vel_ub, out=ub)
        return lb, ub

    def _accelerated(self, lb: np.ndarray, ub: np.ndarray, prev: np.ndarray,
                     dt: float) -> tuple[np.ndarray, np.ndarray]:
        """lb, ub intersected in place with θ̇_prev ± q̈_max·dt; InfeasibleError when empty."""
        assert self.qddot_max is not None  # called only with acceleration limits
        reach = self.qddot_max * dt
        np.maximum(lb, prev - reach, out=lb)
        np.minimum(ub, prev + reach, out=ub)
        if (lb > ub).any():
            bad = np.flatnonzero(lb > ub)
            names = [self.joint_name(i) for i in bad]
            raise InfeasibleError(
                "the acceleration limits leave no feasible rate for "
                + ", ".join(f"{names[j]} (|θ̇ − {prev[i]:.4g}| ≤ {reach[i]:.4g} rad/s outside "
                            "its position/velocity bounds)" for j, i in enumerate(bad))
                + ": the joint cannot brake or speed up enough within one step.",
                names, np.stack([lb[bad], ub[bad]], axis=1))
        return lb, ub

    @property
    def _has_position(self) -> bool:
        return self._cache[0]

    @property
    def _vel_lb(self) -> np.ndarray:
        return self._cache[1]

    @property
    def _vel_ub(self) -> np.ndarray:
        return self._cache[2]

    # (the base class's plain attribute; a cached_property can be set on an instance too)
    @cached_property
    def bounded(self) -> bool:  # type: ignore[override]
        """True when some joint has a finite position or velocity limit."""
        return bool(self._cache[0] or np.isfinite(self._vel_ub).any())

    @cached_property
    def _cache(self) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray]:
        """(has position limits, −q̇_max, q̇_max, the rows (q_min, q_max))."""
        has_position = bool(np.isfinite(self.q_min).any() or np.isfinite(self.q_max).any())
        q_box = np.stack([self.q_min, self.q_max])
        if self.qdot_max is None:
            return has_position, np.full(self.n, -np.inf), np.full(self.n, np.inf), q_box
        return has_position, -self.qdot_max, self.qdot_max.copy(), q_box


def _per_joint(value: ArrayLike, n: int, name: str, what: str) -> np.ndarray:
    """A per-joint limit (scalar or (n,)), > 0 (inf for none), as a new (n,) array."""
    a = real_array(value, name)
    if a.ndim > 1 or (a.ndim == 1 and a.shape != (n,)):
        raise InputError(name, f"expected a scalar or a vector of shape ({n},), got shape "
                               f"{a.shape}.")
    out: np.ndarray = np.broadcast_to(a, (n,)).copy()
    if np.any(np.isnan(out)) or np.any(out <= 0.0):
        raise InputError(name, f"{what} limits must be > 0 (inf for none), got {out}.")
    return out
