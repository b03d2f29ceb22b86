#!/usr/bin/env bash
# Wheel check: build the sdist and the wheel, install the wheel (no extras) into a fresh
# virtualenv, and run the CLI from a folder outside the checkout — the first thing a user does.
# Usage: .ci/wheel_check.sh [workdir]   (default: a new temporary folder, removed at the end)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-$(mktemp -d)}"
[ $# -ge 1 ] || trap 'rm -rf "$work"' EXIT
mkdir -p "$work"
python="${PYTHON:-python3}"

echo "== build sdist + wheel into $work/dist"
"$python" -m build --sdist --wheel --outdir "$work/dist" "$repo" >"$work/build.log" 2>&1 \
  || { tail -30 "$work/build.log"; exit 1; }
wheel="$(ls "$work"/dist/qprr-*.whl)"
sdist="$(ls "$work"/dist/qprr-*.tar.gz)"
in_wheel="$("$python" -m zipfile -l "$wheel")"
in_sdist="$(tar tzf "$sdist")"
for f in qprr/models/panda.xml qprr/models/ur5e.xml qprr/models/planar3r.xml LICENSE; do
  grep -q "$f" <<<"$in_wheel" || { echo "wheel lacks $f"; exit 1; }
done
for f in models/panda.xml LICENSE; do
  grep -q "/$f\$" <<<"$in_sdist" || { echo "sdist lacks $f"; exit 1; }
done
echo "wheel: $(du -k "$wheel" | cut -f1) kB, sdist: $(du -k "$sdist" | cut -f1) kB"

echo "== fresh virtualenv, wheel without extras"
"$python" -m venv "$work/venv"
"$work/venv/bin/python" -m pip install --quiet "$wheel"
site="$("$work/venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
echo "installed size (site-packages): $(du -sm "$site" | cut -f1) MB"

echo "== the CLI from another folder"
mkdir -p "$work/elsewhere"
cd "$work/elsewhere"
export MUJOCO_GL="${MUJOCO_GL:-egl}" MPLBACKEND=Agg
unset PYTHONPATH
qprr="$work/venv/bin/qprr"
"$qprr" --version
models="$("$qprr" models)"
echo "$models"
for name in panda ur5e planar3r; do
  grep -q "^$name " <<<"$models" || { echo "qprr models does not list $name"; exit 1; }
done
"$qprr" demo --quiet --plot "$work/elsewhere/demo.png"
[ -s "$work/elsewhere/demo.png" ] || { echo "qprr demo wrote no figure"; exit 1; }
# A missing extra is one line on stderr and exit code 2, not a traceback.
set +e
"$qprr" demo --quiet --short --plot '' --video "$work/elsewhere/demo.mp4" 2>"$work/err.txt"
rc=$?
set -e
cat "$work/err.txt"
[ "$rc" -eq 2 ] && [ "$(wc -l <"$work/err.txt")" -eq 1 ] && grep -q "qprr\[video\]" "$work/err.txt" \
  || { echo "--video without the video extra: expected one line naming qprr[video], exit 2"; exit 1; }
echo "wheel check passed"
