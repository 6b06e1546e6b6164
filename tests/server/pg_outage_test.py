#!/usr/bin/env python3
"""PostgreSQL stopped and restarted under two agad hosts while clients submit jobs.

An outage of the store is not an internal error (docs/reliability.md, "Store outages"). Checks:
while the database is down every submission and read answers 503 `store_unavailable` with
Retry-After (never 500, never 202), GET /v1/health stays 200 and reports the store unavailable,
GET /v1/ready answers 503; each host logs `store.unavailable` once and `store.recovered` once
for the outage, not once per request; after the restart submissions are accepted again, and every
job ever accepted (202) succeeds with exactly one result. Clients resubmit a refused job with
the same Idempotency-Key, as the Python client does, so a submission cut off in flight is stored
once.

usage: pg_outage_test.py AGAD PG_LOCAL_SH WORKDIR
"""
import json
import os
import shutil
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fanout_testlib import free_port, read_events, start_agad, stop_agad  # noqa: E402

AGAD, PG_LOCAL, WORK = sys.argv[1], sys.argv[2], sys.argv[3]
LEASE_MS, HEARTBEAT_MS = 3000, 300


def log(*a):
    print("pg_outage:", *a, flush=True)


def sh(*cmd, check=True):
    return subprocess.run(list(cmd), check=check, capture_output=True, text=True)


def http(method, url, body=None, headers=None):
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(url, data=data, method=method, headers=dict(headers or {}))
    if data is not None:
        req.add_header("Content-Type", "application/json")
    try:
        with urllib.request.urlopen(req, timeout=15) as r:
            return r.status, json.loads(r.read() or b"null"), dict(r.headers)
    except urllib.error.HTTPError as e:
        raw = e.read()
        try:
            doc = json.loads(raw)
        except ValueError:
            doc = raw.decode(errors="replace")
        return e.code, doc, dict(e.headers)


class Host:
    def __init__(self, i, uri):
        self.i = i
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = os.path.join(WORK, f"agad{i}.log")
        cmd = [AGAD, "--listen", f"127.0.0.1:{self.port}", "--db", uri, "--workers", "2", "--host-id",
               f"host{i}", "--lease-ms", str(LEASE_MS), "--heartbeat-ms", str(HEARTBEAT_MS)]
        self.proc = start_agad(cmd, self.url, self.log_path, f"host{i}")

    def events(self, name):
        return read_events(self.log_path, name)

    def stop(self):
        stop_agad(self.proc)


class Submitter(threading.Thread):
    """Submits short jobs round-robin to the hosts until told to stop; a job refused with 503 is
    sent again with the same Idempotency-Key. Records every status it got."""

    def __init__(self, k, hosts, failures):
        super().__init__(daemon=True)
        self.k, self.hosts, self.failures = k, hosts, failures
        self.accepted = {}       # idempotency key -> job id
        self.statuses = {}       # HTTP status -> count
        self.refused_codes = set()
        self.stop = threading.Event()

    def run(self):
        n = 0
        while not self.stop.is_set():
            key = f"outage-{self.k}-{n}"
            job = {"type": "sleep", "name": key, "spec": {"seconds": 0.05}}
            while not self.stop.is_set():
                host = self.hosts[n % len(self.hosts)]
                try:
                    status, doc, headers = http("POST", host.url + "/v1/jobs", job, {"Idempotency-Key": key})
                except Exception as e:  # a refused connection would be a crash: agad must keep serving
                    self.failures.append(f"submission to host{host.i} raised {e!r}")
                    return
                self.statuses[status] = self.statuses.get(status, 0) + 1
                if status in (200, 202):
                    self.accepted[key] = doc["id"]
                    break
                if status == 503:
                    self.refused_codes.add(doc["error"]["code"])
                    if not headers.get("Retry-After"):
                        self.failures.append("a 503 without Retry-After")
                    time.sleep(0.2)
                    continue
                self.failures.append(f"submission answered {status}: {doc}")
                return
            n += 1
            time.sleep(0.02)


