#!/usr/bin/env bash
# Regenerate every figure in docs/figures by running every docs example (the gallery).
# The test suite runs the same scripts with QPRR_FIGURES set to a temporary folder instead.
set -euo pipefail
cd "$(dirname "$0")/.."
export MUJOCO_GL="${MUJOCO_GL:-egl}" MPLBACKEND=Agg
unset QPRR_FIGURES
for script in docs/examples/*.py; do
  echo "== $script"
  python "$script"
done
