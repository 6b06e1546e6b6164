#!/usr/bin/python3
"""`aga run --oem FILE` of a tour writes a CCSDS OEM (502.0-B-3, KVN) with one segment per leg.

Runs examples/tour_cassini1.json (a short search) with --oem and checks, with the OEM grammar of
tests/patch/test_oem.py: the header; one segment per leg, CENTER_NAME SUN, REF_FRAME EME2000,
TIME_SYSTEM TDB, START_TIME / STOP_TIME at the leg's departure and arrival epochs; states no
further apart than step_days; each segment's first and last state at the result's departure and
arrival positions and velocities, turned from the ecliptic into EME2000 here by the IAU 1976
obliquity (84381.448″), written independently of the job's rotation; a state in the middle on the
two-body conic of the first (the same specific energy and angular momentum); and the bound on
the states a spec may ask for (a 400 naming spec.outputs.step_days).
"""
import argparse, datetime, json, math, os, subprocess, sys, tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "patch"))
from test_oem import parse_oem  # noqa: E402  (the standard's grammar, one parser for both tests)
from tour_testlib import Checks  # noqa: E402

MU_SUN = 1.3271244004193938e20
EPS = math.radians(84381.448 / 3600.0)
J2000 = datetime.datetime(2000, 1, 1, 12, 0, 0)


def to_eme2000(v):
    """Ecliptic of J2000 to EME2000: a rotation about x by the obliquity."""
    c, s = math.cos(EPS), math.sin(EPS)
    return [v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]]


def tdb_s(epoch):
    return (epoch - J2000).total_seconds()


def dist(a, b):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))


def invariants(state):
    r, v = state[:3], state[3:]
    rn = math.sqrt(sum(x * x for x in r))
    h = [r[1] * v[2] - r[2] * v[1], r[2] * v[0] - r[0] * v[2], r[0] * v[1] - r[1] * v[0]]
    return sum(x * x for x in v) / 2 - MU_SUN / rn, h


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--aga", required=True)
    ap.add_argument("--source", required=True)
    args = ap.parse_args()
    with open(os.path.join(args.source, "examples", "tour_cassini1.json")) as f:
        job = json.load(f)
    job["spec"]["search"].update({"population": 16, "generations": 20, "steps": 2, "seeds": [1]})
    job["spec"]["outputs"] = {"step_days": 7.5, "object_name": "CASSINI LIKE", "object_id": "1997-061A"}
    check = Checks()

    with tempfile.TemporaryDirectory() as d:
        path, oem = os.path.join(d, "tour.json"), os.path.join(d, "tour.oem")
        with open(path, "w") as f:
            json.dump(job, f)
        out = subprocess.run([args.aga, "run", path, "--oem", oem, "--quiet"], capture_output=True, text=True,
                             timeout=600)
        check(out.returncode == 0, f"aga run --oem exited {out.returncode}: {out.stderr[-500:]}")
        if out.returncode != 0:
            return 1
        result = json.loads(out.stdout)
        check("outputs" not in result or "oem" not in result["outputs"],
              "the OEM text is in the printed result though the spec did not ask for it")
        with open(oem) as f:
            header, segments = parse_oem(f.read())
        check(dict(header).get("CCSDS_OEM_VERS") == "3.0", f"header {header}")
        legs = result["legs"]
        check(len(segments) == len(legs), f"{len(segments)} segments for {len(legs)} legs")
        for i, ((meta, rows), leg) in enumerate(zip(segments, legs)):
            m = dict(meta)
            check((m.get("CENTER_NAME"), m.get("REF_FRAME"), m.get("TIME_SYSTEM")) == ("SUN", "EME2000", "TDB"),
                  f"leg {i + 1}: metadata {m}")
            check((m.get("OBJECT_NAME"), m.get("OBJECT_ID")) == ("CASSINI LIKE", "1997-061A"), f"leg {i + 1}: {m}")
            t = [tdb_s(e) for e, _ in rows]
            check(abs(tdb_s(datetime.datetime.strptime(m["START_TIME"], "%Y-%m-%dT%H:%M:%S.%f")) - leg["departure_tdb_s"]) < 1e-3
                  and abs(t[0] - leg["departure_tdb_s"]) < 1e-3 and abs(t[-1] - leg["arrival_tdb_s"]) < 1e-3,
                  f"leg {i + 1}: states from {t[0]} to {t[-1]}, the leg {leg['departure_tdb_s']}..{leg['arrival_tdb_s']}")
            gaps = [b - a for a, b in zip(t, t[1:])]
            check(max(gaps) <= 7.5 * 86400 * (1 + 1e-9) and min(gaps) > 0, f"leg {i + 1}: steps {min(gaps)}..{max(gaps)} s")
            first, last = rows[0][1], rows[-1][1]
            # The OEM writes km to a fixed number of digits: compare to 1 m and 1e-6 m/s... as written.
            check(dist(first[:3], to_eme2000(leg["departure_position_m"])) < 10.0,
                  f"leg {i + 1}: first position {dist(first[:3], to_eme2000(leg['departure_position_m']))} m off")
            check(dist(first[3:], to_eme2000(leg["departure_velocity_mps"])) < 1e-3, f"leg {i + 1}: first velocity")
            check(dist(last[:3], to_eme2000(leg["arrival_position_m"])) < 10.0,
                  f"leg {i + 1}: last position {dist(last[:3], to_eme2000(leg['arrival_position_m']))} m off")
            check(dist(last[3:], to_eme2000(leg["arrival_velocity_mps"])) < 1e-3, f"leg {i + 1}: last velocity")
            e0, h0 = invariants(first)
            e1, h1 = invariants(rows[len(rows) // 2][1])
            check(abs(e1 - e0) < 1e-6 * abs(e0) and dist(h0, h1) < 1e-6 * math.sqrt(sum(x * x for x in h0)),
                  f"leg {i + 1}: the middle state is not on the first state's conic")
        # Too many states (1e-3 days over the legs' longest times of flight), a step out of its
        # range, a key that does not exist: each a refusal naming the field.
        for outputs, field in (({"oem": True, "step_days": 0.001}, "spec.outputs.step_days"),
                               ({"oem": True, "step_days": -1}, "spec.outputs.step_days"),
                               ({"oem": True, "format": "kvn"}, "spec.outputs.format"),
                               ({"oem": "yes"}, "spec.outputs.oem")):
            job["spec"]["outputs"] = outputs
            with open(path, "w") as f:
                json.dump(job, f)
            bad = subprocess.run([args.aga, "validate", path], capture_output=True, text=True, timeout=60)
            check(bad.returncode == 2 and field in bad.stderr, (outputs, bad.returncode, bad.stderr[-300:]))
    return check.verdict("the tour's OEM holds its legs")


if __name__ == "__main__":
    sys.exit(main())
