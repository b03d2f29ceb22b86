"""Save and load result dataclasses (JointTrajectory, TrackingLog): npz, CSV, pandas.

* :func:`save_npz` / :func:`load_npz`: every field in one ``.npz`` (no pickle), arrays bitwise,
  ``None``, strings, string lists and scalars restored with their types.
* :func:`write_csv`: named columns, every float with 17 significant digits, the shortest
  precision that round-trips a float64 exactly.
* :func:`dataframe`: the same columns as a ``pandas.DataFrame`` (the ``dataframe`` extra).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np

from qprr.errors import InputError

T = TypeVar("T")
_META = "__qprr_meta__"


def save_npz(obj: Any, path: str | os.PathLike[str], kind: str) -> Path:
    """Write every dataclass field of ``obj`` to ``path`` (``.npz`` appended if missing)."""
    out = Path(path)
    if out.suffix != ".npz":
        out = out.with_name(out.name + ".npz")
    arrays: dict[str, np.ndarray] = {}
    types: dict[str, str] = {}
    for f in fields(obj):
        value = getattr(obj, f.name)
        if value is None:
            types[f.name] = "none"
            continue
        if isinstance(value, np.ndarray):
            types[f.name] = "array"
        elif isinstance(value, bool | np.bool_):
            types[f.name] = "bool"
        elif isinstance(value, int | np.integer):
            types[f.name] = "int"
        elif isinstance(value, float | np.floating):
            types[f.name] = "float"
        elif isinstance(value, str):
            types[f.name] = "str"
        elif isinstance(value, list) and all(isinstance(v, str) for v in value):
            types[f.name] = "strlist"
            value = np.array(value, dtype=np.str_).reshape(len(value))
        else:
            raise InputError(f.name, f"cannot save a {type(value).__name__} field.")
        arrays[f.name] = np.asarray(value)
    meta = json.dumps({"kind": kind, "version": 1, "types": types})
    payload = {**arrays, _META: np.array(meta)}
    cast(Any, np.savez)(out, **payload)
    return out


def _strlist(a: np.ndarray) -> list[str]:
    return [str(x) for x in a]


#: How each stored field type is read back from its array.
_READERS: dict[str, Callable[[np.ndarray], Any]] = {
    "array": np.asarray, "bool": bool, "int": int, "float": float, "str": str,
    "strlist": _strlist,
}


def load_npz(cls: type[T], path: str | os.PathLike[str], kind: str) -> T:
    """Read what :func:`save_npz` wrote, as an instance of ``cls``."""
    with np.load(Path(path), allow_pickle=False) as npz:
        if _META not in npz.files:
            raise InputError("path", f"{str(path)!r} is not a file saved by qprr's save().")
        meta = json.loads(str(npz[_META]))
        if meta.get("kind") != kind:
            raise InputError("path", f"{str(path)!r} holds a {meta.get('kind')}, not a {kind}; "
                                     f"load it with {meta.get('kind')}.load().")
        values: dict[str, Any] = {}
        for name, typ in meta["types"].items():
            if typ == "none":
                values[name] = None
                continue
            values[name] = _READERS[typ](npz[name])
    return cls(**values)


def columns(blocks: Mapping[str, np.ndarray], names: list[str], n: int) -> dict[str, np.ndarray]:
    """Named columns: a (N,) block keeps its name, an (N, n) block ``x`` gives ``x_<joint>``."""
    labels = names if len(names) == n else [str(i) for i in range(n)]
    out: dict[str, np.ndarray] = {}
    for key, block in blocks.items():
        a = np.asarray(block, dtype=np.float64)
        if a.ndim == 1:
            out[key] = a
        else:
            for i, label in enumerate(labels):
                out[f"{key}_{label}"] = a[:, i]
    return out


def write_csv(cols: Mapping[str, np.ndarray], path: str | os.PathLike[str]) -> Path:
    """Write columns with a header line; floats as ``%.17g`` (exact float64 round trip)."""
    out = Path(path)
    data = np.column_stack(list(cols.values()))
    np.savetxt(out, data, fmt="%.17g", delimiter=",", header=",".join(cols), comments="")
    return out


def dataframe(cols: Mapping[str, np.ndarray], what: str) -> Any:
    """The columns as a ``pandas.DataFrame`` (raises MissingDependencyError without pandas)."""
    from qprr.extras import require

    pd = require("pandas", what)
    return pd.DataFrame(dict(cols))




class MissingSummaryError(KeyError):
    """A summary field that could not be computed; the message says why and what to do."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class Summary(dict):  # type: ignore[type-arg]
    """A dict of metrics that says why a metric is absent instead of holding NaN.

    ``summary[key]`` for an absent metric raises :class:`MissingSummaryError` with the reason;
    ``summary.missing`` maps every absent key to its reason; ``summary.get(key)`` is None.
    """

    def __init__(self, values: Mapping[str, Any], missing: Mapping[str, str] | None = None):
        super().__init__(values)
        self.missing: dict[str, str] = dict(missing or {})

    def __missing__(self, key: str) -> Any:
        reason = self.missing.get(key)
        if reason is None:
            raise MissingSummaryError(f"{key!r}: no such summary field; fields: {sorted(self)}")
        raise MissingSummaryError(f"{key!r} is not available: {reason}")


__all__ = ["MissingSummaryError", "Summary", "columns", "dataframe", "load_npz", "save_npz",
           "write_csv"]
