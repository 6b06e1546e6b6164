#!/usr/bin/env bash
# One atmospheric pass at Mars (the docs/api.md example). Usage: clients/curl/simulate.sh
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
aga_run <<'JSON'
{"type": "simulate", "name": "curl simulate example", "spec": {
  "body": "Mars",
  "epoch": "2000-01-01T12:00:00 TDB",
  "initial_state": {"altitude_m": 162545.6, "latitude_deg": 0, "longitude_deg": 0,
                    "velocity_mps": 9000, "flight_path_angle_deg": -14.9, "heading_deg": 45},
  "vehicle": {"mass_kg": 800, "reference_area_m2": 66.67, "nose_radius_m": 1.0,
              "aerodynamics": {"model": "constant", "cl": 0.2215, "cd": 0.63}},
  "atmosphere": {"model": "exponential"},
  "perturbations": {"j2": true, "sun": false},
  "control": {"type": "constant", "bank_deg": 0},
  "integrator": {"method": "rkf78", "tolerance": 1e-10, "guidance_interval_s": 0.25,
                 "output_interval_s": 1.0, "max_time_s": 5000}
}}
JSON
