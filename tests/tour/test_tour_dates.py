#!/usr/bin/python3
"""The fixed-date tour (examples/tour_cassini_dates.json: Cassini's flown encounter dates, DE405)
against an independent calculation: the planets' states read from the same DE405 kernel with
jplephem (Debian's python3-jplephem), a Lambert arc per leg solved here by the universal-variable
method (Bate, Mueller & White, Fundamentals of Astrodynamics, Sec. 5.3; bisection on z, so it needs
no starting guess), and the V∞ at both ends of every leg compared with the job's to 1 m/s. Also:
the given UTC dates turned into TDB by TDB - UTC = 32.184 s + ΔAT (31 s before 1999-01-01, 32 s
after; IERS Bulletin C) to within the 1.7 ms of TDB - TT, and the launch C3 against Cassini's
flown 16.6 km²/s² (the launch energy JPL published for the mission)."""
import argparse, copy, datetime, json, math, os, subprocess, sys, tempfile

import numpy as np
from jplephem.spk import SPK

from tour_testlib import Checks

MU_SUN = 1.3271244004193938e20  # the project's built-in Sun (IAU 2009 / DE405), m^3/s^2
EPS = math.radians(84381.448 / 3600.0)  # IAU 1976 obliquity of J2000
BARYCENTRE = {"Mercury": 1, "Venus": 2, "Earth": 3, "Mars": 4, "Jupiter": 5, "Saturn": 6, "Uranus": 7, "Neptune": 8,
              "Pluto": 9}
J2000_TDB = datetime.datetime(2000, 1, 1, 12, 0, 0)


def ecliptic(v):
    c, s = math.cos(EPS), math.sin(EPS)
    return np.array([v[0], c * v[1] + s * v[2], -s * v[1] + c * v[2]])


def helio_state(kernel, body, tdb_s):
    """Heliocentric ecliptic-J2000 state (m, m/s) of a planet's system barycentre."""
    jd = 2451545.0 + tdb_s / 86400.0
    p, v = kernel[0, BARYCENTRE[body]].compute_and_differentiate(jd)
    ps, vs = kernel[0, 10].compute_and_differentiate(jd)
    return ecliptic((p - ps) * 1e3), ecliptic((v - vs) * 1e3 / 86400.0)


def stumpff(z):
    if z > 1e-8:
        s = math.sqrt(z)
        return (1 - math.cos(s)) / z, (s - math.sin(s)) / s ** 3
    if z < -1e-8:
        s = math.sqrt(-z)
        return (math.cosh(s) - 1) / -z, (math.sinh(s) - s) / s ** 3
    return 0.5, 1.0 / 6.0


def lambert(r1, r2, tof, mu):
    """Single-revolution prograde (angular momentum along +z of the ecliptic) Lambert arc."""
    n1, n2 = np.linalg.norm(r1), np.linalg.norm(r2)
    dtheta = math.acos(max(-1.0, min(1.0, r1 @ r2 / (n1 * n2))))
    if np.cross(r1, r2)[2] < 0:
        dtheta = 2 * math.pi - dtheta
    A = math.sin(dtheta) * math.sqrt(n1 * n2 / (1 - math.cos(dtheta)))

    def y(z):
        C, S = stumpff(z)
        return n1 + n2 + A * (z * S - 1) / math.sqrt(C)

    def F(z):
        C, S = stumpff(z)
        yz = y(z)
        return (yz / C) ** 1.5 * S + A * math.sqrt(yz) - math.sqrt(mu) * tof

    lo, hi = -4 * math.pi ** 2, 4 * math.pi ** 2 * (1 - 1e-12)
    while y(lo) < 0:  # y must be positive: raise the lower end until it is
        lo = 0.5 * (lo + hi) if lo > -1e-6 else lo / 2 + 1e-3
    for _ in range(300):  # F increases with z on a single revolution
        mid = 0.5 * (lo + hi)
        if F(mid) < 0:
            lo = mid
        else:
            hi = mid
    z = 0.5 * (lo + hi)
    yz = y(z)
    f, g, gdot = 1 - yz / n1, A * math.sqrt(yz / mu), 1 - yz / n2
    return (r2 - f * r1) / g, (gdot * r2 - r1) / g


