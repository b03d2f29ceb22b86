"""Time scalings s(t): [0, T] → [0, 1] that turn a path into a trajectory.

A path g(s) is parametrized by s ∈ [0, 1]; a time scaling s(t) with s(0) = 0 and s(T) = 1
says how fast it is followed (Lynch & Park §9.1, §9.2.2). The chain rule then gives the
velocity ġ = (dg/ds)·ṡ, so every twist of a time-scaled path is ṡ(t) times the twist of the
geometric path.

A scaling is built in two layers:

* :class:`ScalingProfile`, the normalized σ(τ) on τ ∈ [0, 1] with its derivatives σ′, σ″;
* :class:`TimeScaling`, the profile stretched to a duration T: s(t) = σ(t/T),
  ṡ(t) = σ′(t/T)/T, s̈(t) = σ″(t/T)/T².

The built-in profiles (Lynch & Park §9.2.2.1, polynomial time scalings):

* ``"linear"``:  σ(τ) = τ                     (constant speed; ṡ jumps at the ends)
* ``"cubic"``:   σ(τ) = 3τ² − 2τ³             (rest-to-rest: σ′(0) = σ′(1) = 0)
* ``"quintic"``: σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵     (also σ″(0) = σ″(1) = 0)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from qprr.errors import InputError
from qprr.lie import check_positive

#: A normalized scaling function τ ↦ σ(τ), vectorized over numpy arrays.
ScalarFunction = Callable[[np.ndarray], np.ndarray]

#: Largest number of samples :func:`sample_times` will produce (guards against dt typos).
MAX_SAMPLES = 10_000_000

#: A final step shorter than this fraction of dt is merged into the previous one.
_MERGE_FRACTION = 1e-6

# Finite-difference step (in τ) for profiles given only as a function (fourth-order stencils:
# truncation ~h⁴, rounding ~ε/h for σ′ and ~50ε/h² for σ″).
_H = 1e-3


def _linear(tau: np.ndarray) -> np.ndarray:
    """σ(τ) = τ."""
    return cast(np.ndarray, np.asarray(tau, dtype=np.float64).copy())


def _linear_d(tau: np.ndarray) -> np.ndarray:
    """σ′(τ) = 1."""
    return np.ones_like(np.asarray(tau, dtype=np.float64))


def _linear_dd(tau: np.ndarray) -> np.ndarray:
    """σ″(τ) = 0."""
    return np.zeros_like(np.asarray(tau, dtype=np.float64))


def _cubic(tau: np.ndarray) -> np.ndarray:
    """σ(τ) = 3τ² − 2τ³ (Lynch & Park §9.2.2.1, third-order polynomial, rest to rest)."""
    return cast(np.ndarray, tau * tau * (3.0 - 2.0 * tau))


def _cubic_d(tau: np.ndarray) -> np.ndarray:
    """σ′(τ) = 6τ − 6τ² = 6τ(1 − τ)."""
    return 6.0 * tau * (1.0 - tau)


def _cubic_dd(tau: np.ndarray) -> np.ndarray:
    """σ″(τ) = 6 − 12τ."""
    return 6.0 - 12.0 * tau


def _quintic(tau: np.ndarray) -> np.ndarray:
    """σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵ (Lynch & Park §9.2.2.1, fifth-order polynomial)."""
    return tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))


def _quintic_d(tau: np.ndarray) -> np.ndarray:
    """σ′(τ) = 30τ² − 60τ³ + 30τ⁴ = 30τ²(1 − τ)²."""
    return 30.0 * tau**2 * (1.0 - tau) ** 2


def _quintic_dd(tau: np.ndarray) -> np.ndarray:
    """σ″(τ) = 60τ − 180τ² + 120τ³ = 60τ(1 − τ)(1 − 2τ)."""
    return 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)


@dataclass(frozen=True)
class ScalingProfile:
    """A normalized time scaling σ(τ) on τ ∈ [0, 1], with σ(0) = 0 and σ(1) = 1.

    Attributes:
        name: Label used in reprs and trajectory ``method`` strings.
        s: τ ↦ σ(τ), vectorized over numpy arrays.
        ds: τ ↦ dσ/dτ.
        dds: τ ↦ d²σ/dτ².
    """

    name: str
    s: ScalarFunction
    ds: ScalarFunction
    dds: ScalarFunction

    @classmethod
    def from_function(cls, f: Callable[[float], float], name: str | None = None) -> ScalingProfile:
        """Wrap a user function σ(τ) whose derivatives are not known in closed form.

        σ′ and σ″ are computed by fourth-order finite differences with step h = 1e-3 in τ
        (Fornberg's stencils): central inside [2h, 1 − 2h], e.g.

            σ′(τ) ≈ (σ(τ−2h) − 8σ(τ−h) + 8σ(τ+h) − σ(τ+2h)) / 12h,
            σ″(τ) ≈ (−σ(τ−2h) + 16σ(τ−h) − 30σ(τ) + 16σ(τ+h) − σ(τ+2h)) / 12h²,

        and one-sided (forward at τ = 0, backward at τ = 1) near the ends, so ``f`` is only
        evaluated on [0, 1]. Expect ~1e-10 accuracy on σ′ and ~1e-8 on σ″ for smooth σ of
        order one (exact up to rounding for polynomials of degree ≤ 4 / 5). Pass a
        :class:`ScalingProfile` with exact derivatives instead when you have them.

        Args:
            f: τ ↦ σ(τ); may be scalar-only (it is then evaluated element by element).
            name: Label; defaults to the function's ``__name__``.

        Returns:
            The profile.

        Raises:
            InputError: If ``f`` is not callable, returns non-finite values on [0, 1], or
                misses σ(0) = 0 or σ(1) = 1 by more than 1e-9.
        """
        if not callable(f):
            raise InputError("timing", f"expected a name, a ScalingProfile or a callable τ ↦ s(τ), "
                                       f"got {type(f).__name__}.")
        fv = _vectorize(f)
        grid = np.linspace(0.0, 1.0, 101)
        vals = fv(grid)
        if not np.all(np.isfinite(vals)):
            k = int(np.flatnonzero(~np.isfinite(vals))[0])
            raise InputError("timing", f"the scaling function returned {vals[k]} at τ = "
                                       f"{grid[k]:.2f}; it must be finite on [0, 1].")
        if abs(vals[0]) > 1e-9 or abs(vals[-1] - 1.0) > 1e-9:
            raise InputError("timing", f"a time scaling needs s(0) = 0 and s(1) = 1, got "
                                       f"s(0) = {vals[0]:.3g}, s(1) = {vals[-1]:.3g}; rescale it "
                                       "as (f(τ) − f(0)) / (f(1) − f(0)).")
        label = str(name or getattr(f, "__name__", "custom"))

        def ds(tau: np.ndarray) -> np.ndarray:
            return _derivative(fv, np.asarray(tau, dtype=np.float64), 1)

        def dds(tau: np.ndarray) -> np.ndarray:
            return _derivative(fv, np.asarray(tau, dtype=np.float64), 2)

        return cls(name=label, s=fv, ds=ds, dds=dds)


LINEAR = ScalingProfile("linear", _linear, _linear_d, _linear_dd)
CUBIC = ScalingProfile("cubic", _cubic, _cubic_d, _cubic_dd)
QUINTIC = ScalingProfile("quintic", _quintic, _quintic_d, _quintic_dd)

#: The built-in profiles by name.
PROFILES: dict[str, ScalingProfile] = {p.name: p for p in (LINEAR, CUBIC, QUINTIC)}

#: What :func:`time_scaling` accepts as its first argument.
TimingSpec = str | ScalingProfile | Callable[[float], float]


class TimeScaling:
    """A profile σ stretched to [0, T]: s(t) = σ(t/T), ṡ = σ′(t/T)/T, s̈ = σ″(t/T)/T².

    The time is clamped to [0, T]: before 0 and after T, s holds 0 and 1, and ṡ, s̈ hold their
    end values (zero for ``"cubic"`` and ``"quintic"``, 1/T for ``"linear"``) — the same
    convention as :class:`qprr.trajectory.JointSpline`.

    Args:
        profile: The normalized scaling.
        duration: T > 0, s.

    Raises:
        InputError: If ``duration`` is not a finite positive number.
    """

    def __init__(self, profile: ScalingProfile, duration: float) -> None:
        self.profile = profile
        self.duration = check_duration(duration)

    @property
    def name(self) -> str:
        """The profile's name."""
        return self.profile.name

    def _tau(self, t: float | np.ndarray) -> float | np.ndarray:
        if type(t) is float:  # the common call, one time: plain floats are ~10× cheaper
            if not math.isfinite(t):
                raise InputError("t", "contains NaN or inf; pass finite times.")
            return min(max(t / self.duration, 0.0), 1.0)
        a = np.asarray(t, dtype=np.float64)
        if not np.all(np.isfinite(a)):
            raise InputError("t", "contains NaN or inf; pass finite times.")
        return np.clip(a / self.duration, 0.0, 1.0)

    @staticmethod
    def _out(t: float | np.ndarray, v: np.ndarray) -> float | np.ndarray:
        return float(v) if np.ndim(t) == 0 else np.asarray(v, dtype=np.float64)

    def s(self, t: float | np.ndarray) -> float | np.ndarray:
        """s(t) = σ(t/T); a float for a scalar t, else an array shaped like t."""
        # the profiles take a float τ too (the scalar fast path of _tau)
        return self._out(t, self.profile.s(self._tau(t)))  # type: ignore[arg-type]

    def sdot(self, t: float | np.ndarray) -> float | np.ndarray:
        """ṡ(t) = σ′(t/T)/T, 1/s (chain rule)."""
        # the profiles take a float τ too (the scalar fast path of _tau)
        return self._out(t, self.profile.ds(self._tau(t)) / self.duration)  # type: ignore[arg-type]

    def sddot(self, t: float | np.ndarray) -> float | np.ndarray:
        """s̈(t) = σ″(t/T)/T², 1/s²."""
        # the profiles take a float τ too (the scalar fast path of _tau)
        return self._out(t, self.profile.dds(self._tau(t)) / self.duration**2)  # type: ignore[arg-type]

    def __repr__(self) -> str:
        return f"TimeScaling({self.name!r}, duration={self.duration!r})"


def time_scaling(spec: TimingSpec | TimeScaling, duration: float) -> TimeScaling:
    """Build the time scaling s(t) on [0, duration].

    Args:
        spec: ``"linear"``, ``"cubic"`` or ``"quintic"``; a :class:`ScalingProfile` (exact
            derivatives); a :class:`TimeScaling` (its profile is re-stretched to ``duration``);
            or a callable τ ↦ σ(τ) on [0, 1] with σ(0) = 0, σ(1) = 1 (derivatives by finite
            differences, see :meth:`ScalingProfile.from_function`).
        duration: T > 0, s.

    Returns:
        The :class:`TimeScaling` with ``s(t)``, ``sdot(t)``, ``sddot(t)``.

    Raises:
        InputError: For an unknown name (the message lists the valid ones), a callable that
            is not a time scaling, or a non-positive duration.
    """
    if isinstance(spec, TimeScaling):
        return TimeScaling(spec.profile, duration)
    if isinstance(spec, ScalingProfile):
        return TimeScaling(spec, duration)
    if isinstance(spec, str):
        key = spec.strip().lower()
        if key not in PROFILES:
            raise InputError("timing", f"unknown time scaling {spec!r}; valid names are "
                                       f"{sorted(PROFILES)}, or pass a callable τ ↦ s(τ).")
        return TimeScaling(PROFILES[key], duration)
    return TimeScaling(ScalingProfile.from_function(spec), duration)


def check_duration(duration: float, name: str = "duration") -> float:
    """Return ``duration`` as a float, or raise :class:`InputError` unless it is finite and > 0."""
    return check_positive(duration, name, "s")


def sample_times(duration: float, dt: float, t_start: float = 0.0) -> np.ndarray:
    """Sample times t_start, t_start + dt, …, ending exactly at t_start + duration.

    The times are t_start + k·dt for k·dt < duration, then t_start + duration. A final step
    shorter than 1e-6·dt is merged into the previous one (so the last step is at most
    (1 + 1e-6)·dt long and never degenerate); a dt larger than the duration gives the two
    end times only.

    Args:
        duration: Length of the interval, > 0, s.
        dt: Sample spacing, > 0, s.
        t_start: First time, s.

    Returns:
        Strictly increasing times (N,), N ≥ 2.

    Raises:
        InputError: If ``dt`` or ``duration`` is not finite and positive, or if the grid
            would exceed 10 million samples.
    """
    T = check_duration(duration)
    h = check_duration(dt, "dt")
    n_steps = T / h
    if n_steps > MAX_SAMPLES:
        raise InputError("dt", f"dt = {h:.3g} s over {T:.3g} s gives {n_steps:.3g} samples "
                               f"(more than {MAX_SAMPLES}); increase dt.")
    k = np.arange(math.ceil(n_steps) + 1, dtype=np.float64) * h
    k = k[k < T - _MERGE_FRACTION * h]
    if k.size == 0:  # dt > 1e6·T: keep t_start, so the grid is just the two end times
        k = np.zeros(1)
    return float(t_start) + np.append(k, T)


def _vectorize(f: Callable[[float], float]) -> ScalarFunction:
    """A numpy-vectorized version of f: tried on an array first, element by element otherwise."""
    probe = np.array([0.0, 0.25, 1.0])
    try:
        out = np.asarray(f(probe), dtype=np.float64)  # type: ignore[arg-type]
        vectorized = out.shape == probe.shape
    except Exception:  # any failure means "a scalar-only function"
        vectorized = False

    if vectorized:
        def fv(tau: np.ndarray) -> np.ndarray:
            return np.asarray(f(np.asarray(tau, dtype=np.float64)), dtype=np.float64)  # type: ignore[arg-type]
    else:
        def fv(tau: np.ndarray) -> np.ndarray:
            a = np.asarray(tau, dtype=np.float64)
            flat = np.array([float(f(float(x))) for x in a.ravel()])
            return flat.reshape(a.shape)
    return fv


# Finite-difference stencils (offsets in steps, weights): fourth-order central and one-sided
# formulas for σ′ (divide by h) and σ″ (divide by h²) (Fornberg, Math. Comp. 51, 1988).
_CENTRAL = {1: ((-2, -1, 1, 2), (1.0, -8.0, 8.0, -1.0)),
            2: ((-2, -1, 0, 1, 2), (-1.0, 16.0, -30.0, 16.0, -1.0))}
_FORWARD = {1: ((0, 1, 2, 3, 4), (-25.0, 48.0, -36.0, 16.0, -3.0)),
            2: ((0, 1, 2, 3, 4, 5), (45.0, -154.0, 214.0, -156.0, 61.0, -10.0))}


def _stencil(f: ScalarFunction, tau: np.ndarray, h: float,
             stencil: tuple[tuple[int, ...], tuple[float, ...]]) -> np.ndarray:
    offsets, weights = stencil
    total = np.zeros_like(tau)
    for k, w in zip(offsets, weights, strict=True):
        total += w * f(tau + k * h)
    return total / 12.0


def _derivative(f: ScalarFunction, tau: np.ndarray, order: int) -> np.ndarray:
    """d^order σ/dτ^order by fourth-order differences, evaluating σ only on [0, 1].

    Central inside [2h, 1 − 2h], forward near τ = 0 and backward near τ = 1 (the backward
    stencil is the forward one with h → −h, hence the sign (−1)^order). Error ~h⁴σ⁽⁵⁾ (σ′)
    or ~h⁴σ⁽⁶⁾ (σ″) plus rounding ~ε/h or ~50ε/h².
    """
    h = _H
    shape = np.shape(tau)
    tau = np.atleast_1d(np.clip(tau, 0.0, 1.0))
    out = np.empty_like(tau)
    lo, hi = tau < 2 * h, tau > 1.0 - 2 * h
    mid = ~(lo | hi)
    if np.any(mid):
        out[mid] = _stencil(f, tau[mid], h, _CENTRAL[order])
    if np.any(lo):
        out[lo] = _stencil(f, tau[lo], h, _FORWARD[order])
    if np.any(hi):
        out[hi] = (-1.0) ** order * _stencil(f, tau[hi], -h, _FORWARD[order])
    return out.reshape(shape) / h**order


__all__ = [
    "CUBIC",
    "LINEAR",
    "PROFILES",
    "QUINTIC",
    "ScalingProfile",
    "TimeScaling",
    "TimingSpec",
    "check_duration",
    "sample_times",
    "time_scaling",
]
