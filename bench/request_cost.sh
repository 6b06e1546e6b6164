#!/bin/bash
# What one request costs agad, in figures that do not depend on the machine's load: user-space
# instructions (callgrind's Ir) and system calls (strace -c) per request, for /v1/health and a
# finished job's status route, each agad given in turn.
#   bench/request_cost.sh [-n REQUESTS] AGAD...
# N keep-alive requests (default 2000) on one connection after a warm-up; callgrind's counters
# are zeroed before and dumped after them, so start-up is not counted. The daemon's own
# background work during the run is counted too, so it runs with `--heartbeat-ms 10000
# --lease-ms 30000` (the worker loop and the heartbeat wake up every 10 s, not every second):
# two runs of a build then agree within 0.1 %. Needs valgrind, strace, curl.
set -e
n=2000
if [ "$1" = "-n" ]; then n=$2; shift 2; fi
[ $# -gt 0 ] || { echo "usage: bench/request_cost.sh [-n REQUESTS] AGAD..." >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat > "$work/client.py" << 'EOF'
import http.client, sys
c = http.client.HTTPConnection("127.0.0.1", int(sys.argv[1]))
for _ in range(int(sys.argv[3])):
    c.request("GET", sys.argv[2])
    r = c.getresponse()
    r.read()
    if r.status != 200:
        sys.exit(f"{sys.argv[2]}: {r.status}")
EOF
client() { python3 "$work/client.py" "$port" "$1" "$2"; }

start() { # COMMAND...: agad on a fresh database with one finished job ($port, $pid, $id)
    d=$(mktemp -d -p "$work")
    "$@" --listen 127.0.0.1:0 --db "$d/a.db" --workers 1 --heartbeat-ms 10000 --lease-ms 30000 > "$d/out" 2> "$d/log" &
    pid=$!
    port=
    for _ in $(seq 600); do
        port=$(grep -o '"port":[0-9]*' "$d/log" | head -1 | cut -d: -f2)
        [ -n "$port" ] && break
        sleep 0.05
    done
    [ -n "$port" ] || { echo "agad did not start: $(cat "$d/log")" >&2; exit 1; }
    id=$(curl -s -X POST "localhost:$port/v1/jobs" -d '{"type":"sleep","spec":{"seconds":0}}' |
        python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
    for _ in $(seq 100); do
        curl -s "localhost:$port/v1/jobs/$id" | grep -q '"succeeded"' && break
        sleep 0.1
    done
    client /v1/health 200
    client "/v1/jobs/$id" 200
}
stop() {
    kill "$pid"
    wait "$pid" 2> /dev/null || true
}

for bin in "$@"; do
    start valgrind --tool=callgrind --compress-strings=no --compress-pos=no \
        --callgrind-out-file="$work/cg.out" "$bin"
    part=0
    for route in /v1/health "/v1/jobs/$id"; do
        callgrind_control -z "$pid" > /dev/null 2>&1
        client "$route" "$n"
        callgrind_control -d "$pid" > /dev/null 2>&1
        part=$((part + 1))
        ir=$(awk '/^summary:/{print $2}' "$work/cg.out.$part")
        label=${route/$id/ID}
        echo "$bin $label instructions/request $((ir / n))"
    done
    stop
    start "$bin"
    for route in /v1/health "/v1/jobs/$id"; do
        strace -f -c -o "$work/strace.txt" -p "$pid" 2> /dev/null &
        tracer=$!
        sleep 1
        client "$route" "$n"
        kill -INT "$tracer"
        wait "$tracer" 2> /dev/null || true
        calls=$(awk '$NF == "total" {print $4}' "$work/strace.txt")
        label=${route/$id/ID}
        echo "$bin $label syscalls/request $(python3 -c "print(round($calls / $n, 2))")" \
            "($(awk 'NR > 2 && $NF != "total" && $4 >= '"$n"' / 2 {printf "%s %.2f ", $NF, $4 / '"$n"'}' "$work/strace.txt"))"
    done
    stop
done
