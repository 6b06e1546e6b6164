#!/usr/bin/python3
"""agad --kernels: a job asking for the Sun is served by the loaded SPK, and names it."""
import json, os, subprocess, sys, tempfile, time, urllib.request

from agad_process import Agad

agad, job_file, kernel = sys.argv[1:4]
with tempfile.TemporaryDirectory() as d:
    bad = subprocess.run([agad, "--db", os.path.join(d, "x.db"), "--kernels", os.path.join(d, "missing.bsp")],
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2, bad
    assert "missing.bsp" in bad.stderr, bad.stderr
    with Agad(agad, d, "--kernels", kernel) as daemon:
        url = daemon.url
        req = urllib.request.Request(url + "/v1/jobs", data=open(job_file, "rb").read(),
                                     headers={"Content-Type": "application/json"}, method="POST")
        job_id = json.load(urllib.request.urlopen(req))["id"]
        for _ in range(600):
            st = json.load(urllib.request.urlopen(f"{url}/v1/jobs/{job_id}"))
            if st["status"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.05)
        assert st["status"] == "succeeded", st
        res = json.load(urllib.request.urlopen(f"{url}/v1/jobs/{job_id}/result"))
        assert res["summary"]["ephemeris"] == os.path.basename(kernel), res["summary"]
        print("1 passed, 0 failed")
