#!/usr/bin/env bash
# Installs what is missing, builds in Release, and runs every test (C++ and Python) through CTest;
# then the sanitizer builds (scripts/sanitize.sh; docs/reliability.md, "Sanitizers"): ASan + UBSan
# of the core, ephemeris and api unit tests, ThreadSanitizer of the store and server tests. Each is
# a build of its own (build-asan, build-tsan), one after the other; a sanitizer report fails the
# run. AGA_SANITIZE_TESTS=0 skips them (a quick local run).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh"
cd "$here/build"
ctest --output-on-failure -j "$(nproc)" --timeout 600 -LE golden_slow
# The golden documents of the examples that take minutes (the full-size optimisations,
# tests/golden/README.md): about 15 minutes more on two idle cores, which would take the run past
# its 30-minute budget, so they run when asked: AGA_SLOW_TESTS=1 scripts/test.sh.
if [ "${AGA_SLOW_TESTS:-0}" = "1" ]; then
  ctest --output-on-failure -j "$(nproc)" --timeout 1800 -L golden_slow
else
  echo "test.sh: the golden_slow examples were not run (AGA_SLOW_TESTS=1 runs them)"
fi
if [ "${AGA_SANITIZE_TESTS:-1}" = "1" ]; then
  "$here/scripts/sanitize.sh" asan
  "$here/scripts/sanitize.sh" tsan
else
  echo "test.sh: the sanitizer builds were not run (AGA_SANITIZE_TESTS=0)"
fi
