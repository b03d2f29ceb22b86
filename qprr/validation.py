"""Argument checks, written once for every entry point.

Each check turns what a caller may pass (lists, tuples, numpy arrays of any real dtype) into a
fresh float64 array, or raises :class:`~qprr.errors.InputError` naming the argument and saying
what to pass instead. Complex numbers, strings, ``None``, ragged nested lists and object arrays
are refused, never coerced (numpy would drop an imaginary part silently).

Magnitudes are bounded as well as finiteness: the QPs square J, ξ and the weights, so an entry
above :data:`MAX_MAGNITUDE` (1e150, whose square is still a float64) would overflow inside the
solver and come back as a silent 0 or inf.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from qprr.errors import InputError

#: The two frames of a Jacobian and twist: body (g⁻¹ġ = J^b θ̇) and spatial (ġg⁻¹ = J^s θ̇).
FRAMES = ("body", "spatial")

#: Policies of the cross-check against the closed form.
CROSS_CHECK_POLICIES = ("raise", "warn", "off")

#: Largest |entry| of J, ξ or a weight: its square (and a few sums of squares) stay finite.
MAX_MAGNITUDE = 1e150

_REAL_KINDS = "biuf"  # bool, signed, unsigned, float


#: The float64 dtype (a singleton: ``a.dtype is F64`` is the cheap test of the per-step paths).
F64 = np.dtype(np.float64)


def surely_finite(a: np.ndarray) -> bool:
    """A cheap test for per-step inputs: True proves every entry of the float64 array ``a``
    finite (the sum of its entries is finite only then: NaN and inf propagate, quietly). False
    means an entry is NaN or inf, or that entries near the float64 limit made the sum overflow:
    confirm with ``np.isfinite`` before refusing. The sum is taken over Python floats for up to
    :data:`_SMALL` entries (a 7-vector in about half the time of ``a.dot(a)``, whose BLAS
    dispatch dominates at that size), else as ``a.dot(a)``."""
    flat = a if a.ndim == 1 else a.reshape(-1)
    if flat.shape[0] <= _SMALL:
        return math.isfinite(sum(flat.tolist()))
    return math.isfinite(flat.dot(flat))


#: Up to this many entries :func:`surely_finite` sums Python floats (measured: about half the
#: time of ``a.dot(a)`` for 7 entries, even at 16, slower at 42).
_SMALL = 16


def real_array(x: ArrayLike, name: str) -> np.ndarray:
    """``x`` as a new float64 array; InputError for complex, text, None, ragged or objects."""
    if x is None:
        raise InputError(name, "is None; pass an array of real numbers.")
    if isinstance(x, (str, bytes)):
        raise InputError(name, f"expected real numbers, got the string {x!r}.")
    try:
        a = np.asarray(x)
    except (ValueError, TypeError) as err:  # ragged nested sequences
        raise InputError(name, f"is not a rectangular array of numbers ({err}).") from None
    if a.dtype.kind not in _REAL_KINDS:
        what = "complex numbers" if a.dtype.kind == "c" else f"dtype {a.dtype}"
        raise InputError(name, f"expected real numbers, got {what}; pass a float array "
                               "(take .real explicitly if that is what you mean).")
    return np.array(a, dtype=np.float64)


def finite_array(x: ArrayLike, name: str, *, shape: tuple[int, ...] | None = None,
                 ndim: int | None = None, bounded: bool = False) -> np.ndarray:
    """:func:`real_array` that is also finite, of the given shape or number of dimensions, and
    (``bounded``) no larger in magnitude than :data:`MAX_MAGNITUDE`."""
    a = real_array(x, name)
    if shape is not None and a.shape != shape:
        raise InputError(name, f"expected shape {shape}, got {a.shape}.")
    if ndim is not None and a.ndim != ndim:
        raise InputError(name, f"expected a {ndim}-D array, got shape {a.shape}.")
    check_finite(a, name)
    if bounded and a.size and float(np.abs(a).max()) > MAX_MAGNITUDE:
        raise InputError(name, f"has entries of magnitude {float(np.abs(a).max()):.1e} > "
                               f"{MAX_MAGNITUDE:.0e}: the QP squares them, which overflows "
                               "float64; rescale the problem (e.g. change units).")
    return a


def check_finite(x: ArrayLike, name: str) -> np.ndarray:
    """``x`` as float64, raising :class:`InputError` if it holds NaN or inf (no copy when it
    already is a float64 array)."""
    a = x if isinstance(x, np.ndarray) and x.dtype == np.float64 else real_array(x, name)
    # A finite sum proves every entry finite (NaN and ±inf propagate); only a non-finite sum,
    # which finite entries can also give by overflow (silenced), needs the element-wise test.
    with np.errstate(over="ignore", invalid="ignore"):
        total = a.sum()
    if not math.isfinite(total) and not np.isfinite(a).all():
        raise InputError(name, "contains NaN or inf; pass finite values.")
    return a


def check_vector(x: ArrayLike, n: int, name: str, *, bounded: bool = False) -> np.ndarray:
    """``x`` as a new finite float64 vector of shape (n,), or :class:`InputError`."""
    return finite_array(x, name, shape=(n,), bounded=bounded)


def per_joint(value: Any, default: ArrayLike, n: int, name: str, *,
              positive: bool) -> np.ndarray:
    """A per-joint setting: a scalar or n numbers → (n,) float64; None → ``default``.

    ``positive``: limits, > 0 (inf for none); otherwise gains, finite and ≥ 0. NaN is refused.
    """
    if value is None:
        return np.array(default, dtype=np.float64)
    a = real_array(value, name)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise InputError(name, f"expected a scalar or shape ({n},) (one per joint), got "
                               f"shape {a.shape}.")
    if np.any(np.isnan(a)):
        raise InputError(name, "contains NaN.")
    if positive and np.any(a <= 0.0):
        raise InputError(name, f"must be > 0 (inf for unlimited), got {a}.")
    if not positive:
        if np.any(a < 0.0):
            raise InputError(name, f"gains must be ≥ 0, got {a}.")
        if not np.all(np.isfinite(a)):
            raise InputError(name, "gains must be finite.")
    return a


def check_scalar(x: Any, name: str, *, low: float = -math.inf, high: float = math.inf,
                 low_open: bool = False, unit: str = "") -> float:
    """``x`` as a finite float in [low, high] (or (low, high] with ``low_open``)."""
    what = f" ({unit})" if unit else ""
    if isinstance(x, (bool, np.bool_)) or isinstance(x, (str, bytes)) or x is None:
        raise InputError(name, f"expected a number{what}, got {x!r}.")
    try:
        complex_ = isinstance(x, complex) or np.iscomplexobj(x)
    except (TypeError, ValueError):  # (a ragged sequence: float() below refuses it)
        complex_ = False
    if complex_:
        raise InputError(name, f"expected a real number{what}, got {x!r}.")
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InputError(name, f"expected a number{what}, got {x!r}.") from None
    too_low = v <= low if low_open else v < low
    if not math.isfinite(v) or too_low or v > high:
        lo = "(" if low_open else "["
        raise InputError(name, f"must be a finite number in {lo}{low:g}, {high:g}]{what}, "
                               f"got {x!r}.")
    return v


def check_positive(x: Any, name: str, unit: str = "") -> float:
    """``x`` as a float, or :class:`InputError` unless it is a finite number > 0."""
    return check_scalar(x, name, low=0.0, low_open=True, unit=unit)


def check_choice(value: Any, choices: Sequence[str], name: str) -> str:
    """``value`` if it is one of ``choices``, else :class:`InputError` listing them."""
    if not isinstance(value, str) or value not in choices:
        raise InputError(name, f"expected one of {tuple(choices)}, got {value!r}.")
    return value


def check_frame(frame: Any) -> str:
    """``"body"`` or ``"spatial"`` (:data:`FRAMES`), else :class:`InputError`."""
    return check_choice(frame, FRAMES, "frame")


def check_spd(W: ArrayLike | None, n: int | None, name: str) -> np.ndarray | None:
    """W as a new, read-only, symmetric positive definite float64 (n×n) matrix, or InputError.

    A vector of length n is read as the diagonal of W. ``n=None`` takes n from W itself.
    """
    if W is None:
        return None
    a = finite_array(W, name, bounded=True)
    if a.size == 0:
        raise InputError(name, f"is empty (shape {a.shape}); pass an n×n matrix or n weights.")
    if a.ndim == 1:
        a = np.diag(a)
    if a.ndim != 2 or a.shape[0] != a.shape[1] or (n is not None and a.shape[0] != n):
        size = "n" if n is None else str(n)
        raise InputError(name, f"expected shape ({size}, {size}) (or ({size},) for a "
                               f"diagonal), got {a.shape}.")
    if not np.allclose(a, a.T, rtol=1e-10, atol=1e-12 * max(1.0, float(np.abs(a).max()))):
        raise InputError(name, "is not symmetric; pass (W + Wᵀ)/2 if that is what you mean.")
    a = 0.5 * (a + a.T)
    try:
        np.linalg.cholesky(a)
    except np.linalg.LinAlgError:
        eig = float(np.linalg.eigvalsh(a).min())
        raise InputError(
            name, f"is not positive definite (smallest eigenvalue {eig:.3e}); weights must be SPD."
        ) from None
    return frozen(a)


def frozen(a: np.ndarray) -> np.ndarray:
    """``a`` marked read-only (the objects that keep arrays own a private, frozen copy)."""
    a.setflags(write=False)
    return a


__all__ = [
    "CROSS_CHECK_POLICIES",
    "F64",
    "FRAMES",
    "MAX_MAGNITUDE",
    "check_choice",
    "check_finite",
    "check_frame",
    "check_positive",
    "check_scalar",
    "check_spd",
    "check_vector",
    "finite_array",
    "frozen",
    "per_joint",
    "real_array",
    "surely_finite",
]
