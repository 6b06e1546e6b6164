#!/usr/bin/env bash
# A throwaway PostgreSQL cluster in a folder, for trying several agad hosts on one machine and
# for the tests. PostgreSQL refuses to run as root, so as root the cluster runs as the system
# user aga-pg (created when missing); otherwise as the calling user.
#
#   scripts/pg-local.sh start DIR [PORT [LISTEN]]   init (once) and start; prints the agad --db URI
#   scripts/pg-local.sh stop DIR                    stop (fast shutdown)
#   scripts/pg-local.sh uri DIR                     print the URI of a started cluster
#   scripts/pg-local.sh destroy DIR                 stop and delete the folder
#
# PORT 0 or absent picks a free loopback port. LISTEN is listen_addresses (default 127.0.0.1;
# the multi-host test adds its veth address). The database is "aga", owned by role "aga", with
# trust authentication on the addresses it listens on: for a local trial, not for production
# (docs/scale.md says what to change).
set -euo pipefail

cmd="${1:-}"
dir="${2:-}"
if [ -z "$cmd" ] || [ -z "$dir" ]; then
  sed -n '2,15p' "$0" >&2
  exit 2
fi
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
data="$dir/data"

bindir="$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -n 1 || true)"
if [ -z "$bindir" ] || [ ! -x "$bindir/initdb" ]; then
  echo "pg-local: no PostgreSQL server found under /usr/lib/postgresql (scripts/setup.sh installs it)" >&2
  exit 1
fi

# as_pg CMD...: runs CMD as the cluster's owner.
if [ "$(id -u)" -eq 0 ]; then
  pg_user=aga-pg
  if ! id "$pg_user" >/dev/null 2>&1; then
    useradd --system --no-create-home --home-dir /nonexistent --shell /usr/sbin/nologin "$pg_user"
  fi
  chown "$pg_user" "$dir"
  as_pg() { runuser -u "$pg_user" -- "$@"; }
  # A folder under a path aga-pg cannot traverse (a build tree in /root, mode 700) gets its
  # cluster in /tmp instead; DIR keeps the pointer, the URI and the logs.
  if ! as_pg test -w "$dir"; then
    if [ -f "$dir/datadir" ]; then
      data="$(cat "$dir/datadir")"
    else
      data="$(mktemp -d /tmp/aga-pg.XXXXXX)/data"
      mkdir -p "$data"
      chown -R "$pg_user" "$(dirname "$data")"
      chmod 700 "$(dirname "$data")"
      echo "$data" >"$dir/datadir"
    fi
  fi
else
  as_pg() { "$@"; }
fi

free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

case "$cmd" in
  start)
    port="${3:-0}"
    listen="${4:-127.0.0.1}"
    if [ "$port" = 0 ]; then
      if [ -f "$dir/port" ]; then port="$(cat "$dir/port")"; else port="$(free_port)"; fi
    fi
    if [ ! -f "$data/PG_VERSION" ]; then
      # --no-sync: a throwaway cluster; a real deployment keeps PostgreSQL's defaults.
      as_pg "$bindir/initdb" -D "$data" -U aga --auth=trust -E UTF8 --locale=C.UTF-8 --no-sync >"$dir/initdb.log" 2>&1 ||
        { cat "$dir/initdb.log" >&2; exit 1; }
      echo "host all all 0.0.0.0/0 trust" >>"$data/pg_hba.conf"
    fi
    if as_pg "$bindir/pg_ctl" -D "$data" status >/dev/null 2>&1; then
      as_pg "$bindir/pg_ctl" -D "$data" -m fast -w stop >/dev/null
    fi
    echo "$port" >"$dir/port"
    sock="$(dirname "$data")"
    as_pg "$bindir/pg_ctl" -D "$data" -l "$sock/server.log" -w -t 60 \
      -o "-p $port -k $sock -c listen_addresses='$listen' -c max_connections=200 -c fsync=off -c synchronous_commit=off" \
      start >/dev/null || { tail -n 20 "$sock/server.log" >&2; exit 1; }
    if ! as_pg "$bindir/psql" -h "$sock" -p "$port" -U aga -d postgres -tAc "SELECT 1 FROM pg_database WHERE datname = 'aga'" | grep -q 1; then
      as_pg "$bindir/createdb" -h "$sock" -p "$port" -U aga aga
    fi
    echo "postgresql://aga@127.0.0.1:$port/aga" | tee "$dir/uri"
    ;;
  stop)
    if [ -f "$data/PG_VERSION" ] && as_pg "$bindir/pg_ctl" -D "$data" status >/dev/null 2>&1; then
      as_pg "$bindir/pg_ctl" -D "$data" -m fast -w stop >/dev/null
    fi
    ;;
  uri)
    cat "$dir/uri"
    ;;
  destroy)
    "$0" stop "$dir"
    if [ -f "$dir/datadir" ]; then rm -rf "$(dirname "$(cat "$dir/datadir")")"; fi
    rm -rf "$dir"
    ;;
  *)
    echo "pg-local: unknown command '$cmd' (start, stop, uri, destroy)" >&2
    exit 2
    ;;
esac
