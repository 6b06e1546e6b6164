#!/usr/bin/env python3
"""Three agad hosts on one PostgreSQL store, with a host killed and another cut off.

Each host runs in a network namespace of its own, joined to the database's namespace (the root
one, where PostgreSQL listens) by a veth pair; where namespaces cannot be created (not root, no
`ip`), the hosts share loopback and the cut-off is a SIGSTOP of the host for longer than the
lease, which the store sees the same way (no renewal, late writes after it resumes). The test
says which in its output.

Checks, on a 200-case sweep of real passes (each case a leased task): every case finishes
exactly once as recorded (the attempt the store holds is the one host whose log says it stored
the case, no case stored twice, none lost), cases of the killed and of the cut-off host were taken
over after their leases expired, the sweep has one result, and its table equals, value for
value, the table of the same sweep run on one agad with SQLite. First, a job cancelled through one
host stops on the host running it within 2 s.

usage: multihost_test.py AGAD PG_LOCAL_SH WORKDIR
"""
import os
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fanout_testlib import (free_port, http, montecarlo_job, read_events, start_agad, stop_agad,  # noqa: E402
                            sweep_job, verdict, wait_until)

AGAD, PG_LOCAL, WORK = sys.argv[1], sys.argv[2], sys.argv[3]
N_TASKS = int(os.environ.get("AGA_MULTIHOST_TASKS", "200"))
LEASE_MS, HEARTBEAT_MS = 3000, 500
TAG = str(os.getpid())


def log(*a):
    print("multihost:", *a, flush=True)


def sh(*cmd, check=True, **kw):
    return subprocess.run(list(cmd), check=check, capture_output=True, text=True, **kw)


def can_use_netns():
    if os.geteuid() != 0 or not shutil.which("ip"):
        return False
    name = "aga-probe-" + TAG
    ok = sh("ip", "netns", "add", name, check=False).returncode == 0
    if ok:
        sh("ip", "netns", "del", name, check=False)
    return ok


def remove_stale_namespaces():
    """Namespaces left by runs of this test that were killed before their teardown (named after
    the run's PID, whose process has exited): their veth pairs would keep an address of the subnet."""
    listing = sh("ip", "netns", "list", check=False).stdout.split()
    for name in listing:
        if name.startswith("aga") and "h" in name[3:]:
            pid = name[3:].split("h", 1)[0]
            if pid.isdigit() and not os.path.exists(f"/proc/{pid}"):
                log("removing the namespace of a run that died:", name)
                sh("ip", "netns", "del", name, check=False)


def free_subnet():
    """A 10.B.0.0/16 block no interface of this machine uses, so that a run beside another (or a
    network of the machine's own) does not route into the wrong veth."""
    used = sh("ip", "-o", "-4", "addr", check=False).stdout
    for b in range(77, 127):
        if f" 10.{b}." not in used:
            return b
    raise RuntimeError("no free 10.B.0.0/16 block for the test's veth pairs (10.77 to 10.126 are in use)")


class Net:
    """Namespaces h0..h2 with veth pairs 10.B.i.1 (root side) <-> 10.B.i.2 (host side)."""

    def __init__(self, n, use_netns):
        self.n, self.netns, self.made = n, use_netns, []
        self.b = 77

    def setup(self):
        if not self.netns:
            return
        remove_stale_namespaces()
        self.b = free_subnet()
        for i in range(self.n):
            ns, root_if, ns_if = f"aga{TAG}h{i}", f"ag{TAG}r{i}", f"ag{TAG}n{i}"
            sh("ip", "netns", "add", ns)
            self.made.append((ns, root_if))
            sh("ip", "link", "add", root_if, "type", "veth", "peer", "name", ns_if)
            sh("ip", "link", "set", ns_if, "netns", ns)
            sh("ip", "addr", "add", f"10.{self.b}.{i}.1/24", "dev", root_if)
            sh("ip", "link", "set", root_if, "up")
            sh("ip", "netns", "exec", ns, "ip", "addr", "add", f"10.{self.b}.{i}.2/24", "dev", ns_if)
            sh("ip", "netns", "exec", ns, "ip", "link", "set", ns_if, "up")
            sh("ip", "netns", "exec", ns, "ip", "link", "set", "lo", "up")

    def teardown(self):
        for ns, root_if in self.made:
            sh("ip", "link", "del", root_if, check=False)
            sh("ip", "netns", "del", ns, check=False)

    def pg_listen(self):
        return ",".join(["127.0.0.1"] + [f"10.{self.b}.{i}.1" for i in range(self.n)]) if self.netns else "127.0.0.1"

    def db_addr(self, i):
        return f"10.{self.b}.{i}.1" if self.netns else "127.0.0.1"

    def host_addr(self, i):
        return f"10.{self.b}.{i}.2" if self.netns else "127.0.0.1"

    def prefix(self, i):
        return ["ip", "netns", "exec", f"aga{TAG}h{i}"] if self.netns else []

    def cut(self, i, down):
        state = "down" if down else "up"
        sh("ip", "netns", "exec", f"aga{TAG}h{i}", "ip", "link", "set", f"ag{TAG}n{i}", state)










