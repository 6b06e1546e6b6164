#!/usr/bin/env python3
"""agad --executor slurm on a real one-node Slurm (scripts/slurm-local.sh) and PostgreSQL.

Checks (docs/scale.md, "Slurm"):
- a 200-case sweep and a chunked Monte Carlo run as Slurm job arrays whose elements are `aga task`
  processes: every case succeeds exactly once as recorded (the attempt the store holds is the one
  element process whose log says it stored the case; none stored twice, none lost), one element
  cancelled with scancel and another element's process killed with SIGKILL mid-case, each of their
  cases run again once by another element; the sweep's table and the Monte Carlo's result equal,
  value for value, the same jobs on one agad with SQLite;
- GET /v1/jobs/{id} shows executor {"kind": "slurm", "slurm_job_id"};
- DELETE of a running job cancels its array: nothing of it left in squeue within 5 s;
- an unknown partition and a missing sbatch fail the job with Slurm's (or the system's) answer,
  and agad answers /v1/health after it.

usage: slurm_test.py AGAD AGA PG_URI_FILE SLURM_DIR WORKDIR
"""
import glob
import os
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fanout_testlib import (free_port, http, montecarlo_job, read_events, start_agad, stop_agad,  # noqa: E402
                            sweep_job, verdict, wait_until)

AGAD, AGA, PG_URI_FILE, SLURM_DIR, WORK = sys.argv[1:6]
N_TASKS = int(os.environ.get("AGA_SLURM_TASKS", "200"))
LEASE_MS, HEARTBEAT_MS = 3000, 500
TAG = str(os.getpid())
SLURM_ENV = dict(os.environ, SLURM_CONF=os.path.join(SLURM_DIR, "slurm.conf"))


def log(*a):
    print("slurm-test:", *a, flush=True)


def sh(*cmd, check=True, env=SLURM_ENV):
    return subprocess.run(list(cmd), check=check, capture_output=True, text=True, env=env)












def probe(url):
    try:
        return http("GET", url + "/v1/health")["status"] == "ok"
    except Exception:
        return False


class Agad:
    """One agad on loopback with its log in the work folder (started and stopped by the shared
    helpers, so a daemon that exits at start names its log's end)."""

    def __init__(self, name, args, env=SLURM_ENV):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log_path = os.path.join(WORK, f"{name}.log")
        self.proc = start_agad([AGAD, "--listen", f"127.0.0.1:{self.port}", "--workers", "1"] + args, self.url,
                               self.log_path, what=name, env=env)

    def events(self):
        return read_events(self.log_path)

    def stop(self):
        stop_agad(self.proc)


def psql(uri, sql):
    return sh("psql", uri, "-tAF", "|", "-c", sql).stdout.strip()


def finished(url, job_id):
    return http("GET", url + f"/v1/jobs/{job_id}")["status"] in ("succeeded", "failed", "cancelled")


def squeue(slurm_id):
    return sh("squeue", "-h", "-r", "-j", slurm_id, "-o", "%i %t", check=False).stdout.split("\n")


def single_host_results(jobs):
    """The jobs on one agad with its SQLite file: the result document of each."""
    work = os.path.join(WORK, "single")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    a = Agad("single", ["--db", os.path.join(work, "aga.db"), "--workers", "2"])
    try:
        ids = [http("POST", a.url + "/v1/jobs", job)["id"] for job in jobs]
        out = []
        for job_id in ids:
            wait_until(lambda: finished(a.url, job_id), 600, "a single-host job did not finish")
            out.append(http("GET", a.url + f"/v1/jobs/{job_id}/result"))
        return out
    finally:
        a.stop()


def element_logs(slurm_ids):
    """{host_id: events} of every array element of the Slurm jobs (their --output files)."""
    out = {}
    for path in [p for i in slurm_ids for p in glob.glob(os.path.join(WORK, "elements", f"{i}_*.out"))]:
        events = read_events(path)
        for e in events:
            if e.get("event") == "task_worker.started":
                out[e["host_id"]] = events
                break
    return out