def utc_to_tdb_s(text):
    t = datetime.datetime.strptime(text.replace(" UTC", ""), "%Y-%m-%dT%H:%M:%S")
    dat = 31.0 if t < datetime.datetime(1999, 1, 1) else 32.0
    return (t - J2000_TDB).total_seconds() + 32.184 + dat


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--aga", required=True)
    ap.add_argument("--example", required=True)
    ap.add_argument("--kernel", required=True)
    args = ap.parse_args()
    out = subprocess.run([args.aga, "--kernels", args.kernel, "run", args.example, "--quiet"], capture_output=True,
                         text=True, timeout=300)
    if out.returncode != 0:
        print("FAIL: aga run:", out.stderr)
        return 1
    result = json.loads(out.stdout)
    with open(args.example) as f:
        dates = json.load(f)["spec"]["dates"]
    kernel = SPK.open(args.kernel)
    check = Checks()

    legs = result["legs"]
    check(result["search"].get("fixed_dates") is True and result["search"]["evaluations"] == 1, result["search"])
    epochs = [legs[0]["departure_tdb_s"]] + [l["arrival_tdb_s"] for l in legs]
    for text, tdb in zip(dates, epochs):
        check(abs(tdb - utc_to_tdb_s(text)) < 2e-3, f"{text}: TDB {tdb} s, expected {utc_to_tdb_s(text)} s")
    worst = 0.0
    for l in legs:
        t1, t2 = l["departure_tdb_s"], l["arrival_tdb_s"]
        r1, vp1 = helio_state(kernel, l["from"], t1)
        r2, vp2 = helio_state(kernel, l["to"], t2)
        check(np.linalg.norm(r1 - np.array(l["departure_position_m"])) < 1e3, f"{l['from']}: position differs")
        v1, v2 = lambert(r1, r2, t2 - t1, MU_SUN)
        dep = np.linalg.norm((v1 - vp1) - np.array(l["v_inf_departure_mps"]))
        arr = np.linalg.norm((v2 - vp2) - np.array(l["v_inf_arrival_mps"]))
        worst = max(worst, dep, arr)
        print(f"{l['from']}-{l['to']}: |V∞| {np.linalg.norm(v1 - vp1):.3f} / {np.linalg.norm(v2 - vp2):.3f} m/s, "
              f"differences {dep:.2e} / {arr:.2e} m/s")
        check(dep < 1.0 and arr < 1.0, f"{l['from']}-{l['to']}: V∞ differs by {dep} and {arr} m/s")
    # Bad dates: a refusal naming the field.
    with open(args.example) as f:
        job = json.load(f)
    bad_cases = []
    j = copy.deepcopy(job); j["spec"]["dates"][2], j["spec"]["dates"][3] = j["spec"]["dates"][3], j["spec"]["dates"][2]
    bad_cases.append((j, "spec.dates[3]"))
    j = copy.deepcopy(job); j["spec"]["dates"].pop()
    bad_cases.append((j, "spec.dates"))
    j = copy.deepcopy(job); j["spec"]["launch_window"] = {"earliest": "1997-01-01T00:00:00 TDB", "latest": "1998-01-01T00:00:00 TDB"}
    bad_cases.append((j, "spec.launch_window"))
    j = copy.deepcopy(job); j["spec"]["dates"][1] = "yesterday"
    bad_cases.append((j, "spec.dates[1]"))
    with tempfile.TemporaryDirectory() as d:
        for j, field in bad_cases:
            path = os.path.join(d, "bad.json")
            with open(path, "w") as f:
                json.dump(j, f)
            r = subprocess.run([args.aga, "--kernels", args.kernel, "validate", path], capture_output=True, text=True,
                               timeout=60)
            check(r.returncode == 2 and field in r.stderr, f"{field}: exit {r.returncode}, {r.stderr.strip()[-200:]}")
    c3 = (result["summary"]["launch_v_inf_mps"] / 1e3) ** 2
    # Flown: 16.6 km²/s²; a ballistic Lambert leg to the flown Venus date needs about the same.
    check(abs(c3 - 16.6) < 0.5, f"launch C3 {c3:.2f} km²/s², Cassini flew 16.6")
    print(f"launch C3 {c3:.3f} km²/s²; largest V∞ difference {worst:.2e} m/s")
    return check.verdict("the fixed-date tour agrees with the independent Lambert arcs")


if __name__ == "__main__":
    sys.exit(main())
