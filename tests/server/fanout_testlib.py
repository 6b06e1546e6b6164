"""Helpers of the tests that run fan-out jobs through real agad processes (multihost_test.py,
slurm_test.py): HTTP, waiting, ports, and the sweep and Monte Carlo jobs they run."""
import json
import os
import socket
import time
import urllib.request

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def http(method, url, body=None):
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read() or b"null")


def wait_until(cond, timeout_s, what):
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        if cond():
            return
        time.sleep(0.1)
    raise RuntimeError(what)


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def sweep_job(n, name):
    """n passes of the Mars 9 km/s lift-down skim (examples/mars_long_pass.json) over entry speed
    and flight-path angle. Steps ending on a guidance instant every 1 ms make a case cost about
    0.3 s of CPU, so the sweep is still running when a worker is killed or cut off. (The pass
    flies a constant bank, whose steps would otherwise run free across the instants: 0.01 s a
    case, and a sweep that could end before the test had caught its victims holding cases.)"""
    base = json.load(open(os.path.join(SOURCE, "examples", "mars_long_pass.json")))
    base.pop("name", None)
    base["spec"]["integrator"]["steps"] = "guidance_instants"
    base["spec"]["integrator"]["guidance_interval_s"] = 0.001
    base["spec"]["integrator"]["output_interval_s"] = 50.0
    speeds = 10 if n % 10 == 0 else 1
    return {"type": "sweep", "name": name, "spec": {
        "base": base,
        "axes": [{"path": "initial_state.velocity_mps", "from": 8800.0, "to": 9200.0, "count": speeds},
                 {"path": "initial_state.flight_path_angle_deg", "from": -11.0, "to": -11.6,
                  "count": n // speeds}],
        "outputs": ["summary.exit_reason", "summary.velocity_bending_deg", "summary.max_g_load",
                    "summary.heat_load_j_cm2", "summary.v_inf_out_mps", "summary.function_evaluations"]}}


def montecarlo_job(chunk):
    """A 60-sample Monte Carlo of the drag-tracking pass; with `chunk`, run as chunks of samples."""
    job = json.load(open(os.path.join(SOURCE, "examples", "montecarlo_mars_hold_tracking.json")))
    job.pop("name", None)
    job["spec"].update({"samples": 60, "threads": 1})
    if chunk:
        job["spec"]["chunk_samples"] = chunk
    return job


def verdict(log, failures):
    """Logs each failure (or PASS) and returns the exit status: 1 when any, else 0."""
    for f in failures:
        log("FAIL:", f)
    if not failures:
        log("PASS")
    return 1 if failures else 0
