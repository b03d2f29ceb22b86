"""Small helpers shared by the test modules (pytest puts tests/ on sys.path)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import qprr
from qprr import lie
from qprr.backends import EXACT_BACKENDS

_ROBOTS: dict[str, qprr.Robot] = {}


def robot(name: str) -> qprr.Robot:
    """The shipped model ``name``, loaded once per test session."""
    if name not in _ROBOTS:
        _ROBOTS[name] = qprr.Robot.load(name)
    return _ROBOTS[name]


def tol_for(backend: str) -> float:
    """The cross-check tolerance of a backend: 1e-8 exact (daqp, quadprog), 1e-6 iterative."""
    return 1e-8 if backend in EXACT_BACKENDS else 1e-6


def rot(axis: tuple[float, float, float], angle: float) -> np.ndarray:
    """Rotation by ``angle`` about ``axis`` (normalized)."""
    a = np.asarray(axis, dtype=np.float64)
    return lie.rotation_exp(angle * a / np.linalg.norm(a))


def pose(R: np.ndarray, p: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """The 4×4 pose [[R, p], [0, 1]]."""
    g = np.eye(4)
    g[:3, :3] = R
    g[:3, 3] = p
    return g


def hsettings(n: int) -> settings:
    """Deterministic hypothesis settings with n examples (stable in CI)."""
    return settings(
        max_examples=n,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow],
    )


def examples(backend: str, exact: int = 30, iterative: int = 8) -> int:
    """Hypothesis example count: small for the iterative backends (they are slow)."""
    return exact if backend in EXACT_BACKENDS else iterative


def raises_input(argument: str, fn, *args, **kwargs) -> qprr.InputError:
    """The InputError of fn(*args, **kwargs): a ValueError and a QprrError naming argument."""
    with pytest.raises(qprr.InputError) as info:
        fn(*args, **kwargs)
    err = info.value
    assert isinstance(err, ValueError)
    assert isinstance(err, qprr.QprrError)
    assert err.argument == argument
    assert argument in str(err)
    return err
