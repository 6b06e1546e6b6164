#!/usr/bin/env python3
"""A/B of the job layer: two (or more) builds of `aga` and `agad` measured side by side, in one run.

Each build is given as `--build NAME AGA AGAD` (at least two; the first is the reference that the
ratios are taken against). Every measurement is interleaved: round r runs build 1, build 2, ...,
and the next round runs them in the reverse order, so a drift of the machine's load falls on
every build alike. The figures are medians over the rounds, with the least and greatest value.

Measured (all jobs from `examples/`, run from the repository root or with `--examples`):

  patch    `aga run examples/patch_rosetta_mars.json`: user + sys CPU of the process (os.wait4).
  mc1000   `aga run` of `examples/montecarlo_mars_drag_tracking.json` with `spec.samples` = 1000
           and `spec.threads` fixed (`--threads`, default 2): user + sys CPU of all its threads.
  sweep400 `aga run examples/sweep_window_earth_mars.json` (the 20 x 20 launch window, 400 patch
           cases): user + sys CPU.
  post1000 one `agad` per build (SQLite store in a temporary folder, `--workers` fixed, loopback,
           an ephemeral port), all started before the first round; `POST /v1/jobs` of a sweep of
           1,000 `patch` cases (the base of patch_rosetta_mars.json, `control.bank_deg` from 0 to
           180 deg in 1,000 values). Recorded: the wall time of the POST (request sent to the 202
           read, on a connection opened before the clock starts); the daemon's CPU during it (the
           schedstat of its threads, the workers' left out: they may start on the first cases
           before the 202 is read); the time from the POST to the job's `succeeded` (all cases
           run and the aggregate stored; polled every 10 ms). Only one daemon has work at any
           time: a round waits for its job before the next build's POST.

The patch runs are ~5 ms each, so every round runs them 10 times.

usage: bench/ab_jobs.py --build old OLD/aga OLD/agad --build new NEW/aga NEW/agad
                        [--rounds N] [--post-rounds N] [--threads N] [--workers N]
                        [--only patch,mc1000,sweep400,post1000] [--json OUT.json]
"""
import argparse
import copy
import http.client
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load(examples, name):
    with open(os.path.join(examples, name)) as f:
        return json.load(f)


