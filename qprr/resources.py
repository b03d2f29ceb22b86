"""Where the files shipped with qprr are: the MJCF robots of ``qprr.models``.

The robots live in the repository's top-level ``models/`` folder; ``pyproject.toml`` installs
that folder as the package ``qprr.models``, so a wheel, an sdist and an editable install all
carry it and :func:`importlib.resources.files` finds it. Running from a source checkout that is
not installed (``PYTHONPATH=.``), ``qprr.models`` is not importable and the folder next to the
``qprr/`` package is used instead.
"""

from __future__ import annotations

import importlib.resources
import os
from pathlib import Path


def models_dir() -> Path:
    """The folder holding the shipped ``*.xml`` robots (see the module docstring)."""
    try:
        root = importlib.resources.files("qprr.models")
    except ModuleNotFoundError:
        root = None
    if root is not None:
        folder = Path(str(root))
        if folder.is_dir() and any(folder.glob("*.xml")):
            return folder
    return Path(__file__).resolve().parent.parent / "models"


#: Folder of the shipped MJCF models: ``$QPRR_MODELS``, else the installed package
#: ``qprr.models`` (the repository's top-level ``models/``, mapped into wheels, sdists and
#: editable installs by ``pyproject.toml``), else ``models/`` next to a source checkout.
MODELS_DIR = Path(os.environ.get("QPRR_MODELS", "") or models_dir())


def available_models() -> list[str]:
    """Names of the models shipped in :data:`MODELS_DIR` (file stems of ``*.xml``)."""
    return sorted(p.stem for p in MODELS_DIR.glob("*.xml"))


__all__ = ["MODELS_DIR", "available_models", "models_dir"]
