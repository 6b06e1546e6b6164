#!/usr/bin/python3
"""`aga run --oem FILE` writes a CCSDS OEM (502.0-B-3, KVN) that reads back to the trajectory.

Runs examples/patch_rosetta_mars.json with --oem and --trajectory, parses the OEM with the
standard's grammar (header, then META_START..META_STOP blocks, each followed by its data lines),
and checks: the obligatory header and metadata keys, in the standard's order; CREATION_DATE is
UTC at creation (between the times before and after the run); OBJECT_NAME / OBJECT_ID from the
spec's outputs (and their defaults without); two segments, the AGA pass and the GA pass; the
INTERPOLATION keys; START/STOP against the result's durations; and the AGA segment's states
against the trajectory CSV row by row. The CSV is in the planet's inertial frame at the entry
epoch, the OEM in EME2000 axes, so the comparison uses what a rotation keeps: |r|, |v| and r.v.
"""
import argparse, copy, csv, datetime, json, math, os, subprocess, sys, tempfile

HEADER_KEYS = ["CCSDS_OEM_VERS", "CREATION_DATE", "ORIGINATOR"]
META_KEYS = ["OBJECT_NAME", "OBJECT_ID", "CENTER_NAME", "REF_FRAME", "TIME_SYSTEM", "START_TIME", "STOP_TIME",
             "INTERPOLATION", "INTERPOLATION_DEGREE"]


def parse_epoch(text):
    return datetime.datetime.strptime(text, "%Y-%m-%dT%H:%M:%S.%f")


def parse_oem(text):
    lines = [l.strip() for l in text.splitlines()]
    header, segments, i = [], [], 0
    while i < len(lines) and lines[i] != "META_START":
        if lines[i] and not lines[i].startswith("COMMENT"):
            k, v = (s.strip() for s in lines[i].split("=", 1))
            header.append((k, v))
        i += 1
    while i < len(lines):
        assert lines[i] == "META_START", f"line {i + 1}: expected META_START, got {lines[i]!r}"
        i += 1
        meta = []
        while lines[i] != "META_STOP":
            if not lines[i].startswith("COMMENT"):
                k, v = (s.strip() for s in lines[i].split("=", 1))
                meta.append((k, v))
            i += 1
        i += 1
        rows = []
        while i < len(lines) and lines[i] != "META_START":
            if lines[i] and not lines[i].startswith("COMMENT"):
                f = lines[i].split()
                assert len(f) == 7, f"line {i + 1}: a state line has epoch and 6 numbers: {lines[i]!r}"
                rows.append((parse_epoch(f[0]), [float(x) * 1e3 for x in f[1:]]))  # km -> m
            i += 1
        segments.append((meta, rows))
    return header, segments


