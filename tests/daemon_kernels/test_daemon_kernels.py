#!/usr/bin/python3
"""agad --kernels: a job asking for the Sun is served by the loaded SPK, and names it."""
import json, os, re, subprocess, sys, tempfile, time, urllib.request

agad, job_file, kernel = sys.argv[1:4]
with tempfile.TemporaryDirectory() as d:
    bad = subprocess.run([agad, "--db", os.path.join(d, "x.db"), "--kernels", os.path.join(d, "missing.bsp")],
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2, bad
    assert "missing.bsp" in bad.stderr, bad.stderr
    log = open(os.path.join(d, "log"), "w+")
    p = subprocess.Popen([agad, "--listen", "127.0.0.1:0", "--db", os.path.join(d, "a.db"), "--kernels", kernel],
                         stderr=log, stdout=log)
    try:
        port = None
        for _ in range(100):
            log.seek(0)
            m = re.search(r'"port":(\d+)', log.read())
            if m:
                port = int(m.group(1))
                break
            time.sleep(0.05)
        assert port, "agad did not report its port"
        url = f"http://127.0.0.1:{port}"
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
    finally:
        p.terminate()
        p.wait(timeout=30)
