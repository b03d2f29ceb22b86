"""Check an output path before any work: the folder exists, is writable, the suffix is known.

A long run (plan, track, render) that fails at the end because its output cannot be written
wastes the run; :func:`check_output_path` fails first, with a one-line message, and writes
nothing (the writability probe is a temporary file, removed at once). A missing parent folder
is an error, not created silently.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from qprr.errors import InputError


def check_output_path(path: str | os.PathLike[str], name: str,
                      suffixes: Iterable[str] | None = None, *, folder: bool = False) -> Path:
    """Validate where an output will be written, without writing it.

    Args:
        path: The output file (or, with ``folder``, the output folder).
        name: Argument or option name for the message (e.g. ``"--plot"``).
        suffixes: Accepted lower-case suffixes (``(".png", ".svg")``); None accepts any.
        folder: ``path`` is a folder that will be created (its parent must exist) or reused.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        InputError: Unknown suffix, missing or unwritable parent folder, or a file where a
            folder is expected (and vice versa).
    """
    out = Path(path).expanduser()
    if str(path) == "":
        raise InputError(name, "empty path.")
    if not folder and out.is_dir():
        raise InputError(name, f"{str(out)!r} is a folder, expected a file name.")
    if suffixes is not None and not folder:
        allowed = tuple(suffixes)
        if out.suffix.lower() not in allowed:
            raise InputError(name, f"unsupported file type {out.suffix or '(none)'!r} for "
                                   f"{str(out)!r}; use {' or '.join(allowed)}.")
    if folder and out.exists() and not out.is_dir():
        raise InputError(name, f"{str(out)!r} is a file, expected a folder.")
    parent = out.parent if str(out.parent) else Path(".")
    target = out if folder and out.is_dir() else parent
    if target.exists() and not target.is_dir():
        raise InputError(name, f"{str(target)!r} is a file, not a folder; choose another path.")
    if not target.is_dir():
        raise InputError(name, f"folder {str(target)!r} does not exist; create it first "
                               f"(mkdir -p {target}) or choose another path.")
    if not folder and out.exists() and not os.access(out, os.W_OK):
        raise InputError(name, f"{str(out)!r} exists and is not writable.")
    try:  # the only reliable test (read-only mounts, /proc, ACLs): create and remove a file
        fd, probe = tempfile.mkstemp(prefix=".qprr-probe-", dir=target)
    except OSError as err:
        raise InputError(name, f"cannot write in folder {str(target)!r} "
                               f"({err.strerror or err}); choose another path.") from err
    os.close(fd)
    os.unlink(probe)
    return out


__all__ = ["check_output_path"]
