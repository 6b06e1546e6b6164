#!/usr/bin/python3
"""Pluto as a tour body, checked against sources the project does not use for it:

- `kernels`: an Earth-Pluto tour on the DE405 kernel at fixed dates. Pluto's state in the result
  (the leg's arrival position, and the arc's arrival velocity less V∞) is the Pluto system
  barycentre (NAIF 9) less the Sun read from the same kernel with jplephem, and the arrival V∞ is
  that of a Lambert arc solved here (test_tour_dates.py's universal-variable solver).
- `jpl_approximate`: the same tour on Standish's elements. Pluto's position is the one this test
  computes from the published Table 1 row (typed here from the table, Kepler's equation solved
  here), and it is within a measured bound of DE405 over the kernel's 1997-2010.
- The literature's Venus-Mars-Venus AGA tour to Pluto (examples/tour_pluto_vmv_lod7.json): every
  constant-L/D AGA's Δv recomputed here from the result's V∞ vectors (McRonald & Randolph's
  exponential speed decay over the atmospheric turn, docs/tours.md), the bodies' GM read from
  gm_de431.tpc and their radii typed from pck00010.tpc, and the launch and duration bounds held.
- Bad input: Pluto with an ephemeris that has no Pluto (esa_act, builtin), and Pluto as an `aga`
  (it has no atmosphere), are refusals naming the field."""
import argparse, json, math, os, subprocess, sys, tempfile

import numpy as np
from jplephem.spk import SPK

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_tour_dates import MU_SUN, helio_state, lambert  # noqa: E402
from tour_testlib import Checks  # noqa: E402

AU_M = 149597870700.0
# Standish, "Keplerian Elements for Approximate Positions of the Major Planets", Table 1
# (1800-2050 AD), Pluto: a (au), e, I, L, long. perihelion, long. node (deg) and rates per century.
PLUTO = ([39.48211675, 0.24882730, 17.14001206, 238.92903833, 224.06891629, 110.30393684],
         [-0.00031596, 0.00005170, 0.00004818, 145.20780515, -0.04062942, -0.01183482])
# Launch and arrival epochs inside the kernel's coverage (1997-01-01 .. 2010-01-02), TDB: legs of
# 4.5 to 12.9 years.
LAUNCH = "1997-01-10T00:00:00"
ARRIVALS = ["2001-07-01T00:00:00", "2004-01-01T00:00:00", "2006-01-01T00:00:00", "2007-07-01T00:00:00",
            "2009-12-01T00:00:00"]
J2000 = np.datetime64("2000-01-01T12:00:00")


def tdb_s(text):
    return float((np.datetime64(text) - J2000) / np.timedelta64(1, "s"))


def standish_position(t_s):
    """Heliocentric ecliptic-J2000 position (m) from the table's elements."""
    T = t_s / (36525.0 * 86400.0)
    a, e, inc, L, varpi, node = (x + r * T for x, r in zip(*PLUTO))
    M = math.radians((L - varpi + 180.0) % 360.0 - 180.0)
    E = M
    for _ in range(100):  # fixed-point iteration: a contraction for e < 1, to double precision
        E = M + e * math.sin(E)
    w, i, O = math.radians(varpi - node), math.radians(inc), math.radians(node)
    xp, yp = a * AU_M * (math.cos(E) - e), a * AU_M * math.sqrt(1 - e * e) * math.sin(E)
    cw, sw, cO, sO, ci, si = math.cos(w), math.sin(w), math.cos(O), math.sin(O), math.cos(i), math.sin(i)
    return np.array([(cw * cO - sw * sO * ci) * xp + (-sw * cO - cw * sO * ci) * yp,
                     (cw * sO + sw * cO * ci) * xp + (-sw * sO + cw * cO * ci) * yp,
                     (sw * si) * xp + (cw * si) * yp])


def job(ephemeris, arrival, launch=LAUNCH):
    return {"type": "tour", "spec": {"ephemeris": ephemeris,
                                     "sequence": [{"body": "Earth"}, {"body": "Pluto"}],
                                     "dates": [launch + " TDB", arrival + " TDB"],
                                     "launch": {"v_inf_free_mps": 0}, "arrival": {"type": "v_inf"}}}


