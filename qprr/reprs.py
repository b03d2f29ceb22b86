"""One-line reprs: arrays summarised by shape, long lists by length, the whole under 300 chars.

``repr`` of a result object should tell you what it is, not print 800 × 7 numbers. Classes
call :func:`short_repr` from their ``__repr__``::

    def __repr__(self):
        return short_repr(self, ["t", "q", "method"])   # JointTrajectory(t=(801,), q=(801, 7), ...)
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

#: Longest repr produced by :func:`short_repr`.
MAX_REPR = 240
#: Arrays with at most this many entries (1-D) are printed by value.
SMALL_ARRAY = 4


def summarize(value: Any) -> str:
    """A short text for one field value: arrays by shape (small 1-D ones by value), long
    lists by length, floats with 6 significant digits, long strings cut."""
    if isinstance(value, np.ndarray):
        if value.ndim <= 1 and value.size <= SMALL_ARRAY and value.dtype.kind in "biuf":
            return "[" + ", ".join(f"{float(x):.4g}" for x in value.ravel()) + "]"
        shape = "×".join(str(s) for s in value.shape) or "scalar"
        return f"<{shape} {value.dtype.name}>"
    if isinstance(value, bool | np.bool_) or value is None:
        return str(value)
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, str):
        return repr(value if len(value) <= 40 else value[:37] + "...")
    if isinstance(value, list | tuple):
        if len(value) <= SMALL_ARRAY and all(isinstance(v, str | int | float) for v in value):
            return repr(list(value))
        return f"<{len(value)} items>"
    text = repr(value)
    return text if len(text) <= 60 else f"<{type(value).__name__}>"


def short_repr(obj: Any, fields: Iterable[str] | Mapping[str, Any],
               max_len: int = MAX_REPR) -> str:
    """``ClassName(field=value, ...)`` on one line, each value through :func:`summarize`.

    Args:
        obj: The object (its class name opens the repr).
        fields: Attribute names of ``obj``, or a mapping name → value (computed summaries).
        max_len: Longest result; longer ones are cut and closed with ``...)``.
    """
    items = fields.items() if isinstance(fields, Mapping) else (
        (name, getattr(obj, name, None)) for name in fields)
    text = f"{type(obj).__name__}({', '.join(f'{k}={summarize(v)}' for k, v in items)})"
    return text if len(text) <= max_len else text[: max_len - 4] + "...)"


__all__ = ["MAX_REPR", "short_repr", "summarize"]