def exactly_once(uri, job_id, slurm_ids, n, failures, what):
    """Every case succeeded with a result, stored once, by the attempt and process the store
    records. Returns {idx: (attempt, host_id)} and the element logs."""
    rows = psql(uri, f"SELECT idx, status, attempt, host_id, result IS NOT NULL FROM tasks "
                     f"WHERE job_id = '{job_id}' ORDER BY idx").splitlines()
    final = {}
    for row in rows:
        idx, st, attempt, hid, has_result = row.split("|")
        final[int(idx)] = (st, int(attempt), hid, has_result == "t")
    logs = element_logs(slurm_ids)
    succeeded = {}
    for hid, events in logs.items():
        for e in events:
            if e.get("id") == job_id and e.get("event") == "task.succeeded":
                succeeded.setdefault(e["task"], []).append((hid, e["attempt"]))
    ok = sum(1 for v in final.values() if v[0] == "succeeded" and v[3])
    once = sum(1 for idx, v in final.items() if succeeded.get(idx) == [(v[2], v[1])])
    twice = sum(1 for evs in succeeded.values() if len(evs) > 1)
    results = int(psql(uri, f"SELECT COUNT(*) FROM results WHERE job_id = '{job_id}'"))
    status = psql(uri, f"SELECT status FROM jobs WHERE id = '{job_id}'")
    log(f"{what}: {status}; cases {len(final)}, succeeded with a result {ok}/{n}, stored exactly once by "
        f"the recorded attempt {once}, stored twice {twice}; {len(logs)} element processes")
    if status != "succeeded" or results != 1:
        failures.append(f"{what} is {status} with {results} result rows")
    if len(final) != n or ok != n:
        failures.append(f"{what}: {n - ok} cases did not succeed with a result")
    if once != n or twice:
        failures.append(f"{what}: {n - once} cases not stored exactly once by their recorded attempt "
                        f"({twice} stored twice)")
    return final, logs


