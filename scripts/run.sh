#!/usr/bin/env bash
# Installs what is missing, builds in Release, and starts the daemon on the embedded default
# (SQLite file ./aga.db, built-in ephemeris and constants). Extra arguments go to agad.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$here/scripts/setup.sh"
if [ -x "$here/build/server/agad" ]; then
  exec "$here/build/server/agad" "$@"
fi
# Until the daemon lands, run one example job in-process.
exec "$here/build/tools/aga" run "$here/examples/mars_9kms.json"
