"""Packaging: the robots travel with the package, extras are declared and reported in one line,
the minimum versions are pinned where the CI script reads them."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import qprr
from qprr.errors import MissingDependencyError, QprrError
from qprr.extras import EXTRA_OF, check, require
from qprr.resources import models_dir

tomllib = pytest.importorskip("tomllib")  # Python ≥ 3.11
ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_models_are_mapped_into_the_package():
    setuptools = PROJECT["tool"]["setuptools"]
    assert "qprr.models" in setuptools["packages"]
    assert setuptools["package-dir"]["qprr.models"] == "models"
    assert "*.xml" in setuptools["package-data"]["qprr.models"]
    assert (ROOT / "models" / "__init__.py").exists()
    assert {p.stem for p in models_dir().glob("*.xml")} >= {"panda", "ur5e", "planar3r"}
    assert qprr.robot.MODELS_DIR == models_dir() or "QPRR_MODELS" in os.environ


def test_every_subpackage_is_listed():
    """The package list is explicit: a new qprr/<sub>/ left out would be missing from the wheel
    (an editable install would not notice)."""
    found = {"qprr." + p.parent.name for p in (ROOT / "qprr").glob("*/__init__.py")}
    assert found <= set(PROJECT["tool"]["setuptools"]["packages"]), found


def test_no_models_is_an_error_not_an_empty_list(tmp_path):
    env = dict(os.environ, QPRR_MODELS=str(tmp_path), MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    run = subprocess.run([sys.executable, "-m", "qprr.cli", "models"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "no robot models found" in lines[0] and "Traceback" not in run.stderr


def test_core_dependencies_are_the_pipeline_and_the_demo():
    core = {re.split(r"[<>=\[]", d)[0] for d in PROJECT["project"]["dependencies"]}
    assert core == {"numpy", "scipy", "mujoco", "qpsolvers", "daqp", "matplotlib"}
    extras = PROJECT["project"]["optional-dependencies"]
    assert any(d.startswith("mink") for d in extras["bench"])
    assert not any("mink" in d for d in PROJECT["project"]["dependencies"])
    # every extra named in a one-line error exists
    for extra in set(EXTRA_OF.values()):
        assert extra in extras, extra
    # dev pulls in everything the suite needs
    dev = " ".join(extras["dev"])
    for extra in ("video", "compare", "solvers", "dask", "bench", "dataframe", "docs"):
        assert extra in dev
    assert (ROOT / "LICENSE").read_text().lstrip().startswith("Apache License")


def test_every_minimum_is_a_plain_lower_bound():
    """.ci/min_versions.sh pins each `pkg>=X` to X; a spec it cannot read would go untested."""
    specs = list(PROJECT["project"]["dependencies"])
    for extra in ("video", "compare", "solvers", "dataframe"):
        specs += PROJECT["project"]["optional-dependencies"][extra]
    for spec in specs:
        assert re.fullmatch(r"[A-Za-z0-9_.\-]+(\[[^\]]*\])?>=[0-9][0-9.]*", spec), spec


def test_a_missing_extra_is_one_line_naming_it():
    with pytest.raises(MissingDependencyError) as info:
        require("imageio_no_such_module", "writing a video")
    assert isinstance(info.value, QprrError) and isinstance(info.value, ImportError)
    assert "\n" not in str(info.value) and "pip install 'qprr[all]'" in str(info.value)
    EXTRA_OF["qprr_test_missing"] = "video"
    try:
        with pytest.raises(MissingDependencyError, match=r"--video x.mp4 needs 'qprr_test_missing"
                                                         r"', which is not installed; pip install "
                                                         r"'qprr\[video\]'"):
            check(("numpy", "qprr_test_missing"), "--video x.mp4")
    finally:
        del EXTRA_OF["qprr_test_missing"]
    check(("numpy",), "anything")  # installed: no error


def test_import_qprr_leaves_the_heavy_dependencies_for_first_use():
    """``import qprr`` (issue 11) imports neither SciPy, qpsolvers, matplotlib nor a QP backend:
    each comes with the first call that needs it; and a first solve then works."""
    heavy = ["scipy", "scipy.sparse", "scipy.linalg", "qpsolvers", "matplotlib", "daqp",
             "osqp", "proxsuite", "piqp", "clarabel", "quadprog"]
    code = (f"import sys, qprr; print(' '.join(m for m in {heavy!r} if m in sys.modules)); "
            "import numpy as np; s = qprr.solve(np.eye(6, 7), np.ones(6), qprr.Damped()); "
            "print(s.solver, 'daqp' in sys.modules)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH",
                                                                                  "")]))
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    loaded, solved = run.stdout.splitlines()
    assert loaded == ""
    assert solved == "daqp True"
