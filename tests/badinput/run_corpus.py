#!/usr/bin/env python3
"""Posts every case of the bad-input corpus (generate.py) to a real agad and checks the answers:
each a 4xx whose error names a field (malformed_* cases: 400 malformed_json), no 5xx, no crash,
the daemon healthy at the end.   run_corpus.py AGAD [CASES_DIR]"""
import glob
import http.client
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    agad = sys.argv[1]
    cases = sorted(glob.glob(os.path.join(sys.argv[2] if len(sys.argv) > 2 else os.path.join(HERE, "cases"), "*.body")))
    if len(cases) < 300:
        print(f"only {len(cases)} cases (at least 300 expected)")
        return 1
    with tempfile.TemporaryDirectory() as d:
        log = open(os.path.join(d, "agad.log"), "w+")
        p = subprocess.Popen([agad, "--listen", "127.0.0.1:0", "--db", os.path.join(d, "a.db"), "--workers", "1"],
                             stdout=log, stderr=subprocess.STDOUT)
        port = None
        for _ in range(200):
            time.sleep(0.05)
            log.seek(0)
            for line in log:
                if '"listening"' in line:
                    port = json.loads(line)["port"]
            if port:
                break
        if not port:
            print("agad did not start")
            p.kill()
            return 1
        failures = []
        statuses = {}
        t0 = time.time()
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        for f in cases:
            name = os.path.basename(f)[:-5]
            body = open(f, "rb").read()
            try:
                conn.request("POST", "/v1/jobs", body=body, headers={"Content-Type": "application/json"})
                r = conn.getresponse()
                status, text = r.status, r.read()
                if r.getheader("Connection", "").lower() == "close":
                    conn.close()
                    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
            except Exception as e:  # noqa: BLE001 - any transport failure is a finding
                conn.close()
                conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
                failures.append(f"{name}: no answer ({e})")
                if p.poll() is not None:
                    failures.append(f"agad exited with {p.returncode} at {name}")
                    break
                continue
            statuses[status] = statuses.get(status, 0) + 1
            try:
                err = json.loads(text).get("error", {})
            except ValueError:
                err = {}
            if status == 202:
                job_id = json.loads(text)["id"]
                conn.request("DELETE", "/v1/jobs/" + job_id)
                conn.getresponse().read()
            if not 400 <= status < 500:
                failures.append(f"{name}: {status} {text[:200]!r}")
            elif name.split("_", 1)[1].startswith("malformed_"):
                if err.get("code") != "malformed_json":
                    failures.append(f"{name}: {status} {err}")
            elif name.endswith("_body"):  # not a JSON object: there is no field to name
                if err.get("code") != "invalid_job":
                    failures.append(f"{name}: {status} {err}")
            elif not err.get("field"):
                failures.append(f"{name}: {status} names no field: {err}")
        elapsed = time.time() - t0
        alive = p.poll() is None
        health = None
        if alive:
            c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
            c.request("GET", "/v1/health")
            health = c.getresponse().status
            p.terminate()
            p.wait(30)
        print(f"{len(cases)} cases in {elapsed:.1f} s; statuses {dict(sorted(statuses.items()))}; "
              f"agad alive {alive}, health {health}")
        for line in failures:
            print("FAIL", line)
        return 1 if failures or not alive or health != 200 else 0


if __name__ == "__main__":
    sys.exit(main())
