#!/usr/bin/env bash
# The diagnostic job: waits SECONDS (default 2) reporting progress. Usage: clients/curl/sleep.sh [SECONDS]
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
seconds="${1:-2}"
aga_run <<JSON
{"type": "sleep", "name": "curl sleep example", "spec": {"seconds": $seconds}}
JSON
