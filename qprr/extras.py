"""Optional dependencies: which qprr extra installs what, and a one-line error when missing.

The core install (numpy, scipy, mujoco, qpsolvers, daqp, matplotlib) plans, tracks and plots.
Everything else is an extra (see ``pyproject.toml`` and docs/installation.md):

========== =================================================== =========================
extra      packages                                            for
========== =================================================== =========================
video      imageio, imageio-ffmpeg                             MP4/GIF rendering
compare    joblib, tqdm                                        ``qprr compare``, progress bars
solvers    osqp, proxsuite, piqp, clarabel, quadprog           more QP backends
dask       dask[distributed]                                   ``compare --dask``
dataframe  pandas                                              ``to_dataframe()``
bench      mink, pytest-benchmark                              the benchmarks
docs       mkdocs-material, mkdocstrings                       the docs site
========== =================================================== =========================
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

from qprr.errors import MissingDependencyError

#: Import name → the extra that installs it.
EXTRA_OF = {
    "imageio": "video",
    "imageio_ffmpeg": "video",
    "joblib": "compare",
    "tqdm": "compare",
    "dask": "dask",
    "distributed": "dask",
    "pandas": "dataframe",
    "osqp": "solvers",
    "proxsuite": "solvers",
    "piqp": "solvers",
    "clarabel": "solvers",
    "quadprog": "solvers",
    "mink": "bench",
}


def installed(module: str) -> bool:
    """True when ``module`` can be imported (without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require(module: str, feature: str) -> ModuleType:
    """Import an optional module, or raise a one-line :class:`MissingDependencyError`.

    Args:
        module: Import name, a key of :data:`EXTRA_OF`.
        feature: What needs it, for the message (e.g. ``"writing a video"``).

    Raises:
        MissingDependencyError: The module is not installed; the message names the extra.
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise MissingDependencyError(module, EXTRA_OF.get(module, "all"), feature) from err


def check(modules: tuple[str, ...], feature: str) -> None:
    """Raise :class:`MissingDependencyError` for the first of ``modules`` not installed."""
    for module in modules:
        if not installed(module):
            raise MissingDependencyError(module, EXTRA_OF.get(module, "all"), feature)


__all__ = ["EXTRA_OF", "check", "installed", "require"]
