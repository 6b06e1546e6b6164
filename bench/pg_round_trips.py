#!/usr/bin/env python3
"""PostgreSQL round trips of agad's store per job, counted from the server's statement log.

For each build given as `--build NAME AGAD`: a throwaway cluster (scripts/pg-local.sh, with
`log_statement = all`), one agad on it (`--workers 1`, loopback), then two jobs one after the
other, each submitted only once the previous one is finished:

  simulate   examples/mars_9kms.json (one task)
  sweep10    a sweep of 10 `simulate` cases of the same job (entry flight-path angle)

Every line the server logs as `statement:` or `execute ...:` is one request from libpq and one
round trip (a simple query of several statements, such as "BEGIN; SET LOCAL ...", is one line
and one round trip). The statements are counted from the POST to the job's `succeeded`, per
backend session and per transaction; the worker's idle polls (once a second) and heartbeats fall
in that window too, so the figures are per job, everything the store did meanwhile included, not
per store function. The job's status is polled with psql (its statements are left out), and the
statements are grouped into operations (a transaction, or one statement outside one) named by
what they do: submit, claim (the look for work and the transaction that takes it), finish_task,
finish (the job's status and result), read. With `--dump` the statements are printed in order.

With `--strace`, agad runs under strace and each job's figures also count `network_round_trips`:
the messages libpq sent to the server (send(2) calls on its sockets) in the same window. Several
statements sent together (libpq's pipeline mode: a transaction's BEGIN with its first statement)
are one round trip there and one log line each here.

usage: bench/pg_round_trips.py --build old OLD/agad --build new NEW/agad [--dump] [--strace]
"""
import argparse
import collections
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PG = os.path.join(ROOT, "scripts/pg-local.sh")
LINE = re.compile(r"^\S+ \S+ \S+ \[(\d+)\] LOG:  (?:statement|execute [^:]*): (.*)$")


def http(method, url, doc=None):
    data = json.dumps(doc).encode() if doc is not None else None
    req = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=60) as r:
        return json.loads(r.read())


POLL_MARK = "/* pg_round_trips poll */"
# The worker's look for the next job or task (its claim starts with it).
CLAIM = "SELECT (SELECT seq FROM jobs WHERE status = 'queued'"


def poll(uri, job_id):
    # Polled through psql, marked, so that the poll's statements can be left out of the count
    # (a GET /v1/jobs/{id} would add the daemon's own reads to the job's figure).
    return subprocess.run(["psql", uri, "-tAc", f"SELECT status FROM jobs WHERE id = '{job_id}' {POLL_MARK}"],
                          check=True, capture_output=True, text=True).stdout.strip()


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def statements(log, start, end):
    """The statements logged between byte offsets start and end: [(pid, text)]."""
    with open(log, "rb") as f:
        f.seek(start)
        text = f.read(end - start).decode(errors="replace")
    out = []
    for line in text.splitlines():
        m = LINE.match(line)
        if m:
            out.append((m.group(1), m.group(2)))
        elif out and line.startswith(("\t", " ")):  # a statement's continuation line
            out[-1] = (out[-1][0], out[-1][1] + " " + line.strip())
    return out


def label(sql):
    s = " ".join(sql.split())
    m = re.match(r"(?i)(WITH\s+\w+\s+AS\s+\(\s*)?(SELECT|INSERT INTO|UPDATE|DELETE FROM|BEGIN|COMMIT|ROLLBACK|SET)\b\s*(\S+)?", s)
    if not m:
        return s[:40]
    verb = m.group(2).upper()
    if verb in ("BEGIN", "COMMIT", "ROLLBACK", "SET"):
        return s[:40]
    table = m.group(3) or ""
    if verb == "SELECT":
        f = re.search(r"(?i)\bFROM\s+(\w+)", s)
        table = f.group(1) if f else table
    return f"{verb} {table}".strip()


def sends_between(trace, pg_port, t0, t1):
    """libpq's send(2) calls to the server between two epoch times, from `strace -ttt -yy`."""
    n = 0
    mark = f"->127.0.0.1:{pg_port}]"
    for line in open(trace, errors="replace"):
        parts = line.split(None, 2)
        if len(parts) < 3 or mark not in parts[2] or not parts[2].startswith("sendto("):
            continue
        if t0 <= float(parts[1]) <= t1:
            n += 1
    return n


