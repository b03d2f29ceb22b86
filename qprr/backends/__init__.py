"""QP backends: one interface, one factory, one settings table, one way to keep native state.

:func:`backend` turns a solver name into a :class:`Backend`: the native backend that keeps its
model between calls (:class:`FastBackend`: daqp, proxqp, osqp, piqp, clarabel) when there is
one and its package is installed, else the qpsolvers path (:class:`QpsolversBackend`). Every
backend takes its settings from :data:`ACCURATE_SETTINGS`, raises
:class:`~qprr.errors.SolverError` rather than return an answer it did not find, and (native
ones) retries a failed call on a fresh model. What happens above a backend's failure (the
exact fallback of the step kernel) is :mod:`qprr.kernel`'s.
"""

from __future__ import annotations

import importlib.util
from typing import Any

from qprr.backends.base import Backend, BackendResult, checked_result
from qprr.backends.clarabel import ClarabelBackend
from qprr.backends.daqp import DaqpBackend
from qprr.backends.native import FastBackend
from qprr.backends.osqp import OsqpBackend
from qprr.backends.piqp import PiqpBackend
from qprr.backends.proxqp import ProxqpBackend
from qprr.backends.qpsolvers_path import QpsolversBackend, qpsolvers_module
from qprr.backends.settings import (
    ACCURATE_SETTINGS,
    EXACT_BACKENDS,
    FALLBACKS,
    NEEDS_A_BOX,
    NEEDS_A_CONSTRAINT,
    PREFERENCE,
    QPSOLVERS_NAMES,
    osqp_tolerances,
)
from qprr.errors import SolverError

#: Backends with a native path (the others go through qpsolvers).
FAST_BACKENDS: tuple[str, ...] = ("daqp", "proxqp", "osqp", "piqp", "clarabel")

_QPSOLVERS_CACHE: dict[str, Backend] = {}


def installed_backends() -> list[str]:
    """Names of the qpsolvers backends installed here (``qpsolvers.available_solvers``)."""
    return list(qpsolvers_module().available_solvers)


def default_backend() -> str:
    """The fastest exact dense backend installed (daqp), else the first installed one.

    A preferred backend with a native path is found without importing qpsolvers (which
    imports every installed solver and scipy.sparse: about a second)."""
    for name in PREFERENCE:
        native = FastBackend._registry.get(name)
        if native is None:
            break  # the next preference is known only through qpsolvers
        if importlib.util.find_spec(native.module) is not None:
            return name
    installed = installed_backends()
    for name in PREFERENCE:
        if name in installed:
            return name
    if not installed:
        raise SolverError("<none>", "no QP backend is installed; pip install daqp")
    return installed[0]


def backend(name: str | None = None, settings: dict[str, Any] | None = None, *,
            native: bool = True) -> Backend:
    """The backend for a solver name: the factory every entry point uses.

    Args:
        name: A solver name (``qpsolvers.available_solvers``); None for :func:`default_backend`.
        settings: Solver settings (the solver's own names); default :data:`ACCURATE_SETTINGS`.
        native: Prefer the native path that keeps the model between calls (a new instance
            each call: one per trajectory); False for the qpsolvers path.

    Raises:
        SolverError: The backend is not installed (the message lists those that are).
    """
    if name is None:
        name = default_backend()
    if not isinstance(name, str):
        raise SolverError(repr(name), "a solver is a name such as 'daqp' or a qprr Backend")
    if native and name in FastBackend._registry:
        try:
            return FastBackend(name, settings)
        except SolverError:  # the native package is missing: qpsolvers may still have it
            pass
    return QpsolversBackend(name, settings)


def resolve(solver: str | Backend | None, *, native: bool = True) -> Backend:
    """A :class:`Backend` instance as is, else :func:`backend` for the name (or None)."""
    if isinstance(solver, Backend):
        return solver
    return backend(solver, native=native)


def get_backend(solver: str | Backend | None = None) -> Backend:
    """The qpsolvers-path backend for a name (shared: it keeps no state), a Backend as is, or
    the default for None."""
    if isinstance(solver, Backend):
        return solver
    name = default_backend() if solver is None else solver
    cached = _QPSOLVERS_CACHE.get(name) if isinstance(name, str) else None
    if cached is None:
        cached = backend(name, native=False)
        _QPSOLVERS_CACHE[cached.name] = cached
    return cached


def trajectory_backend(solver: str | Backend | None = None) -> Backend:
    """:func:`resolve` (kept for older code): a fresh native backend for a name."""
    return resolve(solver)


def fast_backend(name: str, settings: dict[str, Any] | None = None) -> Backend:
    """:func:`backend` (kept for older code)."""
    return backend(name, settings)


__all__ = [
    "ACCURATE_SETTINGS",
    "EXACT_BACKENDS",
    "FALLBACKS",
    "FAST_BACKENDS",
    "NEEDS_A_BOX",
    "NEEDS_A_CONSTRAINT",
    "PREFERENCE",
    "QPSOLVERS_NAMES",
    "Backend",
    "BackendResult",
    "ClarabelBackend",
    "DaqpBackend",
    "FastBackend",
    "OsqpBackend",
    "PiqpBackend",
    "ProxqpBackend",
    "QpsolversBackend",
    "backend",
    "checked_result",
    "default_backend",
    "fast_backend",
    "get_backend",
    "installed_backends",
    "osqp_tolerances",
    "resolve",
    "trajectory_backend",
]