def single_host_results(jobs):
    """The jobs on one agad with its SQLite file (loopback), for the value-for-value checks: the
    result document of each."""
    work = os.path.join(WORK, "single")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = start_agad([AGAD, "--listen", f"127.0.0.1:{port}", "--db", os.path.join(work, "aga.db"),
                       "--workers", "2"], url, os.path.join(work, "agad.log"), "the single host")
    try:
        ids = [http("POST", url + "/v1/jobs", job)["id"] for job in jobs]
        out = []
        for job_id in ids:
            wait_until(lambda: http("GET", url + f"/v1/jobs/{job_id}")["status"] in
                       ("succeeded", "failed", "cancelled"), 600, "a single-host job did not finish")
            out.append(http("GET", url + f"/v1/jobs/{job_id}/result"))
        return out
    finally:
        stop_agad(proc)


def psql(uri, sql):
    return sh("psql", uri, "-tAF", "|", "-c", sql).stdout.strip()


class Host:
    def __init__(self, i, net, port, pg_port):
        self.i, self.net = i, net
        self.url = f"http://{net.host_addr(i)}:{port}"
        self.log_path = os.path.join(WORK, f"agad{i}.log")
        uri = f"postgresql://aga@{net.db_addr(i)}:{pg_port}/aga"
        cmd = net.prefix(i) + [AGAD, "--listen", f"{net.host_addr(i)}:{port}", "--db", uri, "--workers", "2",
                               "--host-id", f"host{i}", "--lease-ms", str(LEASE_MS), "--heartbeat-ms",
                               str(HEARTBEAT_MS), "--store-pool", "4"]
        self.proc = start_agad(cmd, self.url, self.log_path, f"host{i}")

    def events(self):
        return read_events(self.log_path)

    def stop(self):
        stop_agad(self.proc)


