#!/usr/bin/python3
"""agad --kernels: a job asking for the Sun is served by the loaded SPK, and names it; a missing
kernel or a FIFO stops the start-up at once (exit 2, naming it); a kernel whose Chebyshev
coefficients are NaN fails a Sun-perturbed job with an error naming the file (not a "succeeded"
result with null states)."""
import json, math, os, struct, subprocess, sys, tempfile, time, urllib.error, urllib.request

from agad_process import Agad

agad, job_file, kernel = sys.argv[1:4]


def wait_finished(url, job_id):
    """The job's status document once it is finished (polled for up to ~30 s)."""
    for _ in range(600):
        st = json.load(urllib.request.urlopen(f"{url}/v1/jobs/{job_id}"))
        if st["status"] in ("succeeded", "failed", "cancelled"):
            break
        time.sleep(0.05)
    return st


with tempfile.TemporaryDirectory() as d:
    bad = subprocess.run([agad, "--db", os.path.join(d, "x.db"), "--kernels", os.path.join(d, "missing.bsp")],
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2, bad
    assert "missing.bsp" in bad.stderr, bad.stderr
    # A FIFO: opening it would wait for a writer for ever; refused without blocking.
    fifo = os.path.join(d, "fifo.bsp")
    os.mkfifo(fifo)
    t0 = time.monotonic()
    bad = subprocess.run([agad, "--db", os.path.join(d, "x.db"), "--kernels", fifo],
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2, bad
    assert "fifo.bsp" in bad.stderr, bad.stderr
    assert time.monotonic() - t0 < 10, "a FIFO as --kernels took %.1f s" % (time.monotonic() - t0)
    with Agad(agad, d, "--kernels", kernel) as daemon:
        url = daemon.url
        req = urllib.request.Request(url + "/v1/jobs", data=open(job_file, "rb").read(),
                                     headers={"Content-Type": "application/json"}, method="POST")
        job_id = json.load(urllib.request.urlopen(req))["id"]
        st = wait_finished(url, job_id)
        assert st["status"] == "succeeded", st
        res = json.load(urllib.request.urlopen(f"{url}/v1/jobs/{job_id}/result"))
        assert res["summary"]["ephemeris"] == os.path.basename(kernel), res["summary"]

    # NaN x coefficients in every record of every type 2 segment (SPK Required Reading: a type 2
    # record is MID, RADIUS, then the x, y, z Chebyshev coefficients; the segment ends with INIT,
    # INTLEN, RSIZE, N). The fixture is a little-endian DAF of the old "NAIF/DAF" kind, which has
    # no format string: ND = 2 and NI = 6 read as little-endian integers say so.
    data = bytearray(open(kernel, "rb").read())
    word = lambda addr: struct.unpack_from("<d", data, (addr - 1) * 8)[0]
    nd, ni = struct.unpack_from("<ii", data, 8)
    fward = struct.unpack_from("<i", data, 76)[0]
    assert (nd, ni) == (2, 6), (nd, ni)
    record, corrupted = fward, 0
    while record:
        base = (record - 1) * 1024
        nxt, _, nsum = struct.unpack_from("<ddd", data, base)
        for k in range(int(nsum)):
            at = base + 24 + k * 40
            ints = struct.unpack_from("<6i", data, at + 16)
            seg_type, begin, end = ints[3], ints[4], ints[5]
            if seg_type != 2:
                continue
            rsize, n = int(word(end - 1)), int(word(end))
            for r in range(n):
                struct.pack_into("<d", data, (begin + r * rsize + 2 - 1) * 8, math.nan)
                corrupted += 1
        record = int(nxt)
    assert corrupted > 0
    bad_kernel = os.path.join(d, "nan_coefficients.bsp")
    open(bad_kernel, "wb").write(bytes(data))
    try:
        daemon = Agad(agad, d, "--kernels", bad_kernel)
    except AssertionError:
        daemon = None  # refused at start-up: then it must say why, naming the file
        log = open(os.path.join(d, "agad.log")).read()
        assert "nan_coefficients.bsp" in log, log
    if daemon:
        with daemon:
            req = urllib.request.Request(daemon.url + "/v1/jobs", data=open(job_file, "rb").read(),
                                         headers={"Content-Type": "application/json"}, method="POST")
            try:
                job_id = json.load(urllib.request.urlopen(req))["id"]
            except urllib.error.HTTPError as e:
                # Refused at submission (validation evaluates the ephemeris): a 400 naming the file.
                body = e.read().decode()
                assert e.code == 400, (e.code, body)
                st = json.loads(body)
            else:
                st = wait_finished(daemon.url, job_id)
                assert st["status"] == "failed", st
            message = json.dumps(st.get("error"))
            assert "nan_coefficients.bsp" in message and "corrupt" in message, st
            print("NaN coefficients:", message)
    print("3 passed, 0 failed")
