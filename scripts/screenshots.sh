#!/usr/bin/env bash
# Regenerates the viewer's screenshots in docs/images/ from a real agad and headless Chromium:
# the jobs list and the compare, optimize, Monte Carlo, patch and corridor plots
# (tests/viewer/test_viewer.py), and whole report pages of a patch, a corridor, a Monte Carlo
# a launch-window sweep and a tour (its --every-example mode). Needs a build (scripts/setup.sh or
# cmake) in BUILD (default ./build).
#
#   scripts/screenshots.sh [BUILD]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
cmake --build "$build" --target agad aga_web
/usr/bin/python3 "$root/tests/viewer/test_viewer.py" --agad "$build/server/agad" --web-root "$build/viewer" \
  --examples "$root/examples" --screenshots "$root/docs/images"
/usr/bin/python3 "$root/tests/viewer/test_viewer.py" --every-example --agad "$build/server/agad" \
  --web-root "$build/viewer" --examples "$root/examples" \
  --kernels "$root/tests/data/kernels/de405s_littleendian.bsp" --screenshots "$root/docs/images"
