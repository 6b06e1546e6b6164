#!/usr/bin/env python3
"""Throughput of 1, 2 and 3 agad hosts on one PostgreSQL store (docs/scale.md).

Each host runs one worker, pinned with taskset to core (i mod nproc); every run submits JOBS
copies of a CPU-bound example job (a `compare` of the Mars 9 km/s pass by default) and times
from the first submission to the last job finished.

With SWEEP=1 the JOBS runs are the cases of one `sweep` over the example's entry flight-path
angle (-10.8 to -11.2 degrees), submitted once through host 0: the hosts share its tasks
(docs/scale.md, "Fan-out").

usage: [SWEEP=1] bench/scale_throughput.py [AGAD] [JOBS] [EXAMPLE]   (run from the repository root)
"""
import json
import os
import subprocess
import sys
import time
import urllib.request

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
agad = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "build/server/agad")
jobs = int(sys.argv[2]) if len(sys.argv) > 2 else 60
example = sys.argv[3] if len(sys.argv) > 3 else os.path.join(root, "examples/mars_9kms.json")
work = os.path.join(root, "build/scale-bench")
pg = os.path.join(work, "pg")
body = json.load(open(example))
body.pop("name", None)
sweep = os.environ.get("SWEEP") == "1"
if sweep:
    body = {"type": "sweep", "spec": {"base": body, "axes": [
        {"path": "initial_state.flight_path_angle_deg", "from": -10.8, "to": -11.2, "count": jobs}],
        "outputs": ["summary.velocity_bending_deg"]}}


def http(method, url, doc=None):
    data = json.dumps(doc).encode() if doc is not None else None
    req = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


uri = subprocess.run([os.path.join(root, "scripts/pg-local.sh"), "start", pg], check=True, capture_output=True,
                     text=True).stdout.split()[-1]
cores = os.cpu_count()
print(f"# {jobs} {'cases of a sweep of' if sweep else 'x'} {os.path.basename(example)}, one worker per host, host i pinned to core i mod {cores}; "
      f"load average {os.getloadavg()[0]:.1f}")
print("hosts  seconds  jobs/s  speed-up")
base = None
for n in (1, 2, 3):
    subprocess.run(["psql", uri, "-qc", "DO $$ BEGIN IF to_regclass('jobs') IS NOT NULL THEN TRUNCATE jobs CASCADE; END IF; END $$"], check=True, capture_output=True)
    procs = []
    for i in range(n):
        port = 18470 + i
        procs.append(subprocess.Popen(["taskset", "-c", str(i % cores), agad, "--listen", f"127.0.0.1:{port}",
                                       "--db", uri, "--workers", "1", "--host-id", f"bench{i}"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    for i in range(n):
        for _ in range(200):
            try:
                http("GET", f"http://127.0.0.1:{18470 + i}/v1/health")
                break
            except Exception:
                time.sleep(0.05)
    t0 = time.time()
    if sweep:
        ids = [http("POST", "http://127.0.0.1:18470/v1/jobs", body)["id"]]
    else:
        ids = [http("POST", f"http://127.0.0.1:{18470 + k % n}/v1/jobs", body)["id"] for k in range(jobs)]
    while True:
        out = subprocess.run(["psql", uri, "-tAc", "SELECT COUNT(*) FROM jobs WHERE status IN ('queued', 'running')"],
                             check=True, capture_output=True, text=True).stdout.strip()
        if out == "0":
            break
        time.sleep(0.05)
    dt = time.time() - t0
    failed = subprocess.run(["psql", uri, "-tAc", "SELECT COUNT(*) FROM jobs WHERE status <> 'succeeded'"],
                            check=True, capture_output=True, text=True).stdout.strip()
    for p in procs:
        p.terminate()
        p.wait()
    base = base or dt
    print(f"{n:5d}  {dt:7.2f}  {jobs / dt:6.2f}  {base / dt:8.2f}" + ("" if failed == "0" else f"  ({failed} not succeeded)"))
subprocess.run([os.path.join(root, "scripts/pg-local.sh"), "stop", pg], check=True)
