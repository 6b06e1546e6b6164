#!/usr/bin/env bash
# Sanitizer runs of the unit tests (issue 13; docs/reliability.md).
#   scripts/sanitize.sh asan   # -DAGA_SANITIZE=address,undefined in build-asan: core, ephemeris, api tests
#   scripts/sanitize.sh tsan   # -DAGA_SANITIZE=thread in build-tsan: store, worker pool and service tests
# Each builds only the test binaries it runs (niced, ccache) and fails on any sanitizer report.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
kind="${1:-asan}"
case "$kind" in
  asan) flags="address,undefined"; targets=(aga_core_tests aga_ephemeris_tests aga_api_tests); filter="" ;;
  tsan) flags="thread"; targets=(aga_server_tests agad); filter="ServerStore*:Store*:ServerHttp*:Security*" ;;
  *) echo "usage: scripts/sanitize.sh asan|tsan" >&2; exit 2 ;;
esac
build="$here/build-$kind"
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAGA_SANITIZE="$flags" \
  -DAGA_BUILD_BENCH=OFF -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >/dev/null
nice -n 19 cmake --build "$build" -j2 --target "${targets[@]}"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1"
status=0
if [ "$kind" = asan ]; then
  for t in aga_core_tests aga_ephemeris_tests aga_api_tests; do
    bin="$(find "$build/tests" -name "$t" -type f -perm -u+x | head -1)"
    (cd "$(dirname "$bin")" && nice -n 19 "$bin" --gtest_brief=1) || status=1
  done
else
  bin="$(find "$build/tests" -name aga_server_tests -type f -perm -u+x | head -1)"
  (cd "$(dirname "$bin")" && nice -n 19 "$bin" --gtest_brief=1 --gtest_filter="$filter") || status=1
fi
exit $status