def kernel_gm_m3_s2(path, naif_id):
    """BODYnnn_GM of a NAIF text kernel (km^3/s^2 there)."""
    with open(path) as f:
        for line in f:
            if line.strip().startswith(f"BODY{naif_id}_GM"):
                return float(line.split("(")[1].split(")")[0].replace("D", "E")) * 1e9
    raise KeyError(naif_id)


# pck00010.tpc: Venus 6051.8 km; Mars the mean of its radii (3396.19, 3396.19, 3376.20 km).
RADIUS_M = {"Venus": 6051.8e3, "Mars": (3396.19 + 3396.19 + 3376.20) / 3 * 1e3}
NAIF = {"Venus": 299, "Mars": 499}


def constant_lod_dv(v_in, v_out, mu, r_a, lod):
    """The constant-L/D AGA of a flyby that turns V∞ by more than a hyperbola grazing r_a can: both
    hyperbolas graze r_a, the rest of the turn is flown at constant altitude where the speed decays
    as e^(-θ/(L/D)), and an impulse at the exit gives the outgoing hyperbola its speed."""
    a, b = np.linalg.norm(v_in), np.linalg.norm(v_out)
    delta = math.acos(max(-1.0, min(1.0, v_in @ v_out / (a * b))))
    e_in, e_out = 1 + r_a * a * a / mu, 1 + r_a * b * b / mu
    theta = delta - math.asin(1 / e_in) - math.asin(1 / e_out)
    v_entry = math.sqrt(a * a + 2 * mu / r_a)
    return theta, abs(math.sqrt(b * b + 2 * mu / r_a) - v_entry * math.exp(-theta / lod))


def check_lod_example(aga, example, gm_kernel, check):
    out = subprocess.run([aga, "run", example, "--quiet"], capture_output=True, text=True, timeout=120)
    check(out.returncode == 0, f"{example}: {out.stderr.strip()[-300:]}")
    if out.returncode != 0:
        return
    r = json.loads(out.stdout)
    with open(example) as f:
        spec = json.load(f)["spec"]
    legs, s = r["legs"], r["summary"]
    check(abs(np.linalg.norm(legs[0]["v_inf_departure_mps"]) - 6000.0) < 1.0, "launch V∞ is not 6 km/s")
    check(s["time_of_flight_days"] <= spec["max_duration_days"] + 1e-6, f"{s['time_of_flight_days']} d")
    total = 0.0
    for i, fb in enumerate(r["flybys"]):
        entry = spec["sequence"][i + 1]
        body = entry["body"]
        v_in, v_out = np.array(legs[i]["v_inf_arrival_mps"]), np.array(legs[i + 1]["v_inf_departure_mps"])
        r_a = RADIUS_M[body] + entry["pass_altitude_km"] * 1e3
        theta, dv = constant_lod_dv(v_in, v_out, kernel_gm_m3_s2(gm_kernel, NAIF[body]), r_a, entry["lift_to_drag"])
        check(theta > 0, f"flyby {i} ({body}) does not use the atmosphere")
        check(abs(dv - fb["dv_mps"]) < 1e-3, f"flyby {i} ({body}): Δv {fb['dv_mps']} m/s, recomputed {dv} m/s")
        check(abs(math.degrees(theta) - fb["atmospheric_turn_deg"]) < 1e-6, f"flyby {i} ({body}): turn")
        total += dv
        print(f"{body} AGA: |V∞| {np.linalg.norm(v_in):.1f} -> {np.linalg.norm(v_out):.1f} m/s, "
              f"atmospheric turn {math.degrees(theta):.2f} deg, Δv {dv:.3f} m/s (job {fb['dv_mps']:.3f})")
    check(abs(total - s["total_dv_mps"]) < 1e-2, f"total Δv {s['total_dv_mps']} against {total} m/s")
    print(f"L/D-7 tour: {total:.1f} m/s in {s['time_of_flight_days']:.1f} d, launch {s['launch']}")