def main():
    os.makedirs(WORK, exist_ok=True)
    pg_dir = os.path.join(WORK, "pg")
    use_netns = can_use_netns()
    log("network namespaces:", "yes (veth pairs to the database's namespace)" if use_netns
        else "NO - FALLBACK to loopback ports; the cut-off is a SIGSTOP for longer than the lease")
    net = Net(3, use_netns)
    hosts = []
    failures = []
    multi_table = sweep = multi_mc = None
    try:
        net.setup()
        out = sh(PG_LOCAL, "destroy", pg_dir, check=False)
        uri = sh(PG_LOCAL, "start", pg_dir, "0", net.pg_listen()).stdout.strip().splitlines()[-1]
        pg_port = int(uri.rsplit(":", 1)[1].split("/")[0])
        for i in range(3):
            hosts.append(Host(i, net, free_port(), pg_port))
        version = http("GET", hosts[0].url + "/v1/version")
        assert version["store"] == "postgresql" and version["host_id"] == "host0", version

        # Cross-host cancellation: a long job, cancelled through a host that is not running it.
        long_id = http("POST", hosts[2].url + "/v1/jobs", {"type": "sleep", "spec": {"seconds": 120}})["id"]
        deadline = time.time() + 60
        runner = None
        while time.time() < deadline and runner is None:
            row = psql(uri, f"SELECT status, host_id FROM jobs WHERE id = '{long_id}'")
            st, hid = row.split("|")
            if st == "running":
                runner = int(hid[-1])
            time.sleep(0.1)
        assert runner is not None, "the long job never started"
        other = hosts[(runner + 1) % 3]
        t0 = time.time()
        http("DELETE", other.url + f"/v1/jobs/{long_id}")
        stopped = None
        while time.time() - t0 < 5 and stopped is None:
            for e in hosts[runner].events():
                if e.get("id") == long_id and e.get("event") in ("job.cancelled", "job.discarded"):
                    stopped = time.time() - t0
            time.sleep(0.05)
        log(f"cancel through host{other.i} of a job on host{runner}: stopped after {stopped} s")
        if stopped is None or stopped > 2.0:
            failures.append(f"cross-host cancellation took {stopped} s (limit 2 s)")

        # Monte Carlo chunks as tasks on every host (docs/scale.md, "Fan-out"): compared below with
        # the same spec run whole (no chunks) on one host.
        mc_id = http("POST", hosts[2].url + "/v1/jobs", montecarlo_job(5))["id"]
        wait_until(lambda: psql(uri, f"SELECT status FROM jobs WHERE id = '{mc_id}'") in
                   ("succeeded", "failed", "cancelled"), 300, "the chunked montecarlo did not finish")
        mc_hosts = psql(uri, f"SELECT host_id, COUNT(*) FROM tasks WHERE job_id = '{mc_id}' GROUP BY 1 ORDER BY 1")
        log("montecarlo chunks by host:", mc_hosts.replace("\n", ", "))
        if len(mc_hosts.splitlines()) < 2:
            failures.append("the montecarlo's chunks all ran on one host")
        multi_mc = http("GET", hosts[0].url + f"/v1/jobs/{mc_id}/result")

        # A 200-case sweep of real passes (the case is the unit of lease and retry); any host
        # may run any case. Submitted through host1, which is cut off later: the job lives in
        # the store, not in the host that accepted it.
        sweep = sweep_job(N_TASKS, "multihost")
        sweep_id = http("POST", hosts[1].url + "/v1/jobs", sweep)["id"]
        log(f"submitted a sweep of {N_TASKS} cases: {sweep_id}")

        def running_on(i):
            return int(psql(uri, f"SELECT COUNT(*) FROM tasks WHERE job_id = '{sweep_id}' AND "
                                 f"status = 'running' AND host_id = 'host{i}'"))

        def done_tasks():
            return int(psql(uri, f"SELECT COUNT(*) FROM tasks WHERE job_id = '{sweep_id}' AND "
                                 "status IN ('succeeded', 'failed')"))

        # Mid-run (some cases done, the victims holding cases): SIGKILL host0, then cut host1
        # off for twice the lease.
        wait_until(lambda: done_tasks() >= 10 and running_on(0) > 0 and running_on(1) > 0, 120,
                   "the sweep never ran cases on host0 and host1")
        hosts[0].proc.send_signal(signal.SIGKILL)
        hosts[0].proc.wait()
        log(f"host0 killed with SIGKILL ({done_tasks()}/{N_TASKS} cases done)")
        wait_until(lambda: running_on(1) > 0, 60, "host1 holds no case to lose")
        if use_netns:
            net.cut(1, True)
        else:
            hosts[1].proc.send_signal(signal.SIGSTOP)
        log(f"host1 cut off from the database ({done_tasks()}/{N_TASKS} cases done)")
        time.sleep(2 * LEASE_MS / 1000)
        if use_netns:
            net.cut(1, False)
        else:
            hosts[1].proc.send_signal(signal.SIGCONT)
        done_at_return = done_tasks()
        starts_at_return = sum(1 for e in hosts[1].events() if e.get("event") == "task.running")
        log(f"host1 back ({done_at_return}/{N_TASKS} cases done)")

        wait_until(lambda: psql(uri, f"SELECT status FROM jobs WHERE id = '{sweep_id}'") in
                   ("succeeded", "failed", "cancelled"), 600, "the sweep did not finish")
        # Give host1's late writes (if any) the chance to land before the checks.
        time.sleep(2 * HEARTBEAT_MS / 1000)
        multi_s = time.time()

        status = psql(uri, f"SELECT status FROM jobs WHERE id = '{sweep_id}'")
        task_rows = psql(uri, f"SELECT idx, status, attempt, host_id, result IS NOT NULL FROM tasks "
                              f"WHERE job_id = '{sweep_id}' ORDER BY idx").splitlines()
        final = {}
        for row in task_rows:
            idx, st, attempt, hid, has_result = row.split("|")
            final[int(idx)] = (st, int(attempt), hid, has_result == "t")
        results = int(psql(uri, f"SELECT COUNT(*) FROM results WHERE job_id = '{sweep_id}'"))
        by_host = psql(uri, f"SELECT host_id, attempt, COUNT(*) FROM tasks WHERE job_id = '{sweep_id}' "
                            "GROUP BY 1, 2 ORDER BY 1, 2")
        log("cases by final host and attempt:", by_host.replace("\n", ", "))

        # Every host's log says which attempts it started and how each ended.
        started, ended = {}, {}
        for h in hosts:
            for e in h.events():
                if e.get("id") != sweep_id or "task" not in e:
                    continue
                key = (e["task"], e.get("attempt"))
                if e.get("event") == "task.running":
                    started.setdefault(key, []).append(h.i)
                elif e.get("event", "").startswith("task.") and e.get("event") != "task.lease_lost":
                    ended.setdefault(key, []).append((h.i, e["event"]))
        succeeded_events = {}
        for (idx, attempt), evs in ended.items():
            for hi, ev in evs:
                if ev == "task.succeeded":
                    succeeded_events.setdefault(idx, []).append((hi, attempt))
        ok = sum(1 for v in final.values() if v[0] == "succeeded" and v[3])
        once = sum(1 for idx, v in final.items()
                   if succeeded_events.get(idx) == [(int(v[2][-1]), v[1])])
        twice = sum(1 for evs in succeeded_events.values() if len(evs) > 1)
        # Taken over: an attempt a victim started and never stored, finished by a later attempt.
        def taken_over(i):
            return sorted(idx for (idx, attempt), hs in started.items() if i in hs
                          and (i, "task.succeeded") not in ended.get((idx, attempt), [])
                          and final.get(idx, ("", 0))[1] > attempt and final[idx][0] == "succeeded")
        over0, over1 = taken_over(0), taken_over(1)
        lost_events = sum(1 for e in hosts[1].events() if e.get("event") == "task.lease_lost")
        log(f"sweep {status}; cases {len(final)}, succeeded with a result {ok}/{N_TASKS}, job results "
            f"{results}, stored exactly once by the recorded attempt {once}, stored twice {twice}; "
            f"taken over from host0 {len(over0)} {over0}, from host1 {len(over1)} {over1}; "
            f"host1 task.lease_lost events {lost_events}")
        if status != "succeeded" or results != 1:
            failures.append(f"the sweep is {status} with {results} result rows")
        if len(final) != N_TASKS or ok != N_TASKS:
            failures.append(f"{N_TASKS - ok} cases did not succeed with a result (of {len(final)} stored)")
        if once != N_TASKS or twice:
            failures.append(f"{N_TASKS - once} cases were not stored exactly once by their recorded attempt "
                            f"({twice} stored twice)")
        if not over0:
            failures.append("no case of the killed host0 was taken over (the kill came too late?)")
        if not over1:
            failures.append("no case of the cut-off host1 was taken over")
        # Back on the network, the cut-off host claims work again (when any was left).
        starts_after = sum(1 for e in hosts[1].events() if e.get("event") == "task.running") - starts_at_return
        log(f"host1 started {starts_after} cases after it was back")
        if done_at_return < N_TASKS - 20 and starts_after == 0:
            failures.append("host1 claimed no case after the partition healed")

        multi_table = http("GET", hosts[2].url + f"/v1/jobs/{sweep_id}/table")
        for h in hosts[1:]:
            if h.proc.poll() is not None:
                failures.append(f"host{h.i} exited during the test")
    finally:
        for h in hosts:
            h.stop()
        sh(PG_LOCAL, "stop", pg_dir, check=False)
        net.teardown()
    if multi_table is not None:
        single_mc, single_sweep = single_host_results([montecarlo_job(None), sweep])
        single_table = single_sweep["table"]
        for doc in (multi_mc, single_mc):
            doc["summary"].pop("wall_s")  # a run time, the one value that may differ
            doc["spec"].pop("chunk_samples", None)
        log(f"montecarlo in chunks on three hosts vs whole on one: "
            f"{'equal' if multi_mc == single_mc else 'DIFFERENT'}")
        if multi_mc != single_mc:
            failures.append("the chunked montecarlo's result differs from the whole run's")
        rows_equal = sum(1 for a, b in zip(multi_table["rows"], single_table["rows"]) if a == b)
        log(f"single-host run (one agad, SQLite): {len(single_table['rows'])} rows; rows equal value for "
            f"value {rows_equal}/{len(multi_table['rows'])}")
        if multi_table != single_table:
            failures.append("the multi-host table differs from the single-host run's")
    return verdict(log, failures)


if __name__ == "__main__":
    sys.exit(main())
