#!/bin/bash
# Interleaved A/B of two agad builds: wrk on /v1/health and on a job's status route, five rounds.
#   bench/wrk_ab.sh BASE_AGAD NEW_AGAD
# (wrk: apt-get install wrk)
set -e
base="${1:?usage: bench/wrk_ab.sh BASE_AGAD NEW_AGAD}"
new="${2:?usage: bench/wrk_ab.sh BASE_AGAD NEW_AGAD}"
run() { # bin label
  d=$(mktemp -d); $1 --listen 127.0.0.1:0 --db $d/a.db --workers 1 > $d/o 2> $d/log & pid=$!
  for i in $(seq 100); do port=$(grep -o '"port":[0-9]*' $d/log | head -1 | cut -d: -f2); [ -n "$port" ] && break; sleep 0.05; done
  id=$(curl -s -X POST localhost:$port/v1/jobs -d '{"type":"sleep","spec":{"seconds":0}}' | python3 -c 'import json,sys;print(json.load(sys.stdin)["id"])')
  sleep 0.3
  h=$(wrk -t2 -c8 -d4s http://127.0.0.1:$port/v1/health | awk '/Requests\/sec/{print $2}')
  j=$(wrk -t2 -c16 -d4s http://127.0.0.1:$port/v1/jobs/$id | awk '/Requests\/sec/{print $2}')
  echo "$2 health $h job $j"
  kill $pid; wait $pid 2>/dev/null || true; rm -rf $d
}
for r in 1 2 3 4 5; do
  run "$base" base
  run "$new" new
done
