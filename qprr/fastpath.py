"""The native backends under their former module name (kept for older code): see
:mod:`qprr.backends`, where each now lives in its own module."""

from qprr.backends import (
    FAST_BACKENDS,
    ClarabelBackend,
    DaqpBackend,
    FastBackend,
    OsqpBackend,
    PiqpBackend,
    ProxqpBackend,
    fast_backend,
)

__all__ = [
    "FAST_BACKENDS",
    "ClarabelBackend",
    "DaqpBackend",
    "FastBackend",
    "OsqpBackend",
    "PiqpBackend",
    "ProxqpBackend",
    "fast_backend",
]