def run_build(name, agad, dump, use_strace=False):
    work = tempfile.mkdtemp(prefix=f"pgrt-{name}-")
    os.chmod(work, 0o755)
    uri = subprocess.run([PG, "start", os.path.join(work, "pg")], check=True, capture_output=True,
                         text=True).stdout.split()[-1]
    pgdir = os.path.join(work, "pg")
    datadir = open(os.path.join(pgdir, "datadir")).read().strip() if os.path.exists(
        os.path.join(pgdir, "datadir")) else os.path.join(pgdir, "data")
    log = os.path.join(os.path.dirname(datadir), "server.log")
    subprocess.run(["psql", uri, "-qc", "ALTER SYSTEM SET log_statement = 'all'"], check=True)
    subprocess.run(["psql", uri, "-qtAc", "SELECT pg_reload_conf()"], check=True, capture_output=True)
    port = free_port()
    agad_log = open(os.path.join(work, "agad.log"), "wb")
    trace = os.path.join(work, "strace.txt")
    # -D: the tracer is a detached grandchild, so the process started here is agad itself.
    prefix = ["strace", "-D", "-f", "-qq", "-ttt", "-yy", "-e", "trace=sendto", "-o", trace] if use_strace else []
    pg_port = int(uri.rsplit(":", 1)[1].split("/")[0])
    proc = subprocess.Popen(prefix + [agad, "--listen", f"127.0.0.1:{port}", "--db", uri, "--workers", "1"],
                            stdout=agad_log, stderr=agad_log)
    url = f"http://127.0.0.1:{port}"
    for _ in range(400):
        try:
            http("GET", url + "/v1/health")
            break
        except OSError:
            time.sleep(0.025)
    time.sleep(1.5)  # start-up statements (migrations, recovery) are not counted
    sim = json.load(open(os.path.join(ROOT, "examples/mars_9kms.json")))
    sim.pop("name", None)
    jobs = {"simulate": sim,
            "sweep10": {"type": "sweep", "spec": {"base": sim, "axes": [
                {"path": "initial_state.flight_path_angle_deg", "from": -10.8, "to": -11.2, "count": 10}],
                "outputs": ["summary.velocity_bending_deg"]}}}
    counts = {}
    try:
        for key, job in jobs.items():
            start = os.path.getsize(log)
            t0 = time.perf_counter()
            e0 = time.time()
            job_id = http("POST", url + "/v1/jobs", job)["id"]
            while poll(uri, job_id) not in ("succeeded", "failed", "cancelled"):
                time.sleep(0.02)
            wall = time.perf_counter() - t0
            e1 = time.time()
            time.sleep(0.3)  # let the log catch up
            st = [(p, s) for p, s in statements(log, start, os.path.getsize(log)) if POLL_MARK not in s]
            by_label = collections.Counter(label(s) for _, s in st)
            tx = sum(1 for _, s in st if s.strip().upper().startswith("BEGIN"))
            counts[key] = {"round_trips": len(st), "transactions": tx, "sessions": len({p for p, _ in st}),
                           "wall_s": round(wall, 3), "by_operation": operations([x for _, x in st]),
                           "by_statement": dict(by_label.most_common())}
            if use_strace:
                counts[key]["network_round_trips"] = sends_between(trace, pg_port, e0, e1)
            if dump:
                print(f"## {name} {key}")
                for p, s in st:
                    print(f"[{p}] {' '.join(s.split())[:160]}")
    finally:
        proc.terminate()
        proc.wait(timeout=60)
        agad_log.close()
        subprocess.run([PG, "destroy", pgdir], check=False)
        shutil.rmtree(work, ignore_errors=True)
    return counts


def operations(st):
    """Splits the statements into operations: a transaction (BEGIN ... COMMIT/ROLLBACK) or one
    statement outside a transaction; names each by what it does."""
    ops, cur = [], None
    for s in st:
        u = s.strip().upper()
        if cur is not None:
            cur.append(s)
            if u.startswith(("COMMIT", "ROLLBACK")):
                ops.append(cur)
                cur = None
        elif u.startswith("BEGIN"):
            cur = [s]
        else:
            ops.append([s])
    if cur:
        ops.append(cur)
    named = []
    for i, op in enumerate(ops):
        text = " ".join(op)
        if "INSERT INTO jobs" in text:
            name = "submit"
        elif CLAIM in text:
            nxt = ops[i + 1] if i + 1 < len(ops) else []
            name = "claim" if "SET status = 'running'" in " ".join(nxt) else "claim (nothing queued)"
        elif "SET status = 'running'" in text and named and named[-1][0] == "claim":
            named[-1] = ("claim", named[-1][1] + len(op))
            continue
        elif "lease_expires_at <" in text:
            name = "expire (periodic)"
        elif "UPDATE tasks SET status = $1, finished_at" in text:
            name = "finish_task"
        elif "INSERT INTO results" in text:
            name = "finish (job and result)"
        elif len(op) == 1 and op[0].lstrip().upper().startswith("SELECT"):
            name = "read"
        else:
            name = "other: " + label(op[1] if len(op) > 1 else op[0])
        named.append((name, len(op)))
    out = {}
    for name, n in named:
        e = out.setdefault(name, {"operations": 0, "round_trips": 0})
        e["operations"] += 1
        e["round_trips"] += n
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", nargs=2, action="append", metavar=("NAME", "AGAD"), required=True)
    ap.add_argument("--dump", action="store_true")
    ap.add_argument("--strace", action="store_true", help="also count libpq's sends (strace)")
    a = ap.parse_args()
    result = {name: run_build(name, agad, a.dump, a.strace) for name, agad in a.build}
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