def cpu_of_run(argv, stdin_bytes=None):
    """Run argv to its end; return (user + sys CPU seconds, wall seconds) of that child alone."""
    t0 = time.perf_counter()
    p = subprocess.Popen(argv, stdin=subprocess.PIPE if stdin_bytes is not None else subprocess.DEVNULL,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    if stdin_bytes is not None:
        p.stdin.write(stdin_bytes)
        p.stdin.close()
    err = p.stderr.read()
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.exit(f"{' '.join(argv)} exited {p.returncode}: {err.decode(errors='replace')[-2000:]}")
    return ru.ru_utime + ru.ru_stime, wall


def thread_cpu(pid):
    """{thread id: CPU seconds so far} of every thread of pid: the first field of each thread's
    schedstat (the time it ran, in ns; proc(5)), finer than the clock ticks of /proc/PID/stat."""
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/schedstat") as f:
                out[tid] = int(f.read().split()[0]) * 1e-9
        except (FileNotFoundError, ProcessLookupError):
            pass  # a thread that ended meanwhile
    return out


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Daemon:
    def __init__(self, name, agad, workers, examples):
        self.name = name
        self.dir = tempfile.mkdtemp(prefix=f"ab-{name}-")
        self.port = free_port()
        self.log = open(os.path.join(self.dir, "agad.log"), "wb")
        self.proc = subprocess.Popen([agad, "--listen", f"127.0.0.1:{self.port}", "--db",
                                      os.path.join(self.dir, "aga.db"), "--workers", str(workers),
                                      "--examples", examples], stdout=self.log, stderr=self.log)
        for _ in range(400):
            try:
                self.conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=120)
                self.request("GET", "/v1/health")
                return
            except OSError:
                time.sleep(0.025)
        sys.exit(f"agad {name} did not answer on port {self.port} (log: {self.log.name})")

    def request(self, method, path, body=None):
        data = json.dumps(body).encode() if body is not None else None
        self.conn.request(method, path, body=data, headers={"Content-Type": "application/json"} if data else {})
        r = self.conn.getresponse()
        return r.status, r.read()

    def post_and_wait(self, job):
        data = json.dumps(job).encode()
        # A fresh connection, opened before the clock starts: the daemon closes idle keep-alive
        # connections (--idle-timeout-s), and another build's round may take longer than that.
        self.conn.close()
        self.conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=120)
        self.conn.connect()
        cpu0 = thread_cpu(self.proc.pid)
        t0 = time.perf_counter()
        self.conn.request("POST", "/v1/jobs", body=data, headers={"Content-Type": "application/json"})
        r = self.conn.getresponse()
        text = r.read()
        t_post = time.perf_counter() - t0
        cpu1 = thread_cpu(self.proc.pid)
        if r.status != 202:
            sys.exit(f"agad {self.name}: POST answered {r.status}: {text[:2000]!r}")
        job_id = json.loads(text)["id"]
        while True:
            status, body = self.request("GET", f"/v1/jobs/{job_id}")
            doc = json.loads(body)
            if doc["status"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.01)
        t_done = time.perf_counter() - t0
        cpu2 = thread_cpu(self.proc.pid)
        # The POST's CPU: every thread but the workers, from before the request to the 202. A
        # worker may start on the first cases before the 202 is read; the workers are the threads
        # that ran the cases (more than 0.1 s of CPU between the 202 and the job's end).
        workers = {t for t in cpu2 if cpu2[t] - cpu1.get(t, 0.0) > 0.1}
        cpu_post = sum(cpu1[t] - cpu0.get(t, 0.0) for t in cpu1 if t not in workers)
        if doc["status"] != "succeeded":
            sys.exit(f"agad {self.name}: job {job_id} {doc['status']}: {doc.get('error')}")
        status, body = self.request("GET", f"/v1/jobs/{job_id}/table")
        rows = json.loads(body)["rows"]
        return t_post, cpu_post, t_done, len(rows), job_id

    def stop(self):
        self.conn.close()
        self.proc.terminate()
        self.proc.wait(timeout=60)
        self.log.close()
        shutil.rmtree(self.dir, ignore_errors=True)


