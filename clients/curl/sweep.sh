#!/usr/bin/env bash
# A sweep: the Mars pass over 3 entry speeds x 4 flight-path angles (12 cases on every worker),
# then its table as CSV and case 0's full result. Usage: clients/curl/sweep.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
id="$(aga_submit <<'JSON'
{"type": "sweep", "name": "curl sweep example", "spec": {
  "base": {"type": "simulate", "spec": {
    "body": "Mars",
    "epoch": "2000-01-01T12:00:00 TDB",
    "initial_state": {"altitude_m": 162545.6, "latitude_deg": 0, "longitude_deg": 0,
                      "velocity_mps": 9000, "flight_path_angle_deg": -11, "heading_deg": 45},
    "vehicle": {"mass_kg": 800, "reference_area_m2": 66.67, "nose_radius_m": 1.0,
                "aerodynamics": {"model": "constant", "cl": 0.2215, "cd": 0.63}},
    "atmosphere": {"model": "exponential"},
    "control": {"type": "constant", "bank_deg": 180}}},
  "axes": [{"path": "initial_state.velocity_mps", "values": [8000, 9000, 10000]},
           {"path": "initial_state.flight_path_angle_deg", "from": -9.5, "to": -11, "count": 4}],
  "combine": "grid",
  "outputs": ["summary.exit_reason", "summary.velocity_bending_deg", "summary.max_g_load"]
}}
JSON
)"
echo "sweep $id" >&2
aga_wait "$id" >/dev/null
aga_curl "$AGA_URL/v1/jobs/$id/table?format=csv"
aga_curl "$AGA_URL/v1/jobs/$id/cases/0/result" | head -c 400; echo
