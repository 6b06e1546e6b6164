#!/usr/bin/env bash
# Several agad hosts on one machine sharing one PostgreSQL job store (docs/scale.md).
#
#   scripts/scale-local.sh start [N [DIR]]   a local cluster in DIR (default ./scale-local) and N
#                                            hosts (default 3) on 127.0.0.1:8471..8470+N
#   scripts/scale-local.sh stop [DIR]        stops the hosts (SIGTERM: running jobs re-queue) and
#                                            the cluster
#
# Environment: AGAD (default build/server/agad), AGAD_ARGS (extra flags for every host, e.g.
# "--workers 1"), PIN=1 pins host i to core i mod nproc with taskset.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cmd="${1:-}"
agad="${AGAD:-$here/build/server/agad}"

case "$cmd" in
  start)
    n="${2:-3}"
    dir="${3:-./scale-local}"
    mkdir -p "$dir"
    dir="$(cd "$dir" && pwd)"
    [ -x "$agad" ] || { echo "scale-local: no agad at $agad (build first, or set AGAD)" >&2; exit 1; }
    uri="$("$here/scripts/pg-local.sh" start "$dir/pg" | tail -n 1)"
    cores="$(nproc)"
    for ((i = 1; i <= n; i++)); do
      port=$((8470 + i))
      pin=()
      if [ "${PIN:-0}" = 1 ]; then pin=(taskset -c $(((i - 1) % cores))); fi
      # shellcheck disable=SC2086
      "${pin[@]}" "$agad" --listen "127.0.0.1:$port" --db "$uri" --host-id "local-$i" ${AGAD_ARGS:-} \
        >"$dir/agad-$i.out" 2>"$dir/agad-$i.log" &
      echo $! >"$dir/agad-$i.pid"
    done
    for ((i = 1; i <= n; i++)); do
      port=$((8470 + i))
      for _ in $(seq 100); do
        curl -fsS "http://127.0.0.1:$port/v1/health" >/dev/null 2>&1 && break
        sleep 0.1
      done
      curl -fsS "http://127.0.0.1:$port/v1/health" >/dev/null || { tail "$dir/agad-$i.log" >&2; exit 1; }
      echo "host local-$i: http://127.0.0.1:$port (log $dir/agad-$i.log)"
    done
    echo "store: $uri"
    ;;
  stop)
    dir="${2:-./scale-local}"
    for pidfile in "$dir"/agad-*.pid; do
      [ -f "$pidfile" ] || continue
      pid="$(cat "$pidfile")"
      kill -TERM "$pid" 2>/dev/null || true
      for _ in $(seq 150); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
      rm -f "$pidfile"
    done
    "$here/scripts/pg-local.sh" stop "$dir/pg"
    ;;
  *)
    sed -n '2,11p' "$0" >&2
    exit 2
    ;;
esac