def summary(xs):
    return {"median": statistics.median(xs), "min": min(xs), "max": max(xs), "n": len(xs), "all": xs}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", nargs=3, action="append", metavar=("NAME", "AGA", "AGAD"), required=True)
    ap.add_argument("--rounds", type=int, default=7, help="rounds of the aga runs (patch: 10 runs each)")
    ap.add_argument("--post-rounds", type=int, default=7)
    ap.add_argument("--threads", type=int, default=2, help="spec.threads of the Monte Carlo")
    ap.add_argument("--workers", type=int, default=2, help="agad --workers")
    ap.add_argument("--examples", default=os.path.join(ROOT, "examples"))
    ap.add_argument("--only", default="patch,mc1000,sweep400,post1000")
    ap.add_argument("--json", help="write every sample here")
    a = ap.parse_args()
    if len(a.build) < 2:
        ap.error("give at least two --build")
    builds = a.build
    only = a.only.split(",")

    patch = load(a.examples, "patch_rosetta_mars.json")
    mc = load(a.examples, "montecarlo_mars_drag_tracking.json")
    mc["spec"]["samples"] = 1000
    mc["spec"]["threads"] = a.threads
    sweep = load(a.examples, "sweep_window_earth_mars.json")
    counts = [ax["count"] for ax in sweep["spec"]["axes"]]
    assert counts == [20, 20] and sweep["spec"].get("combine", "grid") == "grid", counts
    base = copy.deepcopy(patch)
    base.pop("name", None)
    post_job = {"type": "sweep", "name": "ab_jobs: 1,000 patch cases",
                "spec": {"base": base,
                         "axes": [{"path": "control.bank_deg", "from": 0.0, "to": 180.0, "count": 1000}],
                         "outputs": ["summary.delta_speed_aga_mps", "summary.exit_reason"]}}

    tmp = tempfile.mkdtemp(prefix="ab-jobs-")
    files = {}
    for key, doc in (("patch", patch), ("mc1000", mc), ("sweep400", sweep)):
        files[key] = os.path.join(tmp, key + ".json")
        with open(files[key], "w") as f:
            json.dump(doc, f)

    results = {name: {} for name, _, _ in builds}
    load0 = os.getloadavg()
    t_start = time.time()

    def order(r):
        return builds if r % 2 == 0 else builds[::-1]

    # Warm the page cache and any lazily loaded state once per build (not recorded).
    for name, aga, _ in builds:
        cpu_of_run([aga, "run", "--quiet", files["patch"]])

    for key, reps in (("patch", 10), ("mc1000", 1), ("sweep400", 1)):
        if key not in only:
            continue
        for r in range(a.rounds):
            for name, aga, _ in order(r):
                for _ in range(reps):
                    cpu, wall = cpu_of_run([aga, "run", "--quiet", files[key]])
                    results[name].setdefault(key + ".cpu_s", []).append(cpu)
                    results[name].setdefault(key + ".wall_s", []).append(wall)
            print(f"# {key} round {r + 1}/{a.rounds} done", file=sys.stderr)

    if "post1000" in only:
        daemons = {name: Daemon(name, agad, a.workers, a.examples) for name, _, agad in builds}
        try:
            for name, d in daemons.items():  # a warm-up job per daemon, not recorded
                d.post_and_wait(post_job)
            for r in range(a.post_rounds):
                for name, _, _ in order(r):
                    t_post, cpu_post, t_done, rows, _ = daemons[name].post_and_wait(post_job)
                    assert rows == 1000, rows
                    res = results[name]
                    res.setdefault("post1000.post_wall_s", []).append(t_post)
                    res.setdefault("post1000.post_cpu_s", []).append(cpu_post)
                    res.setdefault("post1000.done_wall_s", []).append(t_done)
                print(f"# post1000 round {r + 1}/{a.post_rounds} done", file=sys.stderr)
        finally:
            for d in daemons.values():
                d.stop()
    shutil.rmtree(tmp, ignore_errors=True)

    load1 = os.getloadavg()
    out = {"started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t_start)),
           "seconds": round(time.time() - t_start, 1), "nproc": os.cpu_count(),
           "loadavg_start": load0, "loadavg_end": load1, "builds": [b[0] for b in builds],
           "figures": {name: {k: summary(v) for k, v in res.items()} for name, res in results.items()}}
    ref = builds[0][0]
    print(f"# started {out['started']}, {out['seconds']} s, nproc {out['nproc']}, "
          f"load average {load0[0]:.2f} -> {load1[0]:.2f}")
    print("| figure | " + " | ".join(f"{b[0]} median [min, max]" for b in builds) + " | " +
          " | ".join(f"{b[0]}/{ref}" for b in builds[1:]) + " |")
    print("| --- " * (1 + 2 * len(builds) - 1) + "|")
    for key in results[ref]:
        cells = []
        for name, _, _ in builds:
            s = out["figures"][name][key]
            cells.append(f"{s['median']:.4g} [{s['min']:.4g}, {s['max']:.4g}]")
        ratios = [f"{out['figures'][name][key]['median'] / out['figures'][ref][key]['median']:.3f}"
                  for name, _, _ in builds[1:]]
        print(f"| {key} | " + " | ".join(cells) + " | " + " | ".join(ratios) + " |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