def main():
    shutil.rmtree(WORK, ignore_errors=True)
    os.makedirs(os.path.join(WORK, "elements"))
    base_uri = open(PG_URI_FILE).read().strip()
    db = f"aga_slurm_{TAG}"
    psql(base_uri, f"CREATE DATABASE {db}")
    uri = base_uri.rsplit("/", 1)[0] + "/" + db
    bad_db = f"aga_slurm_bad_{TAG}"
    psql(base_uri, f"CREATE DATABASE {bad_db}")
    bad_uri = base_uri.rsplit("/", 1)[0] + "/" + bad_db
    failures = []
    agads = []
    t_start = time.time()
    sweep_table = mc_doc = None
    try:
        out = sh("sinfo", "-h", "-o", "%P %a %D %t")
        log("sinfo:", out.stdout.strip())
        common = ["--db", uri, "--executor", "slurm", "--slurm-aga", AGA, "--slurm-partition", "debug",
                  "--slurm-max-parallel", "2", "--slurm-time", "10",
                  "--slurm-extra", f"--output={WORK}/elements/%A_%a.out",
                  "--lease-ms", str(LEASE_MS), "--heartbeat-ms", str(HEARTBEAT_MS)]
        a = Agad("agad", common)
        agads.append(a)

        # ---- the 200-case sweep, with one element scancelled and one SIGKILLed mid-case ----
        sweep = sweep_job(N_TASKS, "slurm")
        t0 = time.time()
        sweep_id = http("POST", a.url + "/v1/jobs", sweep)["id"]
        wait_until(lambda: http("GET", a.url + f"/v1/jobs/{sweep_id}")["executor"].get("slurm_job_id"), 30,
                   "the sweep was not handed to Slurm")
        doc = http("GET", a.url + f"/v1/jobs/{sweep_id}")
        slurm_id = doc["executor"]["slurm_job_id"]
        log(f"sweep {sweep_id}: executor {doc['executor']}")
        if doc["executor"]["kind"] != "slurm":
            failures.append(f"the sweep's executor is {doc['executor']}")

        def running_tasks():
            rows = psql(uri, f"SELECT idx, attempt, host_id FROM tasks WHERE job_id = '{sweep_id}' "
                             "AND status = 'running'").splitlines()
            return [(int(i), int(att), h) for i, att, h in (r.split("|") for r in rows)]

        def done_tasks():
            return int(psql(uri, f"SELECT COUNT(*) FROM tasks WHERE job_id = '{sweep_id}' AND "
                                 "status IN ('succeeded', 'failed')"))

        def element_of(host_id):
            """The array element (JOBID_N) whose log names host_id."""
            for path in glob.glob(os.path.join(WORK, "elements", f"{slurm_id}_*.out")):
                for e in read_events(path):
                    if e.get("event") == "task_worker.started" and e.get("host_id") == host_id:
                        return os.path.basename(path)[:-4]
            return None

        wait_until(lambda: done_tasks() >= 10 and len(running_tasks()) >= 2, 120,
                   "the sweep never ran cases on two elements")
        # scancel of the element holding one case: SIGTERM, its case re-queued (the attempt not
        # counted) and taken by another element.
        _, _, host_c = running_tasks()[0]
        elem_c = element_of(host_c)
        sh("scancel", elem_c)
        # The case it held when the signal came: the one its log says it gave back.
        def given_back():
            path = os.path.join(WORK, "elements", elem_c + ".out")
            return [(e["task"], e["attempt"]) for e in read_events(path) if e.get("event") == "task.requeued"
                    and e.get("id") == sweep_id]
        wait_until(lambda: given_back(), 30, f"the scancelled element {elem_c} gave no case back")
        idx_c, att_c = given_back()[0]
        log(f"scancelled element {elem_c} ({host_c}): it gave back case {idx_c} attempt {att_c} "
            f"({done_tasks()}/{N_TASKS} cases done)")
        # SIGKILL of another element's process mid-case: no goodbye, the lease lapses and the case
        # is re-run with its attempt counted.
        # Once the given-back case is stored again (so that the kill below cannot hit it too),
        # another element is caught mid-case.
        wait_until(lambda: psql(uri, f"SELECT status FROM tasks WHERE job_id = '{sweep_id}' AND idx = {idx_c}")
                   == "succeeded", 60, f"the given-back case {idx_c} was not run again")
        wait_until(lambda: any(h != host_c and i != idx_c for i, _, h in running_tasks()), 60,
                   "no other element holds a case")
        _, _, host_k = next(t for t in running_tasks() if t[2] != host_c and t[0] != idx_c)
        pid_k = int(host_k.rsplit("-", 1)[1])
        os.kill(pid_k, signal.SIGKILL)
        # The case it held when it died (its lease has not lapsed yet).
        held = [(i, att) for i, att, h in running_tasks() if h == host_k]
        if not held:
            raise RuntimeError(f"{host_k} held no case when it was killed")
        idx_k, att_k = held[0]
        log(f"SIGKILLed {host_k} running case {idx_k} attempt {att_k} ({done_tasks()}/{N_TASKS} cases done)")

        wait_until(lambda: finished(a.url, sweep_id), 600, "the sweep did not finish")
        sweep_s = time.time() - t0
        time.sleep(2 * HEARTBEAT_MS / 1000)
        final, logs = exactly_once(uri, sweep_id, [slurm_id], N_TASKS, failures, "sweep")
        log(f"sweep through Slurm: {sweep_s:.1f} s")
        st_c = final.get(idx_c)
        requeued = any(e.get("event") == "task.requeued" and e.get("task") == idx_c
                       for e in logs.get(host_c, []))
        log(f"scancelled case {idx_c}: final {st_c}, re-queued by its element: {requeued}")
        if not requeued or not st_c or st_c[0] != "succeeded" or st_c[2] == host_c or st_c[1] != att_c:
            failures.append(f"the scancelled element's case {idx_c} was not re-run once by another element "
                            f"with the attempt uncounted ({st_c}, requeued {requeued})")
        st_k = final.get(idx_k)
        log(f"SIGKILLed case {idx_k}: final {st_k}")
        if not st_k or st_k[0] != "succeeded" or st_k[2] == host_k or st_k[1] != att_k + 1:
            failures.append(f"the SIGKILLed element's case {idx_k} was not re-run once ({st_k})")
        left = [l for l in squeue(slurm_id) if l.strip()]
        wait_until(lambda: not [l for l in squeue(slurm_id) if l.strip()], 60,
                   "the sweep's array did not drain from squeue")
        log(f"array elements left in squeue at the end of the sweep: {len(left)} (drained after)")
        sweep_table = http("GET", a.url + f"/v1/jobs/{sweep_id}/table")

        # ---- the chunked Monte Carlo ----
        t0 = time.time()
        mc_id = http("POST", a.url + "/v1/jobs", montecarlo_job(5))["id"]
        wait_until(lambda: finished(a.url, mc_id), 300, "the chunked montecarlo did not finish")
        mc_slurm = http("GET", a.url + f"/v1/jobs/{mc_id}")["executor"]["slurm_job_id"]
        exactly_once(uri, mc_id, [mc_slurm], 12, failures, "montecarlo chunks")
        log(f"chunked montecarlo through Slurm: {time.time() - t0:.1f} s")
        mc_doc = http("GET", a.url + f"/v1/jobs/{mc_id}/result")

        # A plain job stays on agad's own workers.
        plain = http("POST", a.url + "/v1/jobs", {"type": "sleep", "spec": {"seconds": 0}})["id"]
        wait_until(lambda: finished(a.url, plain), 30, "a plain job did not finish")
        pdoc = http("GET", a.url + f"/v1/jobs/{plain}")
        if pdoc["status"] != "succeeded" or pdoc["executor"] != {"kind": "local"}:
            failures.append(f"a plain job under --executor slurm: {pdoc['status']}, {pdoc['executor']}")

        # ---- the whole array pre-empted (scancel of the Slurm job, not of agad's): a new array
        # for the unfinished cases, each case still stored once ----
        pre_id = http("POST", a.url + "/v1/jobs", sweep_job(20, "slurm"))["id"]
        wait_until(lambda: psql(uri, f"SELECT COUNT(*) FROM tasks WHERE job_id = '{pre_id}' AND "
                                     "status = 'succeeded'") not in ("0", ""), 60, "the job to pre-empt never ran")
        first = http("GET", a.url + f"/v1/jobs/{pre_id}")["executor"]["slurm_job_id"]
        sh("scancel", first)
        log(f"scancelled the whole array {first}")
        wait_until(lambda: finished(a.url, pre_id), 120, "the pre-empted job did not finish")
        arrays = [e["slurm_job_id"] for e in a.events() if e.get("event") == "slurm.submitted" and e["id"] == pre_id]
        log(f"pre-empted job's arrays: {arrays}")
        exactly_once(uri, pre_id, arrays, 20, failures, "pre-empted sweep")
        if len(arrays) != 2:
            failures.append(f"the pre-empted job ran in arrays {arrays}, not in two")

        # ---- DELETE: the array cancelled, nothing left in squeue ----
        del_id = http("POST", a.url + "/v1/jobs", sweep_job(40, "slurm"))["id"]
        wait_until(lambda: psql(uri, f"SELECT COUNT(*) FROM tasks WHERE job_id = '{del_id}' AND "
                                     "status = 'running'") != "0", 60, "the job to delete never ran")
        del_slurm = http("GET", a.url + f"/v1/jobs/{del_id}")["executor"]["slurm_job_id"]
        t0 = time.time()
        http("DELETE", a.url + f"/v1/jobs/{del_id}")
        gone = None
        while time.time() - t0 < 10:
            if not [l for l in squeue(del_slurm) if l.strip()]:
                gone = time.time() - t0
                break
            time.sleep(0.1)
        log(f"DELETE of a running job: its array left squeue after {gone} s")
        if gone is None or gone > 5.0:
            failures.append(f"the deleted job's array was still in squeue after {time.time() - t0:.1f} s")
        if http("GET", a.url + f"/v1/jobs/{del_id}")["status"] != "cancelled":
            failures.append("the deleted job is not cancelled")

        # ---- bad settings: the job fails with Slurm's answer; agad keeps serving ----
        def refused(name, args, env, what, needle, aga=AGA, timeout_s=30):
            """A job under agad with bad Slurm settings: failed with the answer, agad still serving."""
            bad = Agad(name, ["--db", bad_uri, "--executor", "slurm", "--slurm-aga", aga] + args, env=env)
            agads.append(bad)
            t0 = time.time()
            bid = http("POST", bad.url + "/v1/jobs", sweep_job(10, "slurm"))["id"]
            wait_until(lambda: finished(bad.url, bid), timeout_s, f"the job with {what} did not end")
            log(f"{what}: failed after {time.time() - t0:.1f} s")
            err = http("GET", bad.url + f"/v1/jobs/{bid}")["error"]
            log(f"{what}: {err}")
            if err is None or err["code"] != "executor_failed" or needle not in err["message"]:
                failures.append(f"{what} did not fail the job with the answer: {err}")
            if not probe(bad.url):
                failures.append(f"agad did not answer /v1/health after {what}")
            bad.stop()

        refused("agad-bad-partition", ["--slurm-partition", "nosuchpartition"], SLURM_ENV, "an unknown partition",
                "Invalid partition name")
        refused("agad-no-sbatch", [], dict(SLURM_ENV, PATH="/nonexistent"), "sbatch missing", "could not run sbatch")
        # Elements that fail at once (a worker program the nodes cannot run): a new array for the
        # unfinished tasks, up to --max-attempts arrays, then the job fails naming them. The
        # programs are /bin/false under the names agad checks for (aga and aga-task beside it).
        failing = os.path.join(WORK, "failing-programs")
        os.makedirs(failing, exist_ok=True)
        for name in ("aga", "aga-task"):
            if not os.path.exists(os.path.join(failing, name)):
                os.symlink("/bin/false", os.path.join(failing, name))
        refused("agad-failing-elements", ["--max-attempts", "2", "--slurm-extra", "--output=/dev/null"], SLURM_ENV,
                "elements failing at once", "ended with 10 of its 10 tasks unfinished",
                aga=os.path.join(failing, "aga"), timeout_s=60)
        for e in a.events():
            if e.get("event") == "slurm.cancel_failed":
                failures.append(f"scancel failed: {e}")
    finally:
        for x in agads:
            x.stop()
        leftover = sh("squeue", "-h", "-o", "%i", check=False).stdout.split()
        if leftover:
            sh("scancel", *leftover, check=False)
    log(f"Slurm part: {time.time() - t_start:.1f} s")
    if sweep_table is not None and mc_doc is not None:
        t0 = time.time()
        single_mc, single_sweep = single_host_results([montecarlo_job(None), sweep])
        log(f"single host (SQLite): {time.time() - t0:.1f} s")
        for d in (mc_doc, single_mc):
            d["summary"].pop("wall_s")  # a run time, the one value that may differ
            d["spec"].pop("chunk_samples", None)
        log(f"montecarlo in chunks on Slurm vs whole on one agad: {'equal' if mc_doc == single_mc else 'DIFFERENT'}")
        if mc_doc != single_mc:
            failures.append("the chunked montecarlo's result differs from the whole run's")
        single_table = single_sweep["table"]
        rows_equal = sum(1 for x, y in zip(sweep_table["rows"], single_table["rows"]) if x == y)
        log(f"sweep table rows equal value for value: {rows_equal}/{len(single_table['rows'])}")
        if sweep_table != single_table:
            failures.append("the Slurm sweep's table differs from the single-host run's")
    for d in (db, bad_db):
        psql(base_uri, f"DROP DATABASE IF EXISTS {d} WITH (FORCE)")
    return verdict(log, failures)


if __name__ == "__main__":
    sys.exit(main())
