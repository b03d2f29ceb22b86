"""Optional dependencies of ``qprr compare``, imported when first needed.

joblib (``jobs``), tqdm (the progress bar) and matplotlib (the plot) come with
``pip install 'qprr[compare]'``; dask.distributed (``scheduler``) with
``pip install "qprr[dask]"``. A missing one is an :class:`~qprr.InputError` naming the option
that needs it and what to install, raised before any work.
"""

from __future__ import annotations

import importlib
from types import ModuleType

from qprr.errors import InputError


def optional_import(module: str, argument: str, purpose: str, extra: str = "compare",
                    alternative: str = "") -> ModuleType:
    """Import ``module``, or raise InputError(argument, ...) saying what to pip install.

    Args:
        module: The module to import (``"joblib"``, ``"matplotlib.figure"``, ...).
        argument: The option that needs it; the error's ``argument``.
        purpose: What it is needed for, for the message.
        extra: The qprr extra that installs it.
        alternative: How to do without it, appended to the message (e.g. ``"or pass
            --quiet"``).

    Raises:
        InputError: The module cannot be imported.
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        tail = f" {alternative}" if alternative else ""
        raise InputError(argument, f"{purpose} needs {module.split('.')[0]}, which is not "
                                   f"installed ({err}); pip install \"qprr[{extra}]\"{tail}."
                         ) from err
