#!/usr/bin/env bash
# Soak / crash loop (docs/reliability.md): scripts/soak.sh SECONDS [--kill-every S] [--clients N]
# Uses build/server/agad; runs niced. --kill-every 0 for a soak without kills.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
exec nice -n 19 python3 "$here/scripts/soak.py" "${AGAD:-$here/build/server/agad}" "$@"
