#!/bin/bash
# Interleaved A/B of two agad builds: wrk on /v1/health and on a job's status route, five rounds.
#   bench/wrk_ab.sh BASE_AGAD NEW_AGAD
# Each line gives requests/s and, in brackets, the daemon's CPU time (user + system, from
# /proc/PID/stat) per request in microseconds, which moves much less than requests/s when other
# work shares the cores. (wrk: apt-get install wrk)
set -e
base="${1:?usage: bench/wrk_ab.sh BASE_AGAD NEW_AGAD}"
new="${2:?usage: bench/wrk_ab.sh BASE_AGAD NEW_AGAD}"
tick=$(getconf CLK_TCK)
cpu() { awk '{print $14 + $15}' /proc/$1/stat; } # PID: user + system clock ticks
load() { # PID URL CONNECTIONS: "requests/s (cpu-us/request)"
  c0=$(cpu $1)
  out=$(wrk -t2 -c$3 -d4s $2)
  c1=$(cpu $1)
  n=$(echo "$out" | awk '/requests in/{print $1}')
  rate=$(echo "$out" | awk '/Requests\/sec/{print $2}')
  echo "$rate ($(python3 -c "print(round(($c1 - $c0) / $tick * 1e6 / $n, 1))"))"
}
run() { # bin label
  d=$(mktemp -d); $1 --listen 127.0.0.1:0 --db $d/a.db --workers 1 > $d/o 2> $d/log & pid=$!
  for i in $(seq 100); do port=$(grep -o '"port":[0-9]*' $d/log | head -1 | cut -d: -f2); [ -n "$port" ] && break; sleep 0.05; done
  id=$(curl -s -X POST localhost:$port/v1/jobs -d '{"type":"sleep","spec":{"seconds":0}}' | python3 -c 'import json,sys;print(json.load(sys.stdin)["id"])')
  sleep 0.3
  h=$(load $pid http://127.0.0.1:$port/v1/health 8)
  j=$(load $pid http://127.0.0.1:$port/v1/jobs/$id 16)
  echo "$2 health $h job $j"
  kill $pid; wait $pid 2>/dev/null || true; rm -rf $d
}
for r in 1 2 3 4 5; do
  run "$base" base
  run "$new" new
done
