"""The MJCF robots shipped with qprr, installed as the package ``qprr.models``.

This folder stays at the repository root; ``pyproject.toml`` maps it into the package
(``package-dir``), so wheels, sdists and editable installs carry it. Find the files with
:func:`qprr.available_models` / :data:`qprr.robot.MODELS_DIR`, not by a path relative to the
source tree.
"""
