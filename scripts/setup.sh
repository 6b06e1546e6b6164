#!/usr/bin/env bash
# Installs the Debian packages the project needs (only those missing) and builds it in Release.
# Usage: scripts/setup.sh [--no-build]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libcpp-httplib-dev nlohmann-json3-dev libsqlite3-dev
  libgtest-dev libgmock-dev libbenchmark-dev libpagmo-dev liberfa-dev
  libboost-dev zlib1g-dev libpq-dev postgresql-15 iproute2 slurm-wlm munge
  python3 python3-jplephem python3-numpy python3-scipy python3-jsonschema python3-venv python3-setuptools
  curl clang-format clang git universal-ctags
  chromium chromium-driver python3-selenium
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

# Node.js and npm for the viewer (web/): Debian's, unless the machine already has a node whose
# package provides npm itself (installing Debian's npm next to it would conflict).
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)

if ((${#missing[@]})); then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  echo "setup: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The viewer's charting library (web/package.json, pinned by its lock file); agad still runs
# without it and its / page then says the viewer is not built.
if command -v npm >/dev/null 2>&1; then
  if [ ! -f "$here/web/node_modules/.package-lock.json" ] ||
     ! cmp -s "$here/web/package-lock.json" "$here/web/node_modules/.package-lock.json.ci" 2>/dev/null; then
    (cd "$here/web" && npm ci --no-audit --no-fund --loglevel=error) &&
      cp "$here/web/package-lock.json" "$here/web/node_modules/.package-lock.json.ci" ||
      echo "setup: npm ci in web/ failed; the viewer will not be built" >&2
  fi
fi

if [ "${1:-}" != "--no-build" ]; then
  cmake -S "$here" -B "$here/build" -DCMAKE_BUILD_TYPE=Release
  cmake --build "$here/build" -j "$(nproc)"
fi
