#!/usr/bin/env bash
# Runs one libFuzzer target for SECONDS (docs/reliability.md): scripts/fuzz.sh TARGET SECONDS
# TARGET: job_json spk text_kernel csv mesh http. Builds build-fuzz/ with clang, ASan and UBSan
# (-DAGA_FUZZ=ON) when needed; the working corpus is build-fuzz/corpus/TARGET, seeded from
# fuzz/regressions/TARGET (and examples/ or tests/data/kernels); crashing inputs land in
# build-fuzz/findings/TARGET: copy each to fuzz/regressions/TARGET/ once fixed. Runs niced.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
target="${1:?usage: scripts/fuzz.sh TARGET SECONDS}"
seconds="${2:?usage: scripts/fuzz.sh TARGET SECONDS}"
build="$here/build-fuzz"
if [ ! -f "$build/CMakeCache.txt" ]; then
  CXX=clang++ cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAGA_FUZZ=ON \
    -DAGA_BUILD_TESTS=OFF -DAGA_BUILD_BENCH=OFF -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >/dev/null
fi
# Always (incremental): a binary older than the sources would fuzz the old code.
nice -n 19 cmake --build "$build" -j2 --target "fuzz_$target"
corpus="$build/corpus/$target"
findings="$build/findings/$target"
mkdir -p "$corpus" "$findings"
cp -n "$here/fuzz/regressions/$target/"* "$corpus/" 2>/dev/null || true
case "$target" in
  job_json) cp -n "$here/examples/"*.json "$corpus/" ;;
  spk) for f in "$here/tests/data/kernels/"*.bsp; do [ "$(stat -c %s "$f")" -lt 600000 ] && cp -n "$f" "$corpus/"; done ;;
  text_kernel) cp -n "$here/tests/data/kernels/"*.t[lp][sc] "$corpus/" ;;
  http) # every example as the body of a POST /v1/jobs
    for f in "$here/examples/"*.json; do
      seed="$corpus/post_$(basename "$f" .json).req"
      [ -e "$seed" ] || { printf 'POST /v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n\r\n'; cat "$f"; } >"$seed"
    done ;;
esac
max_len=65536
[ "$target" = spk ] && max_len=600000
extra=()
[ -f "$here/fuzz/$target.dict" ] && extra+=(-dict="$here/fuzz/$target.dict")
cd "$findings"
if [ "$target" = http ]; then
  # The daemon inside the fuzzer logs every request to stderr as one JSON line (keys sorted, so
  # it starts with {"bytes", {"db", ...): drop those, keep libFuzzer's and the sanitizers' lines.
  # libFuzzer's -timeout is wall time, which the machine's load stretches (niced at load 28, the
  # first GET /v1/schemas, about 4 s of CPU in this build, got 1.3 s in 41 s): the target's own
  # bound, 20 s of unstarved time (fuzz_http.cpp), flags hangs; this one is a backstop.
  nice -n 19 "$build/fuzz/fuzz_$target" -max_total_time="$seconds" -max_len="$max_len" -timeout=900 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$findings/" "${extra[@]}" "$corpus" \
    2> >(grep --line-buffered -v '^{"' >&2)
  exit $?
fi
exec nice -n 19 "$build/fuzz/fuzz_$target" -max_total_time="$seconds" -max_len="$max_len" -timeout=20 \
  -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$findings/" "${extra[@]}" "$corpus"
