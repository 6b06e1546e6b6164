#!/usr/bin/env bash
# Installs what is missing, builds in Release, and runs every test (C++ and Python) through CTest.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh"
cd "$here/build"
ctest --output-on-failure -j "$(nproc)" --timeout 600 -LE golden_slow
# The golden documents of the examples that take minutes (the optimisations; tests/golden/README.md).
ctest --output-on-failure -j "$(nproc)" --timeout 1800 -L golden_slow
