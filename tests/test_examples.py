"""Every script in docs/examples runs, and writes its figure; the docs quote them verbatim.

Conventions for an example ``docs/examples/<name>.py`` (new examples are picked up without
editing this file):

* it runs from the repository root with no arguments and exits with status 0 within 240 s
  (the step benchmark, the longest, takes about 100 s on a loaded 2-core machine);
* it writes at least one figure ``<name>.<ext>`` or ``<name>_*.<ext>`` (png, svg, pdf or gif)
  into ``$QPRR_FIGURES`` (default ``docs/figures``), and every such file is non-empty. The
  tests point ``QPRR_FIGURES`` at a temporary folder, so running them leaves the tracked
  figures alone; ``.ci/figures.sh`` regenerates docs/figures;
* a docs page that shows its source does so in a fenced block titled with its path,
  ````` ```python title="docs/examples/<name>.py" `````, whose text is the file's, verbatim.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "docs" / "examples").glob("*.py"))
FIGURES = ROOT / "docs" / "figures"
FIGURE_SUFFIXES = {".png", ".svg", ".pdf", ".gif"}
TIMEOUT = 240.0

# ```python title="docs/examples/x.py" ... ``` (any fence of 3+ backticks, closed by the same)
FENCE = re.compile(r'^(?P<fence>`{3,})python[^\n]*title="(?P<title>docs/examples/[^"]+\.py)"'
                   r"[^\n]*\n(?P<body>.*?)^(?P=fence)[ \t]*$", re.MULTILINE | re.DOTALL)


def figures_of(script: Path, folder: Path = FIGURES) -> list[Path]:
    """Files in ``folder`` named after the script: <stem>.<ext> or <stem>_*.<ext>."""
    stem = script.stem
    return [p for p in folder.glob(f"{stem}*")
            if p.suffix.lower() in FIGURE_SUFFIXES
            and (p.stem == stem or p.stem.startswith(stem + "_"))]


def test_there_are_examples() -> None:
    assert EXAMPLES, "docs/examples/*.py not found"


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
def test_example_runs_and_writes_its_figure(script: Path, tmp_path: Path) -> None:
    env = {**os.environ, "MPLBACKEND": "Agg", "MUJOCO_GL": "egl", "QPRR_FIGURES": str(tmp_path)}
    tracked = {p: p.stat().st_mtime_ns for p in figures_of(script)}
    try:
        result = subprocess.run([sys.executable, str(script)], cwd=ROOT, env=env,
                                capture_output=True, text=True, timeout=TIMEOUT, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{script.name} did not finish within {TIMEOUT:.0f} s")
    assert result.returncode == 0, (
        f"{script.name} exited with {result.returncode}\n--- stdout\n{result.stdout[-3000:]}"
        f"\n--- stderr\n{result.stderr[-3000:]}")
    assert result.stdout.strip(), f"{script.name} printed nothing (it should print its numbers)"
    written = figures_of(script, tmp_path)
    assert written, (f"{script.name} wrote no figure {script.stem}.<ext> or "
                     f"{script.stem}_*.<ext> into $QPRR_FIGURES")
    for figure in written:
        assert figure.stat().st_size > 0, f"{figure.name} is empty"
    assert {p: p.stat().st_mtime_ns for p in figures_of(script)} == tracked, (
        f"{script.name} rewrote docs/figures although QPRR_FIGURES was set")


def quoted_blocks() -> list[tuple[Path, str, str]]:
    """(page, script path, quoted text) for every titled example block in docs/**/*.md."""
    out = []
    for page in sorted((ROOT / "docs").rglob("*.md")):
        for m in FENCE.finditer(page.read_text(encoding="utf-8")):
            out.append((page, m.group("title"), m.group("body")))
    return out


@pytest.mark.parametrize("page,title,body", quoted_blocks(),
                         ids=lambda v: v.name if isinstance(v, Path) else None)
def test_quoted_examples_are_verbatim(page: Path, title: str, body: str) -> None:
    source = ROOT / title
    assert source.exists(), f"{page.relative_to(ROOT)} quotes {title}, which does not exist"
    assert body == source.read_text(encoding="utf-8"), (
        f"{page.relative_to(ROOT)}: the block titled {title} differs from the file; paste the "
        "script again")