def run(aga, kernel, spec, directory, command="run"):
    path = os.path.join(directory, "job.json")
    with open(path, "w") as f:
        json.dump(spec, f)
    args = [aga, "--kernels", kernel, command, path] + (["--quiet"] if command == "run" else [])
    return subprocess.run(args, capture_output=True, text=True, timeout=120)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--aga", required=True)
    ap.add_argument("--kernel", required=True)
    ap.add_argument("--example", required=True, help="examples/tour_pluto_vmv_lod7.json")
    ap.add_argument("--gm", required=True, help="gm_de431.tpc")
    args = ap.parse_args()
    kernel = SPK.open(args.kernel)
    check = Checks()

    worst_angle = worst_range = 0.0
    with tempfile.TemporaryDirectory() as d:
        for arrival in ARRIVALS:
            t = tdb_s(arrival)
            r_de, v_de = helio_state(kernel, "Pluto", t)
            # DE405 through the tour job.
            out = run(args.aga, args.kernel, job("kernels", arrival), d)
            check(out.returncode == 0, f"kernels {arrival}: {out.stderr.strip()[-300:]}")
            if out.returncode != 0:
                continue
            leg = json.loads(out.stdout)["legs"][0]
            check(abs(leg["arrival_tdb_s"] - t) < 1e-3, f"{arrival}: arrival epoch {leg['arrival_tdb_s']} s")
            r_job = np.array(leg["arrival_position_m"])
            v_planet = np.array(leg["arrival_velocity_mps"]) - np.array(leg["v_inf_arrival_mps"])
            check(np.linalg.norm(r_job - r_de) < 1e3, f"{arrival}: kernels position {np.linalg.norm(r_job - r_de)} m")
            check(np.linalg.norm(v_planet - v_de) < 1e-3, f"{arrival}: kernels velocity {np.linalg.norm(v_planet - v_de)} m/s")
            r1, vp1 = helio_state(kernel, "Earth", leg["departure_tdb_s"])
            _, v2 = lambert(r1, r_de, t - leg["departure_tdb_s"], MU_SUN)
            dv = np.linalg.norm((v2 - v_de) - np.array(leg["v_inf_arrival_mps"]))
            check(dv < 1.0, f"{arrival}: arrival V∞ differs from the independent Lambert arc by {dv} m/s")
            # Standish's elements through the tour job.
            out = run(args.aga, args.kernel, job("jpl_approximate", arrival), d)
            check(out.returncode == 0, f"jpl_approximate {arrival}: {out.stderr.strip()[-300:]}")
            if out.returncode != 0:
                continue
            r_app = np.array(json.loads(out.stdout)["legs"][0]["arrival_position_m"])
            r_own = standish_position(t)
            check(np.linalg.norm(r_app - r_own) < 1e3,
                  f"{arrival}: Table 1 position differs from this test's by {np.linalg.norm(r_app - r_own)} m")
            angle = math.degrees(math.acos(min(1.0, r_app @ r_de / (np.linalg.norm(r_app) * np.linalg.norm(r_de)))))
            dr = abs(np.linalg.norm(r_app) - np.linalg.norm(r_de)) / AU_M
            worst_angle, worst_range = max(worst_angle, angle), max(worst_range, dr)
            print(f"{arrival}: Standish Pluto {angle * 3600:.1f}\" and {dr * 1e3:.2f} mAU from DE405; "
                  f"|V∞| {np.linalg.norm(leg['v_inf_arrival_mps']):.1f} m/s, {dv:.1e} m/s from the Lambert arc")
        # Measured 2001-2009: 26" and 8.2 mAU at worst; the bounds are a little over twice that.
        check(worst_angle * 3600 < 60.0, f"Standish Pluto {worst_angle * 3600}\" from DE405")
        check(worst_range < 0.02, f"Standish Pluto distance {worst_range} au from DE405's")
        bad = []
        for eph in ("esa_act", "builtin"):
            bad.append((job(eph, ARRIVALS[0]), "spec.sequence[1].body"))
        j = job("jpl_approximate", ARRIVALS[0])
        j["spec"]["sequence"] = [{"body": "Earth"}, {"body": "Pluto", "model": "aga", "lift_to_drag": 7,
                                                     "pass_altitude_km": 50}, {"body": "Neptune"}]
        j["spec"]["dates"].insert(1, "2000-01-01T00:00:00 TDB")
        bad.append((j, "spec.sequence[1].model"))
        for spec, field in bad:
            r = run(args.aga, args.kernel, spec, d, "validate")
            check(r.returncode == 2 and field in r.stderr, f"{field}: exit {r.returncode}, {r.stderr.strip()[-300:]}")
    check_lod_example(args.aga, args.example, args.gm, check)
    print(f"Standish's Pluto within {worst_angle * 3600:.1f}\" and {worst_range * 1e3:.2f} mAU of DE405")
    return check.verdict("Pluto agrees with DE405 and with Table 1")


if __name__ == "__main__":
    sys.exit(main())
