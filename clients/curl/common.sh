# Shared by the per-type scripts: submit a job with curl, poll it, print the result.
# AGA_URL (default http://127.0.0.1:8470) and AGA_TOKEN (optional) select the daemon.
set -euo pipefail
AGA_URL="${AGA_URL:-http://127.0.0.1:8470}"
auth=()
if [ -n "${AGA_TOKEN:-}" ]; then auth=(-H "Authorization: Bearer $AGA_TOKEN"); fi

aga_curl() { curl -sS "${auth[@]}" "$@"; }

# Reads a job document on stdin; prints the job id. Fails (with the error document on
# stderr) unless the daemon answers 202.
aga_submit() {
  local reply code
  reply="$(aga_curl -w '\n%{http_code}' -X POST -H 'Content-Type: application/json' --data-binary @- "$AGA_URL/v1/jobs")"
  code="${reply##*$'\n'}"
  reply="${reply%$'\n'*}"
  if [ "$code" != 202 ]; then echo "submit: HTTP $code $reply" >&2; return 1; fi
  sed -E 's/.*"id":"([0-9a-f]+)".*/\1/' <<<"$reply"
}

# Polls until the job has finished; prints its status document, fails unless it succeeded.
aga_wait() {
  local id="$1" doc
  while :; do
    doc="$(aga_curl "$AGA_URL/v1/jobs/$id")"
    case "$doc" in
      *'"status":"succeeded"'*) echo "$doc"; return 0 ;;
      *'"status":"failed"'* | *'"status":"cancelled"'*) echo "$doc" >&2; return 1 ;;
    esac
    sleep 0.2
  done
}

# Submits stdin, waits, prints the result document (and the trajectory's first lines).
aga_run() {
  local id
  id="$(aga_submit)"
  echo "job $id queued" >&2
  aga_wait "$id" >/dev/null
  aga_curl "$AGA_URL/v1/jobs/$id/result"
  echo
  echo "trajectory (csv, first lines): $AGA_URL/v1/jobs/$id/trajectory?format=csv" >&2
  aga_curl "$AGA_URL/v1/jobs/$id/trajectory?format=csv" | head -n 3 >&2 || true
}
