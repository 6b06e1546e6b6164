#!/usr/bin/env bash
# Sanitizer runs of the unit tests (docs/reliability.md, "Sanitizers"), part of scripts/test.sh.
#   scripts/sanitize.sh asan   # -DAGA_SANITIZE=address,undefined in build-asan: core and ephemeris
#                              # unit tests (+ the api tests with AGA_SANITIZE_FULL=1)
#   scripts/sanitize.sh tsan   # -DAGA_SANITIZE=thread in build-tsan: the SQLite store's conformance
#                              # suite (+ agad end to end with AGA_SANITIZE_FULL=1: HTTP, worker
#                              # pool, service, signals, slow clients)
# The default subset is what fits the CI's 30-minute budget beside the Release build and suite
# (docs/reliability.md gives the estimate); AGA_SANITIZE_FULL=1 runs the rest too.
# Each builds only what it runs (niced; ccache when installed) and fails on any sanitizer report:
# the reports abort the process (halt_on_error), which fails its test. Prints its build and test
# seconds.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
kind="${1:-asan}"
case "$kind" in
  asan) flags="address,undefined"; targets=(aga_core_tests aga_ephemeris_tests) ;;
  tsan) flags="thread"; targets=(aga_store_conformance_tests) ;;
  *) echo "usage: scripts/sanitize.sh asan|tsan" >&2; exit 2 ;;
esac
full="${AGA_SANITIZE_FULL:-0}"
if [ "$full" = 1 ]; then
  if [ "$kind" = asan ]; then targets+=(aga_api_tests); else targets+=(aga_server_tests agad); fi
fi
build="$here/build-$kind"
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
t0=$SECONDS
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAGA_SANITIZE="$flags" \
  -DAGA_BUILD_BENCH=OFF "${launcher[@]}" >/dev/null
nice -n 19 cmake --build "$build" -j "$(nproc)" --target "${targets[@]}"
t_build=$((SECONDS - t0))
# detect_leaks: LeakSanitizer too. The TSan runs include agad child processes (the server tests
# start the daemon of this build), which inherit the options and abort on a report as well.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1"
status=0
run() {  # run BINARY [gtest flags...]
  local bin
  bin="$(find "$build/tests" -name "$1" -type f -perm -u+x | head -1)"
  shift
  (cd "$(dirname "$bin")" && nice -n 19 "$bin" --gtest_brief=1 "$@") || status=1
}
t1=$SECONDS
if [ "$kind" = asan ]; then
  for t in "${targets[@]}"; do run "$t"; done
else
  # The PostgreSQL half of the conformance suite needs the cluster fixture of ctest; the SQLite
  # half has the same concurrency tests (claims, leases, task finishes from several threads).
  run aga_store_conformance_tests --gtest_filter='*sqlite*'
  # Every server test that starts agad: routes, worker pool, cancellation, signals, slow clients.
  if [ "$full" = 1 ]; then
    run aga_server_tests --gtest_filter='ServerHttp*:Security*:SweepDaemon*:ViewerRoutes*:StoreOpen*'
  fi
fi
echo "sanitize.sh $kind: build ${t_build} s, tests $((SECONDS - t1)) s, status $status"
exit $status
