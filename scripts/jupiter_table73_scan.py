#!/usr/bin/env python3
"""How examples/jupiter_{68,72,76,80}kms.json got their flight-path angles (docs/validation.md).

For each Table 7.3 row: bisect the GA (atmosphere off) on the velocity bending angle to find the
angle that matches the seed's delta alone, then scan +-0.6 deg around it in 0.01 deg steps and keep
the angle minimising max(|d delta| / 0.1 deg, |d V_inf+| / 0.05 km/s, |d i| / 0.05 deg).
Usage: scripts/jupiter_table73_scan.py [build/tools/aga] [mean|equatorial|ellipsoid|sphere]
"""
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
AGA = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "build", "tools", "aga")
REF = sys.argv[2] if len(sys.argv) > 2 else "mean"
SEED = {68: (51.43, 48.52, 44.50), 72: (44.37, 54.53, 44.88), 76: (38.82, 60.21, 45.23), 80: (34.33, 65.64, 45.55)}
BASE = json.load(open(os.path.join(ROOT, "examples", "jupiter_68kms.json")))


def ga(v_kms, gamma_deg):
    j = json.loads(json.dumps(BASE))
    j["type"] = "simulate"
    j["spec"]["body"] = {"name": "Jupiter", "altitude_reference": REF}
    j["spec"]["initial_state"]["velocity_mps"] = v_kms * 1000.0
    j["spec"]["initial_state"]["flight_path_angle_deg"] = gamma_deg
    j["spec"]["atmosphere"] = {"model": "none"}
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(j, f)
    try:
        out = subprocess.run([AGA, "run", f.name], capture_output=True, text=True, check=True).stdout
    finally:
        os.unlink(f.name)
    s = json.loads(out)["summary"]
    if s["velocity_bending_deg"] is None:
        return None
    return s["velocity_bending_deg"], s["v_inf_out_mps"] / 1e3, s["inclination_out_deg"]


for v, (d, vi, inc) in SEED.items():
    lo, hi = -17.0, -11.0
    for _ in range(30):
        g = 0.5 * (lo + hi)
        r = ga(v, g)
        if r is None or r[0] > d:
            lo = g  # impact or too much bending: shallower
        else:
            hi = g
    best = None
    for k in range(121):
        gg = round(g - 0.6 + 0.01 * k, 2)
        r = ga(v, gg)
        if r is None:
            continue
        score = max(abs(r[0] - d) / 0.1, abs(r[1] - vi) / 0.05, abs(r[2] - inc) / 0.05)
        if best is None or score < best[0]:
            best = (score, gg) + r
    print(f"{v} km/s: gamma0 {best[1]:.2f} deg, delta {best[2]:.3f} (seed {d}), V_inf+ {best[3]:.3f} (seed {vi}), "
          f"i {best[4]:.3f} (seed {inc}), score {best[0]:.2f} (<= 1: within all three tolerances)", flush=True)