def main():
    shutil.rmtree(WORK, ignore_errors=True)
    os.makedirs(WORK)
    pg_dir = os.path.join(WORK, "pg")
    uri = sh(PG_LOCAL, "start", pg_dir).stdout.strip().splitlines()[-1]
    hosts, failures = [], []
    try:
        hosts = [Host(0, uri), Host(1, uri)]
        submitters = [Submitter(k, hosts, failures) for k in range(2)]
        for s in submitters:
            s.start()
        time.sleep(2.0)
        log("stopping PostgreSQL under load")
        sh(PG_LOCAL, "stop", pg_dir)
        time.sleep(1.5)  # several heartbeats
        for h in hosts:
            status, doc, headers = http("POST", h.url + "/v1/jobs", {"type": "sleep", "spec": {"seconds": 0}})
            if status != 503 or doc.get("error", {}).get("code") != "store_unavailable":
                failures.append(f"host{h.i}: a submission during the outage answered {status} {doc}")
            elif headers.get("Retry-After") is None:
                failures.append(f"host{h.i}: 503 without Retry-After")
            status, doc, _ = http("GET", h.url + "/v1/jobs?limit=5")
            if status != 503:
                failures.append(f"host{h.i}: a read during the outage answered {status}")
            status, doc, _ = http("GET", h.url + "/v1/health")
            if status != 200 or doc.get("store", {}).get("status") != "unavailable":
                failures.append(f"host{h.i}: /v1/health during the outage: {status} {doc}")
            status, doc, _ = http("GET", h.url + "/v1/ready")
            if status != 503 or doc.get("status") != "store_unavailable":
                failures.append(f"host{h.i}: /v1/ready during the outage: {status} {doc}")
            else:
                log(f"host{h.i} ready during the outage:", doc)
        time.sleep(1.0)
        log("restarting PostgreSQL")
        sh(PG_LOCAL, "start", pg_dir)
        t0 = time.time()
        ready_after = {}
        while time.time() - t0 < 30 and len(ready_after) < len(hosts):
            for h in hosts:
                if h.i not in ready_after and http("GET", h.url + "/v1/ready")[0] == 200:
                    ready_after[h.i] = time.time() - t0
            time.sleep(0.1)
        log("ready again after (s):", ready_after)
        if len(ready_after) < len(hosts):
            failures.append("a host did not report ready within 30 s of the restart")
        time.sleep(2.0)  # submissions go on after the outage
        for s in submitters:
            s.stop.set()
        for s in submitters:
            s.join(30)
        accepted = {}
        for s in submitters:
            accepted.update(s.accepted)
            log(f"submitter {s.k}: statuses {s.statuses}, refused with {sorted(s.refused_codes)}")
            if 500 in s.statuses:
                failures.append(f"submitter {s.k} got 500s")
            if s.refused_codes - {"store_unavailable"}:
                failures.append(f"refused with {s.refused_codes}")
        if not any(503 in s.statuses for s in submitters):
            failures.append("no submission met the outage (the test did not test it)")
        # Every accepted job finishes once: succeeded, one result row, whatever host ran it.
        deadline = time.time() + 60
        ids = set(accepted.values())
        pending = set(ids)
        while pending and time.time() < deadline:
            for i in list(pending):
                status, doc, _ = http("GET", hosts[0].url + "/v1/jobs/" + i)
                if status == 200 and doc["status"] in ("succeeded", "failed", "cancelled"):
                    pending.discard(i)
                    if doc["status"] != "succeeded":
                        failures.append(f"job {i} ended {doc['status']}: {doc.get('error')}")
            time.sleep(0.2)
        if pending:
            failures.append(f"{len(pending)} accepted jobs did not finish within 60 s")
        rows = sh("psql", uri, "-tA", "-c", "SELECT job_id, COUNT(*) FROM results GROUP BY job_id").stdout.split()
        per_job = {r.split("|")[0]: int(r.split("|")[1]) for r in rows if "|" in r}
        twice = [i for i in ids if per_job.get(i, 0) != 1]
        if twice:
            failures.append(f"{len(twice)} accepted jobs do not have exactly one result row")
        stored = int(sh("psql", uri, "-tA", "-c", "SELECT COUNT(*) FROM jobs").stdout.strip())
        if stored != len(ids):
            failures.append(f"the store holds {stored} jobs for {len(ids)} accepted (a refused one was stored?)")
        log(f"{len(ids)} jobs accepted, all succeeded once" if not twice and not pending else "jobs checked")
        for h in hosts:
            down, up = h.events("store.unavailable"), h.events("store.recovered")
            internal = h.events("http.internal_error")
            log(f"host{h.i}: store.unavailable x{len(down)}, store.recovered x{len(up)}",
                up[0] if up else "")
            if len(down) != 1 or len(up) != 1:
                failures.append(f"host{h.i} logged the outage {len(down)} times and the recovery {len(up)} times")
            if internal:
                failures.append(f"host{h.i} logged internal errors: {internal[:2]}")
            if h.proc.poll() is not None:
                failures.append(f"host{h.i} exited")
    finally:
        for h in hosts:
            h.stop()
        sh(PG_LOCAL, "destroy", pg_dir, check=False)
    for f in failures:
        log("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
