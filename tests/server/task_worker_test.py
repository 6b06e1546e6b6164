#!/usr/bin/env python3
"""`aga task` on a SQLite store, with no agad running (docs/api.md, "`aga` — the command line").

A sweep is stored by agad and left queued (agad's one worker busy, then agad stopped); `aga task
--job ID` runs one case and exits 0, `aga task --job ID --until-empty` the rest and the job's
table, which equals value for value the table of the same sweep run by agad itself. Also: an
unknown job exits 2, a store that cannot be reached exits 1 with the store's message, and a SQLite
file agad holds is refused (exit 1, naming the lock).

usage: task_worker_test.py AGAD AGA WORKDIR
"""
import os
import shutil
import sqlite3
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fanout_testlib import free_port, http, sweep_job, wait_until, verdict  # noqa: E402

AGAD, AGA, WORK = sys.argv[1:4]
N = 10


def log(*a):
    print("task-worker:", *a, flush=True)


class Agad:
    def __init__(self, db):
        self.url = f"http://127.0.0.1:{free_port()}"
        self.proc = subprocess.Popen([AGAD, "--listen", self.url[7:], "--db", db, "--workers", "1"],
                                     stdout=subprocess.DEVNULL, stderr=open(os.path.join(WORK, "agad.log"), "a"))
        wait_until(self.up, 30, "agad did not start")

    def up(self):
        try:
            return http("GET", self.url + "/v1/health")["status"] == "ok"
        except Exception:
            return False

    def stop(self):
        self.proc.terminate()
        self.proc.wait(30)


def aga_task(*args):
    r = subprocess.run([AGA, "task"] + list(args), capture_output=True, text=True, timeout=300)
    return r.returncode, r.stderr


def main():
    shutil.rmtree(WORK, ignore_errors=True)
    os.makedirs(WORK)
    db = os.path.join(WORK, "aga.db")
    failures = []

    # A sweep left queued: the only worker is busy with a long job when agad stops.
    a = Agad(db)
    busy = http("POST", a.url + "/v1/jobs", {"type": "sleep", "spec": {"seconds": 60}})["id"]
    wait_until(lambda: http("GET", a.url + f"/v1/jobs/{busy}")["status"] == "running", 30, "busy job did not run")
    sweep = sweep_job(N, "task-worker")
    sweep_id = http("POST", a.url + "/v1/jobs", sweep)["id"]
    rc, err = aga_task("--db", db, "--job", sweep_id)
    log(f"aga task while agad holds the file: exit {rc}: {err.strip()}")
    if rc != 1 or "lock" not in err:
        failures.append(f"aga task on a file agad holds: exit {rc}, {err!r}")
    a.stop()

    rc, err = aga_task("--db", db, "--job", "0" * 32)
    log(f"unknown job: exit {rc}: {err.strip()}")
    if rc != 2 or "no job" not in err:
        failures.append(f"an unknown job: exit {rc}, {err!r}")
    rc, err = aga_task("--db", "postgresql://aga@127.0.0.1:1/none?connect_timeout=2", "--job", sweep_id)
    # stderr: the store's log line of the outage (JSON), then the message for the user.
    said = [line for line in err.splitlines() if line.startswith("aga task: ")]
    log(f"unreachable store: exit {rc}: {said}")
    if rc != 1 or not said or "PostgreSQL" not in said[0]:
        failures.append(f"an unreachable store: exit {rc}, {err!r}")

    rc, err = aga_task("--db", db, "--job", sweep_id)
    if rc != 0:
        failures.append(f"aga task (one task): exit {rc}, {err!r}")
    with sqlite3.connect(db) as c:
        done = c.execute("SELECT COUNT(*) FROM tasks WHERE job_id = ? AND status = 'succeeded'",
                         (sweep_id,)).fetchone()[0]
    log(f"aga task without --until-empty: {done} case(s) done")
    if done != 1:
        failures.append(f"aga task without --until-empty ran {done} cases, not 1")
    rc, err = aga_task("--db", db, "--job", sweep_id, "--until-empty")
    if rc != 0:
        failures.append(f"aga task --until-empty: exit {rc}, {err!r}")

    # agad again: the sweep is done, and equals the same sweep run by agad's own worker.
    a = Agad(db)
    try:
        http("DELETE", a.url + f"/v1/jobs/{busy}")  # frees the worker for the sweep run again below
        doc = http("GET", a.url + f"/v1/jobs/{sweep_id}")
        log(f"sweep after aga task: {doc['status']}, executor {doc['executor']}")
        if doc["status"] != "succeeded":
            failures.append(f"the sweep run by aga task is {doc['status']}: {doc['error']}")
        else:
            by_task = http("GET", a.url + f"/v1/jobs/{sweep_id}/table")
            again = http("POST", a.url + "/v1/jobs", sweep)["id"]
            wait_until(lambda: http("GET", a.url + f"/v1/jobs/{again}")["status"] == "succeeded", 300,
                       "the sweep on agad did not succeed")
            by_agad = http("GET", a.url + f"/v1/jobs/{again}/table")
            log(f"table by aga task vs by agad: {'equal' if by_task == by_agad else 'DIFFERENT'} "
                f"({len(by_task['rows'])} rows)")
            if by_task != by_agad or len(by_task["rows"]) != N:
                failures.append("the table made by aga task differs from agad's")
    finally:
        a.stop()
    return verdict(log, failures)


if __name__ == "__main__":
    sys.exit(main())
