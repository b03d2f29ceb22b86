"""qprr.validation: the argument checks every entry point uses. Each turns what a caller may pass
into a fresh float64 array (or float, or choice), or raises an InputError naming the argument."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import qprr
from qprr.validation import (
    CROSS_CHECK_POLICIES,
    FRAMES,
    MAX_MAGNITUDE,
    check_choice,
    check_finite,
    check_frame,
    check_positive,
    check_scalar,
    check_spd,
    check_vector,
    finite_array,
    frozen,
    real_array,
)


def refused(argument: str, fn, *args, match: str | None = None, **kwargs) -> qprr.InputError:
    """fn(*args, **kwargs) raises an InputError (a ValueError) naming ``argument`` first."""
    with pytest.raises(qprr.InputError, match=match) as info:
        fn(*args, **kwargs)
    assert isinstance(info.value, ValueError)
    assert info.value.argument == argument
    assert str(info.value).startswith(f"{argument}: ")
    return info.value


# --- real_array: what is refused, what is accepted ------------------------------------------


NOT_REAL = {
    "complex": (np.ones(3) + 1j, "complex"),
    "complex_list": ([1.0, 2 + 1j, 3.0], "complex"),
    "complex_zero_imaginary": (np.ones(3, dtype=complex), "complex"),
    "str": ("1.0", "string"),
    "bytes": (b"1.0", "string"),
    "str_in_list": ([1.0, "a", 3.0], "dtype <U"),
    "none": (None, "None"),
    "ragged": ([[1.0, 2.0], [3.0]], "rectangular"),
    "object": (np.array([1.0, 2.0, None], dtype=object), "dtype object"),
    "object_numbers": (np.array([1.0, 2.0, 3.0], dtype=object), "dtype object"),
}


@pytest.mark.parametrize(("x", "match"), NOT_REAL.values(), ids=NOT_REAL.keys())
def test_real_array_refuses(x, match):
    refused("W", real_array, x, "W", match=match)
    # ... and so does every check built on it, naming the argument it was given.
    refused("xi", finite_array, x, "xi", match=match)
    refused("q", check_vector, x, 3, "q", match=match)
    if x is not None:  # check_spd(None) is "no weight"
        refused("Wx", check_spd, x, 3, "Wx", match=match)


@pytest.mark.parametrize(("x", "match"), [NOT_REAL["complex"], NOT_REAL["str_in_list"],
                                          NOT_REAL["ragged"], NOT_REAL["object"]],
                         ids=["complex", "str", "ragged", "object"])
def test_entry_points_refuse_non_real_input(x, match):
    J = np.eye(6)[:, :3]
    xi = np.zeros(6)
    refused("J", qprr.solve, x, xi, qprr.Damped(), match=match)
    refused("xi", qprr.solve, J, x, qprr.Damped(), match=match)


@pytest.mark.parametrize("x", [
    [1, 2, 3], (1.0, 2.0, 3.0), [True, False, True], np.arange(3, dtype=np.int32),
    np.arange(3, dtype=np.uint8), np.arange(3, dtype=np.float32), np.arange(3.0),
], ids=["int_list", "tuple", "bools", "int32", "uint8", "float32", "float64"])
def test_real_array_accepts_real_sequences_as_a_fresh_float64_array(x):
    a = real_array(x, "q")
    assert a.dtype == np.float64 and a.shape == (3,)
    np.testing.assert_array_equal(a, np.asarray(x, dtype=np.float64))
    if isinstance(x, np.ndarray):
        assert not np.shares_memory(a, x)  # a copy, even of a float64 array
    a[0] = 99.0
    assert np.asarray(x)[0] != 99.0
    np.testing.assert_array_equal(check_vector(x, 3, "q"), np.asarray(x, dtype=np.float64))
    assert real_array(5, "dt").shape == () and real_array([[1, 2], [3, 4]], "J").shape == (2, 2)


# --- finite_array, check_finite, check_vector ------------------------------------------------


def test_finite_array_shape_ndim_and_finiteness():
    assert finite_array(np.zeros((2, 3)), "J", shape=(2, 3)).shape == (2, 3)
    refused("J", finite_array, np.zeros((3, 2)), "J", shape=(2, 3), match=r"shape \(2, 3\)")
    refused("xi", finite_array, np.zeros((2, 3)), "xi", ndim=1, match="1-D")
    for bad in (np.nan, np.inf, -np.inf):
        refused("J", finite_array, [1.0, bad], "J", match="NaN or inf")
        refused("q", check_vector, [0.0, bad, 0.0], 3, "q", match="NaN or inf")
        refused("x", check_finite, np.array([bad, 0.0]), "x", match="NaN or inf")
    refused("q", check_vector, np.zeros(4), 3, "q", match=r"shape \(3,\)")
    refused("q", check_vector, np.zeros((1, 3)), 3, "q", match=r"shape \(3,\)")


def test_check_finite_keeps_a_float64_array_and_accepts_a_sum_that_overflows():
    a = np.array([1.0, 2.0])
    assert check_finite(a, "x") is a  # no copy
    b = check_finite([1, 2], "x")
    assert b.dtype == np.float64
    big = np.array([1e308, 1e308, -1e308])  # finite entries whose sum overflows
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert check_finite(big, "x") is big


def test_check_finite_of_large_finite_entries_is_silent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_finite(np.array([1e308, 1e308]), "x")


def test_max_magnitude():
    assert MAX_MAGNITUDE == 1e150
    assert math.isfinite(MAX_MAGNITUDE**2)
    edge = np.array([MAX_MAGNITUDE, -MAX_MAGNITUDE])
    np.testing.assert_array_equal(finite_array(edge, "J", bounded=True), edge)
    for bad in (1.01 * MAX_MAGNITUDE, -1e200):
        err = refused("J", finite_array, [0.0, bad], "J", bounded=True, match="magnitude")
        assert "rescale" in str(err)
        refused("xi", check_vector, [0.0, bad], 2, "xi", bounded=True, match="magnitude")
        refused("W", check_spd, [1.0, abs(bad)], 2, "W", match="magnitude")
    # Unbounded checks accept any finite magnitude; an empty array has no magnitude.
    assert finite_array([1e300], "q")[0] == 1e300
    assert finite_array(np.zeros(0), "q", bounded=True).shape == (0,)
    # The entry points bound J and ξ.
    J = np.eye(6)
    J[0, 0] = 1e151
    refused("J", qprr.solve, J, np.zeros(6), qprr.Damped(), match="magnitude")
    refused("xi", qprr.solve, np.eye(6), np.full(6, 1e151), qprr.Damped(), match="magnitude")


# --- check_spd ------------------------------------------------------------------------------


def test_check_spd_returns_a_frozen_symmetric_copy():
    rng = np.random.default_rng(0)
    A = rng.standard_normal((4, 4))
    W = A @ A.T + 4 * np.eye(4)
    W_in = W.copy()
    W_in[0, 1] += 1e-13  # symmetric within the tolerance, not bitwise
    out = check_spd(W_in, 4, "W")
    assert out.dtype == np.float64 and out.shape == (4, 4)
    assert not out.flags.writeable
    with pytest.raises(ValueError):
        out[0, 0] = 1.0
    np.testing.assert_array_equal(out, out.T)  # exactly symmetric: (W + Wᵀ)/2
    np.testing.assert_allclose(out, W, rtol=0, atol=1e-12)
    assert not np.shares_memory(out, W_in)
    W_in[2, 2] = 100.0
    assert out[2, 2] != 100.0  # the caller's array does not reach it
    assert W_in.flags.writeable  # ... and the caller's array is not frozen
    # A vector is the diagonal; n=None takes n from W; None is None.
    np.testing.assert_array_equal(check_spd([1.0, 2.0, 3.0], 3, "W"), np.diag([1.0, 2.0, 3.0]))
    assert not check_spd([1.0, 2.0], None, "W").flags.writeable
    assert check_spd(np.eye(5), None, "W").shape == (5, 5)
    assert check_spd([[2, 0], [0, 3]], 2, "W").dtype == np.float64
    assert check_spd(None, 3, "W") is None


def test_check_spd_refuses():
    refused("W", check_spd, np.diag([1.0, -1.0, 2.0]), 3, "W", match="not positive definite")
    refused("W", check_spd, [1.0, 0.0, 2.0], 3, "W", match="not positive definite")
    err = refused("Wx", check_spd, np.array([[1.0, 2.0], [2.0, 1.0]]), 2, "Wx",
                  match="not positive definite")
    assert "-1.000e+00" in str(err)  # the smallest eigenvalue
    refused("W", check_spd, np.array([[2.0, 0.5], [0.0, 2.0]]), 2, "W", match="not symmetric")
    refused("W", check_spd, np.array([[2.0, 1e-6], [0.0, 2.0]]), 2, "W", match="not symmetric")
    for empty in ([], np.zeros((0, 0)), np.zeros((0, 3))):
        refused("W", check_spd, empty, None, "W", match="empty")
        refused("W", check_spd, empty, 3, "W", match="empty")
    refused("W", check_spd, np.eye(3), 4, "W", match=r"shape \(4, 4\)")
    refused("W", check_spd, np.ones(3), 4, "W", match=r"shape \(4, 4\)")
    refused("W", check_spd, np.ones((2, 3)), None, "W", match=r"shape \(n, n\)")
    refused("W", check_spd, np.ones((2, 2, 2)), 2, "W", match="shape")
    refused("W", check_spd, np.diag([1.0, np.nan]), 2, "W", match="NaN or inf")


# --- check_scalar, check_positive -------------------------------------------------------------


def test_check_scalar_bounds():
    assert check_scalar(0.5, "gain", low=0.0, high=1.0) == 0.5
    assert check_scalar(0, "gain", low=0.0, high=1.0) == 0.0  # closed at low
    assert check_scalar(1, "gain", low=0.0, high=1.0) == 1.0  # closed at high
    assert type(check_scalar(np.float32(0.25), "gain")) is float
    assert check_scalar(np.int64(3), "n") == 3.0
    assert check_scalar(np.array(2.0), "dt") == 2.0
    refused("gain", check_scalar, 0.0, "gain", low=0.0, high=1.0, low_open=True,
            match=r"in \(0, 1\]")
    refused("gain", check_scalar, 1.5, "gain", low=0.0, high=1.0, match=r"in \[0, 1\]")
    refused("gain", check_scalar, -1e-12, "gain", low=0.0, high=1.0)
    for bad in (np.nan, np.inf, -np.inf):
        refused("x", check_scalar, bad, "x")
    err = refused("dt", check_scalar, -1.0, "dt", low=0.0, unit="s")
    assert "(s)" in str(err)


@pytest.mark.parametrize("bad", [True, False, np.bool_(True), "1.0", b"1", None, [1.0],
                                 np.ones(2), 1 + 0j, object(), [0.0, []], [1.0, [2.0]]],
                         ids=["True", "False", "np_bool", "str", "bytes", "None", "list",
                              "array", "complex", "object", "ragged", "ragged2"])
def test_check_scalar_refuses_what_is_not_a_real_number(bad):
    refused("rho", check_scalar, bad, "rho", match="expected a")
    refused("rho", check_positive, bad, "rho", match="expected a")


def test_check_scalar_refuses_a_numpy_complex_scalar():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", getattr(np, "exceptions", np).ComplexWarning)
        refused("rho", check_scalar, np.complex128(1.0), "rho", match="real number")


def test_check_scalar_refuses_a_numpy_complex_scalar_silently():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        refused("rho", check_scalar, np.complex128(1.0), "rho", match="real number")


def test_check_positive():
    assert check_positive(1e-300, "dt") == 1e-300
    assert check_positive(2, "dt") == 2.0
    for bad in (0.0, -0.0, -1.0, np.nan, np.inf):
        refused("dt", check_positive, bad, "dt", "s", match=r"\(0, inf\] \(s\)")


# --- check_choice, check_frame --------------------------------------------------------------


def test_check_choice():
    assert check_choice("warn", CROSS_CHECK_POLICIES, "cross_check") == "warn"
    for bad in ("maybe", "Raise", "", None, 1, ["raise"], b"raise"):
        err = refused("cross_check", check_choice, bad, CROSS_CHECK_POLICIES, "cross_check",
                      match="expected one of")
        assert "('raise', 'warn', 'off')" in str(err)
        assert repr(bad) in str(err)
    assert check_frame("body") == "body" and check_frame("spatial") == "spatial"
    assert FRAMES == ("body", "spatial")
    refused("frame", check_frame, "world", match="expected one of")


def test_frozen():
    a = np.ones(3)
    assert frozen(a) is a and not a.flags.writeable


def test_surely_finite_proves_finiteness_and_defers_overflow() -> None:
    """True only for finite arrays, vectors and matrices; NaN and inf give False without a
    warning; entries whose sum (or sum of squares) overflows give False too, and np.isfinite
    then accepts them (the callers confirm before refusing)."""
    from qprr.validation import surely_finite

    assert surely_finite(np.arange(7.0)) and surely_finite(np.ones((6, 7)))
    assert surely_finite(np.zeros(0)) and surely_finite(np.full(7, 1e150))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for bad in (np.nan, np.inf, -np.inf):
            a = np.ones((6, 7))
            a[2, 3] = bad
            assert not surely_finite(a) and not surely_finite(a[2]) and surely_finite(a[1])
    # Overflow of the test's sum (Python floats up to 16 entries, a·a beyond) is a False that
    # np.isfinite then overrules; a finite sum is a proof.
    assert surely_finite(np.full(7, 1e200))
    assert not surely_finite(np.full(7, 1e308)) and np.isfinite(np.full(7, 1e308)).all()
    with np.errstate(over="ignore"):
        assert not surely_finite(np.full((6, 7), 1e200)) \
            and np.isfinite(np.full((6, 7), 1e200)).all()
