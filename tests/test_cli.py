"""The ``qprr`` command: demo (headless, short path), models, and error handling."""

import json
import os
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

import qprr
from qprr.cli import main
from qprr.demo import DemoOptions, demo_path, run_demo

ROOT = Path(__file__).resolve().parent.parent


def test_demo_short_writes_plot_and_prints_summary(tmp_path, capsys):
    plot = tmp_path / "demo.png"
    assert main(["demo", "--short", "--quiet", "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    for key in ("max cross-check deviation", "tracking EE error vs desired", "peak joint rate",
                "planning"):
        assert key in out
    assert plot.stat().st_size > 10_000


def test_demo_json_is_machine_readable_and_tracks_well(tmp_path, capsys):
    assert main(["demo", "--short", "--json", "--plot", str(tmp_path / "p.svg")]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["robot"] == "panda" and result["within_limits"] is True
    assert result["plan"]["max_deviation"] < 1e-8
    # A quarter-length path means 16× the accelerations, hence more PD lag (measured ~5 mm).
    assert result["tracking"]["rms_position_error_desired"] < 1e-2
    assert (tmp_path / "p.svg").stat().st_size > 0


@pytest.mark.parametrize("robot", ["ur5e", "planar3r"])
def test_demo_on_other_robots(robot):
    result = run_demo(DemoOptions(robot=robot, duration_scale=0.25, plot=None))
    assert result["within_limits"]
    assert result["plan"]["max_position_error"] < 1e-3
    assert result["tracking"]["rms_position_error_desired"] < 3e-2


@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_full_demo_path_tracks_within_a_millimetre(robot):
    """The shipped models and default gains track the default path under 1 mm rms."""
    result = run_demo(DemoOptions(robot=robot, plot=None))
    assert result["tracking"]["rms_position_error_desired"] < 1e-3
    assert result["plan"]["max_deviation"] < 1e-8


def test_demo_video(tmp_path):
    video = tmp_path / "demo.gif"
    result = run_demo(DemoOptions(duration_scale=0.1, plot=None, video=str(video)))
    assert result["files"]["video"] == str(video)
    frames = iio.imread(video, index=None)
    assert frames.shape[0] > 5 and frames.shape[-1] == 3


def test_demo_path_is_continuous_and_starts_at_home():
    robot = qprr.Robot.load("panda")
    path = demo_path(robot)
    np.testing.assert_allclose(path.pose(0.0), robot.fk(robot.home), atol=1e-12)
    ts = np.linspace(0.0, path.duration, 400)
    steps = np.diff(np.array([path.pose(t)[:3, 3] for t in ts]), axis=0)
    assert np.linalg.norm(steps, axis=1).max() < 5e-3


def test_models_lists_the_shipped_robots(capsys):
    assert main(["models", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["name"] for r in rows} >= {"panda", "ur5e", "planar3r"}
    assert {r["name"]: r["joints"] for r in rows}["panda"] == 7


def test_unknown_robot_is_a_clear_error(capsys):
    assert main(["demo", "--robot", "no_such_robot", "--quiet", "--plot", ""]) == 2
    err = capsys.readouterr().err
    assert "unknown model" in err and "panda" in err


def test_console_script_runs():
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-m", "qprr.cli", "models"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=60, check=True).stdout
    assert "panda" in out


def test_readme_example_is_the_tested_quickstart():
    """The README's Python example is docs/examples/quickstart.py (which test_examples runs)."""
    import re

    readme = (ROOT / "README.md").read_text()
    block = re.findall(r"```python\n(.*?)```", readme, re.S)[0]
    script = (ROOT / "docs" / "examples" / "quickstart.py").read_text()
    for line in block.strip().splitlines():
        assert line in script, f"README line not in quickstart.py: {line!r}"
    assert "qprr demo" in readme and 'pip install -e ".[dev]"' in readme


# -- errors before any work: one line on stderr, exit code 2, no traceback, nothing written -----


def _qprr(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-m", "qprr.cli", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize(("argv", "expected"), [
    (["demo", "--plot", "/proc/qprr_x.png"], "--plot: cannot write in folder '/proc'"),
    (["demo", "--plot", "", "--video", "/proc/x.mp4"], "--video: cannot write in folder"),
    (["demo", "--plot", "missing/x.png"], "folder 'missing' does not exist"),
    (["demo", "--plot", "x.jpg"], "unsupported file type '.jpg'"),
    (["demo", "--plot", "", "--video", "x.avi"], "unsupported file type '.avi'"),
    (["demo", "--plot", ".", "--short"], "is a folder, expected a file name"),
    (["demo", "--variant", "damped", "--weights", "1", "2"], "--weights does nothing"),
    (["demo", "--variant", "moore_penrose", "--rho", "0.1"], "--rho does nothing"),
    (["demo", "--variant", "weighted", "--rho", "0.1"], "--rho does nothing"),
    (["demo", "--variant", "damped", "--threshold", "0.1"], "--threshold does nothing"),
    (["demo", "--solver", "foo", "--plot", ""], "unknown QP backend 'foo'"),
    (["demo", "--dt", "0", "--plot", ""], "--dt must be a positive"),
    (["compare", "--out", "/proc/cmp", "--quick"], "--out: cannot write in folder '/proc'"),
    (["compare", "--out", "no/such/folder", "--quick"], "does not exist"),
])
def test_cli_errors_are_one_line_before_any_work(tmp_path, argv, expected):
    run = _qprr(*argv, cwd=tmp_path)
    assert run.returncode == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("qprr: error: "), run.stderr
    assert expected in lines[0]
    assert "Traceback" not in run.stderr and run.stdout == ""
    assert list(tmp_path.iterdir()) == []  # no file, no folder, no leftover probe


def test_version_and_defaults_in_help(tmp_path):
    version = _qprr("--version", cwd=tmp_path)
    assert version.returncode == 0 and version.stdout.strip() == f"qprr {qprr.__version__}"
    text = _qprr("demo", "--help", cwd=tmp_path).stdout
    for default in ("(default: panda)", "(default: 0.02)", "(default: rk4)", "(default: 0.01)",
                    "(default: qprr_demo.png)", "(default: raise)", "--cross-check"):
        assert default in " ".join(text.split()), default
    top = _qprr("--help", cwd=tmp_path).stdout
    assert "``" not in top and "``" not in text


def test_coarse_dt_warns_on_stderr(capsys):
    assert main(["demo", "--quiet", "--plot", "", "--dt", "4", "--short"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("qprr: warning: the planned end-effector error")
    assert "--dt" in err[0]


def test_fine_dt_does_not_warn(capsys):
    assert main(["demo", "--quiet", "--plot", "", "--short"]) == 0
    assert capsys.readouterr().err == ""


def test_cross_check_advice_fits_the_situation(capsys):
    """ρ = 0 on daqp: the advice is damping or --cross-check, not "use daqp"."""
    assert main(["demo", "--quiet", "--plot", "", "--short", "--rho", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "--rho > 0" in err and "--cross-check warn" in err and "use --solver daqp" not in err
    assert main(["demo", "--quiet", "--plot", "", "--short", "--rho", "0",
                 "--cross-check", "off"]) == 0


def test_missing_solver_extra_names_the_extra():
    from qprr.cli import UsageError, _check_solver

    _check_solver("daqp")
    with pytest.raises(UsageError, match="unknown QP backend"):
        _check_solver("no_such_solver")
    with pytest.raises(UsageError, match=r"pip install 'qpsolvers\[cvxopt\]'"):
        _check_solver("cvxopt")  # known to qpsolvers, not installed here, not a qprr extra


def test_demo_adaptive_damped(tmp_path):
    """--variant adaptive_damped plans with ρ_max = --rho and σ_min threshold --threshold."""
    run = _qprr("demo", "--variant", "adaptive_damped", "--rho", "0.05", "--threshold", "0.1",
                "--short", "--plot", "", "--json", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "AdaptiveDamped(rho_max=0.05, threshold=0.1" in run.stdout
