"""qprr.compare.cli: ``qprr compare`` refuses a bad request up front, in one line, exit 2.

Each case runs ``python -m qprr.cli compare --quick`` without ``--quiet`` in a subprocess: had
the sweep started, its progress bar would be on stderr and its table on stdout.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from compare_helpers import run_qprr

import qprr
from qprr import compare
from qprr.cli import build_parser


def _refused(result, argument: str) -> str:
    assert result.returncode == 2, result.stderr
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert lines[0].startswith(f"qprr: error: {argument}: ")
    return lines[0]


def test_an_unknown_solver_is_refused_before_any_work(tmp_path: Path) -> None:
    out = tmp_path / "out"
    line = _refused(run_qprr("compare", "--quick", "--solvers", "daqp", "foo", "--out",
                             str(out), cwd=tmp_path), "solvers")
    assert "'foo' not installed" in line
    for name in qprr.installed_backends():
        assert name in line
    assert not out.exists()


@pytest.mark.parametrize("where", ["file/out", "missing/out", "file"])
def test_an_unusable_out_is_refused_before_any_work(tmp_path: Path, where: str) -> None:
    (tmp_path / "file").write_text("not a directory", encoding="utf-8")
    line = _refused(run_qprr("compare", "--quick", "--out", str(tmp_path / where),
                             cwd=tmp_path), "--out")
    assert str(tmp_path) in line and "--out" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_config_from_args_keeps_the_flags() -> None:
    args = build_parser().parse_args(
        ["compare", "--quick", "--solvers", "daqp", "osqp", "--levels", "default",
         "--set", "osqp:max_iter=1", "--set", "osqp:polishing=false", "--no-trajectory",
         "--jobs", "2", "--quiet"])
    config = compare.config_from_args(args)
    assert config == compare.CompareConfig.quick(
        solvers=("daqp", "osqp"), levels=("default",), jobs=2, trajectory=False,
        progress=False, overrides={"osqp": {"max_iter": 1, "polishing": False}})
    with pytest.raises(qprr.InputError, match="SOLVER:KEY=VALUE"):
        compare.config_from_args(build_parser().parse_args(["compare", "--set", "osqp"]))
