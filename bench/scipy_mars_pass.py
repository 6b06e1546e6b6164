#!/usr/bin/python3
"""The benchmark pass (examples/mars_long_pass.json) in plain SciPy: solve_ivp(DOP853) on the
same equations (central gravity, J2, exponential atmosphere rotating with Mars, constant C_L and
C_D, bank 180 deg), as an independent implementation and a speed reference.

Usage: bench/scipy_mars_pass.py BUILD_DIR [--check]
  (needs BUILD_DIR/tools/aga, and BUILD_DIR/bench/bench_simulate unless --check)
Prints the final states of both codes, their difference, and the time ratio SciPy / aga. With
--check (the CTest test `scipy_cross_check`) it skips the timing and fails unless the exit states
agree within 1 m and 1 mm/s.
"""
import csv, json, math, os, subprocess, sys, tempfile, time

import numpy as np
from scipy.integrate import solve_ivp

build = sys.argv[1] if len(sys.argv) > 1 else "build"
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
example = os.path.join(root, "examples", "mars_long_pass.json")

# Mars, as documented in docs/models.md (gm_de431.tpc, pck00010.tpc, Tables 3.2 and 3.3).
MU = 4.282837362069909e13
R = 3389.527e3
RE = 3396.19e3
J2 = 1960.5e-6
OMEGA = 350.89198226 * math.pi / 180.0 / 86400.0
RHO0, HS = 0.020, 11.1e3
spec = json.load(open(example))["spec"]
MASS = spec["vehicle"]["mass_kg"]
S = spec["vehicle"]["reference_area_m2"]
CL = spec["vehicle"]["aerodynamics"]["cl"]
CD = spec["vehicle"]["aerodynamics"]["cd"]
BANK = math.radians(spec["control"]["bank_deg"])
H0 = spec["initial_state"]["altitude_m"]


def rhs(t, y):
    r, v = y[:3], y[3:]
    rn = math.sqrt(r @ r)
    z2 = (r[2] / rn) ** 2
    a = -MU / rn**3 * r
    k = -1.5 * MU * J2 * RE**2 / rn**5
    a = a + k * np.array([r[0] * (1 - 5 * z2), r[1] * (1 - 5 * z2), r[2] * (3 - 5 * z2)])
    rho = RHO0 * math.exp(-(rn - R) / HS)
    va = v - np.cross([0.0, 0.0, OMEGA], r)
    V = math.sqrt(va @ va)
    q = 0.5 * rho * V * V * S / MASS
    x = va / V
    down = -r / rn
    zt = down - (down @ x) * x
    zt /= math.sqrt(zt @ zt)
    yt = np.cross(zt, x)
    za = -math.sin(BANK) * yt + math.cos(BANK) * zt
    a = a - q * CD * x - q * CL * za
    return np.concatenate([v, a])


def exit_event(t, y):
    return math.sqrt(y[:3] @ y[:3]) - R - H0
exit_event.terminal = True
exit_event.direction = 1

with tempfile.TemporaryDirectory() as d:
    traj = os.path.join(d, "t.csv")
    out = subprocess.run([os.path.join(build, "tools", "aga"), "run", example, "--trajectory", traj],
                         check=True, capture_output=True, text=True).stdout
    rows = list(csv.DictReader(open(traj)))
keys = ["x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps"]
y0 = np.array([float(rows[0][k]) for k in keys])
y_aga = np.array([float(rows[-1][k]) for k in keys])
t_aga = float(rows[-1]["time_s"])

# Start the exit event after the descent (the event fires on the way up only).
def solve():
    return solve_ivp(rhs, (0.0, 5000.0), y0, method="DOP853", rtol=1e-10, atol=1e-10, events=exit_event)

sol = solve()
y_sp = sol.y_events[0][0]
t_sp = sol.t_events[0][0]
dr = float(np.linalg.norm(y_aga[:3] - y_sp[:3]))
dv = float(np.linalg.norm(y_aga[3:] - y_sp[3:]))
if "--check" in sys.argv:
    print(f"aga vs scipy DOP853 at the exit: |dr| = {dr:.3e} m, |dv| = {dv:.3e} m/s, dt = {t_aga - t_sp:.3e} s")
    sys.exit(0 if dr < 1.0 and dv < 1e-3 and abs(t_aga - t_sp) < 1e-3 else 1)
n = 5
t0 = time.perf_counter()
for _ in range(n):
    solve()
scipy_s = (time.perf_counter() - t0) / n
bench = subprocess.run([os.path.join(build, "bench", "bench_simulate"), "--benchmark_filter=BM_MarsPass/record:0",
                        "--benchmark_format=json", "--benchmark_repetitions=5"], check=True, capture_output=True,
                       text=True).stdout
runs = [b for b in json.loads(bench)["benchmarks"] if b.get("aggregate_name") == "median"]
aga_s = runs[0]["real_time"] * {"ms": 1e-3, "us": 1e-6, "ns": 1e-9}[runs[0]["time_unit"]]

print(json.dumps({
    "exit_time_s": {"aga": t_aga, "scipy": t_sp, "difference": t_aga - t_sp},
    "final_position_difference_m": dr,
    "final_velocity_difference_mps": dv,
    "scipy_function_evaluations": int(sol.nfev),
    "aga_function_evaluations": json.loads(out)["summary"]["function_evaluations"],
    "scipy_wall_s": scipy_s, "aga_wall_s": aga_s, "ratio_scipy_over_aga": scipy_s / aga_s}, indent=1))
