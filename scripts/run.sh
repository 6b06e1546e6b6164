#!/usr/bin/env bash
# Installs what is missing, builds in Release only what it runs (agad, aga and the viewer: not the
# tests or benchmarks, which scripts/test.sh builds), and starts the daemon on the embedded default
# (SQLite file ./aga.db, built-in ephemeris and constants, 127.0.0.1:8470). Extra arguments go to
# agad. Anything that cannot be installed or built stops it with a message and a non-zero status.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
fail() {
  echo "run.sh: $*" >&2
  exit 1
}
trap 'fail "a step failed (line $LINENO); see the output above"' ERR

"$here/scripts/setup.sh" --no-build
launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$here" -B "$here/build" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
cmake --build "$here/build" -j "$(nproc)" --target agad aga aga_web

agad="$here/build/server/agad"
[ -x "$agad" ] || fail "$agad was not built"
[ -x "$here/build/tools/aga" ] || fail "$here/build/tools/aga was not built"
# The viewer needs plotly.js from web/node_modules (npm ci in scripts/setup.sh); without it / would
# only say that the viewer is not built, so stop here rather than serve a viewer that is not there.
[ -f "$here/build/viewer/vendor/plotly.min.js" ] ||
  fail "the viewer was not built: plotly.js is missing from web/node_modules (run 'npm ci' in web/," \
    "see the messages of scripts/setup.sh above); '$agad' serves the API without it"
trap - ERR
exec "$agad" "$@"