def run(aga, job, workdir, name):
    path = os.path.join(workdir, name + ".json")
    json.dump(job, open(path, "w"))
    oem, traj = os.path.join(workdir, name + ".oem"), os.path.join(workdir, name + ".csv")
    before = datetime.datetime.now(datetime.timezone.utc).replace(tzinfo=None)
    out = subprocess.run([aga, "run", path, "--oem", oem, "--trajectory", traj, "--quiet"], capture_output=True,
                         text=True)
    after = datetime.datetime.now(datetime.timezone.utc).replace(tzinfo=None)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout), open(oem).read(), list(csv.DictReader(open(traj))), before, after


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--aga", required=True)
    ap.add_argument("--source", required=True)
    args = ap.parse_args()
    base = json.load(open(os.path.join(args.source, "examples", "patch_rosetta_mars.json")))
    with tempfile.TemporaryDirectory() as work:
        named = copy.deepcopy(base)
        named["spec"].setdefault("outputs", {}).update({"object_name": "ROSETTA", "object_id": "2004-006A"})
        result, text, traj, before, after = run(args.aga, named, work, "named")
        header, segments = parse_oem(text)
        assert [k for k, _ in header] == HEADER_KEYS, header
        h = dict(header)
        assert h["CCSDS_OEM_VERS"] == "3.0", h
        created = parse_epoch(h["CREATION_DATE"])
        slack = datetime.timedelta(seconds=1)
        assert before - slack <= created <= after + slack, (before, created, after)
        assert len(segments) == 2, f"{len(segments)} segments, want the AGA and the GA pass"
        for (meta, rows), pass_name in zip(segments, ("AGA", "GA")):
            assert [k for k, _ in meta] == META_KEYS, meta
            m = dict(meta)
            assert m["OBJECT_NAME"] == "ROSETTA " + pass_name and m["OBJECT_ID"] == "2004-006A", m
            assert (m["CENTER_NAME"], m["REF_FRAME"], m["TIME_SYSTEM"]) == ("MARS", "EME2000", "TDB"), m
            assert m["INTERPOLATION"] == "HERMITE" and int(m["INTERPOLATION_DEGREE"]) == 7, m
            start, stop = parse_epoch(m["START_TIME"]), parse_epoch(m["STOP_TIME"])
            assert rows[0][0] == start and rows[-1][0] == stop, (m, rows[0][0], rows[-1][0])
            assert all(a[0] < b[0] for a, b in zip(rows, rows[1:])), f"{pass_name}: epochs not increasing"
            duration = (stop - start).total_seconds()
            want = result["aga" if pass_name == "AGA" else "ga"]["duration_s"]
            assert abs(duration - want) < 1e-5, f"{pass_name}: STOP-START {duration} s, the pass {want} s"
        # Both passes start from the same entry state.
        (_, aga_rows), (_, ga_rows) = segments
        assert aga_rows[0] == ga_rows[0], (aga_rows[0], ga_rows[0])
        # The AGA segment against the trajectory CSV, row by row.
        assert len(aga_rows) == len(traj), f"{len(aga_rows)} OEM states, {len(traj)} trajectory rows"
        t0 = aga_rows[0][0]
        worst = 0.0
        for (epoch, s), row in zip(aga_rows, traj):
            dt = (epoch - t0).total_seconds() - float(row["time_s"])
            assert abs(dt) < 2e-6, f"epoch {epoch} vs time_s {row['time_s']}"
            r = [float(row[k]) for k in ("x_m", "y_m", "z_m")]
            v = [float(row[k]) for k in ("vx_mps", "vy_mps", "vz_mps")]
            for a, b, tol in ((math.dist(s[:3], [0] * 3), math.dist(r, [0] * 3), 1e-3),
                              (math.dist(s[3:], [0] * 3), math.dist(v, [0] * 3), 1e-6),
                              (sum(x * y for x, y in zip(s[:3], s[3:])), sum(x * y for x, y in zip(r, v)), 1e2)):
                worst = max(worst, abs(a - b) / tol)
                # |r| to 1 mm (the OEM prints km to 9 decimals: 1 um), |v| to 1 um/s, r.v to 100 m^2/s
                assert abs(a - b) <= tol, f"{epoch}: OEM {a} vs trajectory {b}"
        print(f"OEM: 2 segments, {len(aga_rows)} AGA states match the trajectory (worst {worst:.3f} of the tolerance)")
        # Without object_name / object_id: the defaults, and the printed result is as without --oem.
        result, text, _, _, _ = run(args.aga, base, work, "default")
        m = dict(parse_oem(text)[1][0][0])
        assert m["OBJECT_NAME"] == "AGA VEHICLE AGA" and m["OBJECT_ID"] == "-999", m
        assert "outputs" not in result and result["spec"]["outputs"]["oem"] is False, result.get("outputs")
        # Only patch jobs have J2000 states: another type is an argument error (exit 2).
        bad = subprocess.run([args.aga, "run", os.path.join(args.source, "examples", "mars_9kms.json"), "--oem",
                              os.path.join(work, "x.oem")], capture_output=True, text=True)
        assert bad.returncode == 2 and "--oem" in bad.stderr, (bad.returncode, bad.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
