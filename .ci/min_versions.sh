#!/usr/bin/env bash
# Minimum versions: install every declared lower bound exactly (core and the video, compare,
# solvers and dataframe extras) into a fresh virtualenv, then run the test suite there
# (about 4 min to install and 5 min to test on 2 busy cores).
#
# What runs: every test module except test_examples.py (the docs scripts: slow, and they
# measure figures, not compatibility) and test_benchmarks.py (timing; the main job runs it).
# Left out, and why:
# - piqp: its minimum 0.7 (the first with the settings the fast path sets) crashes with numpy
#   1.x (seen with 1.24 and 1.26); the piqp tests skip here and run in the main job.
# - dask: for time (test_compare's dask tests run in the main job).
# - test_compare.py::test_jobs_2_gives_the_same_rows_as_jobs_1: at these versions one clarabel
#   residual differs in the last bits between worker processes and the parent; the rows
#   otherwise agree, and the main job checks bitwise equality.
# Usage: .ci/min_versions.sh [workdir]
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-$(mktemp -d)}"
[ $# -ge 1 ] || trap 'rm -rf "$work"' EXIT
mkdir -p "$work"
python="${PYTHON:-python3}"
extras="video,compare,solvers,dataframe"
deselect="test_jobs_2_gives_the_same_rows_as_jobs_1"

# pkg>=X in [project] dependencies and the chosen extras → pkg==X (tomllib: Python ≥ 3.11).
"$python" - "$repo/pyproject.toml" "$extras" >"$work/minimums.txt" <<'PY'
import re, sys, tomllib
project = tomllib.load(open(sys.argv[1], "rb"))["project"]
specs = list(project["dependencies"])
for extra in sys.argv[2].split(","):
    specs += [s for s in project["optional-dependencies"][extra]
              if not s.startswith(("qprr", "piqp"))]
specs += ["pytest>=7", "hypothesis>=6.80", "mpmath>=1.3"]
for spec in specs:
    m = re.fullmatch(r"([A-Za-z0-9_.\-]+)(\[[^\]]*\])?>=([0-9][^,;\s]*)", spec.strip())
    if m:
        print(f"{m.group(1)}=={m.group(3)}")
PY
echo "== minimum versions"; cat "$work/minimums.txt"

"$python" -m venv "$work/venv"
py="$work/venv/bin/python"
"$py" -m pip install --quiet --upgrade pip
# The constraint file pins every direct dependency to its declared minimum.
PIP_CONSTRAINT="$work/minimums.txt" "$py" -m pip install --quiet "$repo[$extras]" pytest hypothesis mpmath
"$py" -m pip uninstall --quiet --yes piqp
"$py" -m pip list --format=freeze | grep -i -E "^(numpy|scipy|mujoco|qpsolvers|daqp|matplotlib|osqp|proxsuite|piqp|clarabel|quadprog|imageio|imageio-ffmpeg|joblib|tqdm|pandas|pytest|hypothesis|mpmath)=="

echo "== tests at the minimum versions"
cd "$work"   # the installed wheel, not the checkout, is imported
export MUJOCO_GL="${MUJOCO_GL:-egl}" MPLBACKEND=Agg
unset PYTHONPATH
"$py" -m pytest -q -p no:cacheprovider --rootdir "$repo" -c "$repo/pyproject.toml" \
  --ignore="$repo/tests/test_examples.py" --ignore="$repo/tests/test_benchmarks.py" \
  -k "not $deselect" \
  "$repo/tests"
