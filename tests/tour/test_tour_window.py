#!/usr/bin/python3
"""A launch-window map of tours (examples/sweep_window_tour_pluto.json: the Venus-Mars-Venus AGA
tour to Pluto searched per two-year launch period, a `sweep` zipping `launch_window.earliest` and
`launch_window.latest`), checked against what a map must be:

- the periods tile the window: each starts where the one before ends, two years long;
- every case's best tour launches inside its own period and meets the launch V∞ bound;
- a case is the tour job of its period run on its own (the same launch, Δv and time of flight,
  identical: a case's islands depend on their seeds only), for the best period and another;
- the map's best is no worse than the whole window searched at once with the same islands
  (examples/tour_pluto_vmv_lod7.json, 2000-2030): the period that holds the whole window's launch
  is searched as hard in a box fifteen times smaller;
- a period whose end is not after its start is refused naming the base spec's field and the case."""
import argparse, copy, json, os, subprocess, sys, tempfile

import numpy as np

from tour_testlib import Checks

J2000 = np.datetime64("2000-01-01T12:00:00")


def tdb_days(text):
    return float((np.datetime64(text.replace(" TDB", "")) - J2000) / np.timedelta64(1, "s")) / 86400.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--aga", required=True)
    ap.add_argument("--example", required=True)
    ap.add_argument("--whole", required=True, help="the whole-window tour, examples/tour_pluto_vmv_lod7.json")
    args = ap.parse_args()
    check = Checks()

    def run(job, d, command="run"):
        path = os.path.join(d, "job.json")
        with open(path, "w") as f:
            json.dump(job, f)
        cmd = [args.aga, command, path] + (["--quiet"] if command == "run" else [])
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300)

    with open(args.example) as f:
        sweep = json.load(f)
    out = subprocess.run([args.aga, "run", args.example, "--quiet"], capture_output=True, text=True, timeout=300)
    check(out.returncode == 0, f"sweep: {out.stderr.strip()[-300:]}")
    if out.returncode != 0:
        return 1
    table = json.loads(out.stdout)["table"]
    col = {c: i for i, c in enumerate(table["columns"])}
    rows = table["rows"]
    check(all(r[col["status"]] == "succeeded" for r in rows), "a case failed")
    vmax = sweep["spec"]["base"]["spec"]["launch"]["v_inf_max_mps"]
    for k, r in enumerate(rows):
        lo, hi = tdb_days(r[col["launch_window.earliest"]]), tdb_days(r[col["launch_window.latest"]])
        launch = tdb_days(r[col["summary.launch"]])
        check(abs(hi - lo - 730.5) < 1e-6, f"case {k}: period of {hi - lo} days")
        if k > 0:
            check(abs(lo - tdb_days(rows[k - 1][col["launch_window.latest"]])) < 1e-6, f"case {k}: a gap")
        check(lo <= launch <= hi, f"case {k}: launch {r[col['summary.launch']]} outside its period")
        check(r[col["summary.launch_v_inf_mps"]] <= vmax + 1e-3, f"case {k}: launch V∞ above the bound")
    best = min(range(len(rows)), key=lambda k: rows[k][col["summary.total_dv_mps"]])
    with tempfile.TemporaryDirectory() as d:
        for k in sorted({best, 2}):
            job = {"type": "tour", "spec": copy.deepcopy(sweep["spec"]["base"]["spec"])}
            job["spec"]["launch_window"] = {"earliest": rows[k][col["launch_window.earliest"]],
                                            "latest": rows[k][col["launch_window.latest"]]}
            o = run(job, d)
            check(o.returncode == 0, f"case {k} on its own: {o.stderr.strip()[-300:]}")
            if o.returncode != 0:
                continue
            s = json.loads(o.stdout)["summary"]
            for key in ("launch", "total_dv_mps", "time_of_flight_days"):
                check(s[key] == rows[k][col["summary." + key]],
                      f"case {k}: {key} {rows[k][col['summary.' + key]]} in the map, {s[key]} on its own")
        whole = subprocess.run([args.aga, "run", args.whole, "--quiet"], capture_output=True, text=True, timeout=300)
        check(whole.returncode == 0, f"whole window: {whole.stderr.strip()[-300:]}")
        if whole.returncode == 0:
            w = json.loads(whole.stdout)["summary"]
            m = rows[best][col["summary.total_dv_mps"]]
            check(m <= w["total_dv_mps"] + 1.0, f"map's best {m} m/s, whole window {w['total_dv_mps']} m/s")
            print(f"map's best period {rows[best][col['launch_window.earliest']]}: {m:.1f} m/s, "
                  f"launch {rows[best][col['summary.launch']]}; whole window {w['total_dv_mps']:.1f} m/s, "
                  f"launch {w['launch']}")
        bad = copy.deepcopy(sweep)
        bad["spec"]["axes"][1]["from"] = bad["spec"]["axes"][0]["from"]
        bad["spec"]["axes"][1]["to"] = bad["spec"]["axes"][0]["to"]
        o = run(bad, d, "validate")
        field = "spec.base.spec.launch_window.latest"
        check(o.returncode == 2 and field in o.stderr and "case 0 of" in o.stderr,
              f"equal ends: exit {o.returncode}, {o.stderr.strip()[-300:]}")
    for r in rows:
        print(f"{r[col['launch_window.earliest']][:10]} .. {r[col['launch_window.latest']][:10]}: "
              f"{r[col['summary.total_dv_mps']]:8.1f} m/s, {r[col['summary.time_of_flight_days']]:7.1f} d, "
              f"launch {r[col['summary.launch']][:10]}, violation {r[col['summary.constraint_violation']]:.2e}")
    return check.verdict("the launch-window map of tours holds")


if __name__ == "__main__":
    sys.exit(main())
