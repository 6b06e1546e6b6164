#!/usr/bin/env python3
"""Three agad hosts on one PostgreSQL store, with a host killed and another cut off.

Each host runs in a network namespace of its own, joined to the database's namespace (the root
one, where PostgreSQL listens) by a veth pair; where namespaces cannot be created (not root, no
`ip`), the hosts share loopback and the cut-off is a SIGSTOP of the host for longer than the
lease, which the store sees the same way (no renewal, late writes after it resumes). The test
says which in its output.

Checks: every job finishes exactly once as recorded (one result row, one succeeded run, none
lost), the killed and the cut-off hosts' runs were taken over after their leases expired, and a
job cancelled through one host stops on the host running it within 2 s.

usage: multihost_test.py AGAD PG_LOCAL_SH WORKDIR
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.request

AGAD, PG_LOCAL, WORK = sys.argv[1], sys.argv[2], sys.argv[3]
N_JOBS = int(os.environ.get("AGA_MULTIHOST_JOBS", "200"))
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


class Net:
    """Namespaces h0..h2 with veth pairs 10.77.i.1 (root side) <-> 10.77.i.2 (host side)."""

    def __init__(self, n, use_netns):
        self.n, self.netns, self.made = n, use_netns, []

    def setup(self):
        if not self.netns:
            return
        for i in range(self.n):
            ns, root_if, ns_if = f"aga{TAG}h{i}", f"ag{TAG}r{i}", f"ag{TAG}n{i}"
            sh("ip", "netns", "add", ns)
            self.made.append((ns, root_if))
            sh("ip", "link", "add", root_if, "type", "veth", "peer", "name", ns_if)
            sh("ip", "link", "set", ns_if, "netns", ns)
            sh("ip", "addr", "add", f"10.77.{i}.1/24", "dev", root_if)
            sh("ip", "link", "set", root_if, "up")
            sh("ip", "netns", "exec", ns, "ip", "addr", "add", f"10.77.{i}.2/24", "dev", ns_if)
            sh("ip", "netns", "exec", ns, "ip", "link", "set", ns_if, "up")
            sh("ip", "netns", "exec", ns, "ip", "link", "set", "lo", "up")

    def teardown(self):
        for ns, root_if in self.made:
            sh("ip", "link", "del", root_if, check=False)
            sh("ip", "netns", "del", ns, check=False)

    def pg_listen(self):
        return ",".join(["127.0.0.1"] + [f"10.77.{i}.1" for i in range(self.n)]) if self.netns else "127.0.0.1"

    def db_addr(self, i):
        return f"10.77.{i}.1" if self.netns else "127.0.0.1"

    def host_addr(self, i):
        return f"10.77.{i}.2" if self.netns else "127.0.0.1"

    def prefix(self, i):
        return ["ip", "netns", "exec", f"aga{TAG}h{i}"] if self.netns else []

    def cut(self, i, down):
        state = "down" if down else "up"
        sh("ip", "netns", "exec", f"aga{TAG}h{i}", "ip", "link", "set", f"ag{TAG}n{i}", state)


def http(method, url, body=None):
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(url, data=data, method=method, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read() or b"null")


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
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=open(self.log_path, "w"))
        deadline = time.time() + 30
        while time.time() < deadline:
            try:
                http("GET", self.url + "/v1/health")
                return
            except Exception:
                if self.proc.poll() is not None:
                    break
                time.sleep(0.1)
        raise RuntimeError(f"host{i} did not start: " + open(self.log_path).read()[-2000:])

    def events(self):
        out = []
        for line in open(self.log_path):
            try:
                out.append(json.loads(line))
            except ValueError:
                pass
        return out

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGCONT)
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def free_port():
    import socket
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def main():
    os.makedirs(WORK, exist_ok=True)
    pg_dir = os.path.join(WORK, "pg")
    use_netns = can_use_netns()
    log("network namespaces:", "yes (veth pairs to the database's namespace)" if use_netns
        else "NO - FALLBACK to loopback ports; the cut-off is a SIGSTOP for longer than the lease")
    net = Net(3, use_netns)
    hosts = []
    failures = []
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

        # Many small jobs, submitted round-robin (the store is the queue; any host may run any).
        ids = []
        for k in range(N_JOBS):
            h = hosts[k % 3]
            ids.append(http("POST", h.url + "/v1/jobs", {"type": "sleep", "name": f"j{k}",
                                                         "spec": {"seconds": 0.4}})["id"])
        log(f"submitted {N_JOBS} jobs")

        # Mid-run: SIGKILL host0, cut host1 off for twice the lease.
        time.sleep(2.0)
        hosts[0].proc.send_signal(signal.SIGKILL)
        hosts[0].proc.wait()
        log("host0 killed with SIGKILL")
        if use_netns:
            net.cut(1, True)
        else:
            hosts[1].proc.send_signal(signal.SIGSTOP)
        log("host1 cut off from the database")
        time.sleep(2 * LEASE_MS / 1000)
        if use_netns:
            net.cut(1, False)
        else:
            hosts[1].proc.send_signal(signal.SIGCONT)
        log("host1 back")

        deadline = time.time() + 180
        while time.time() < deadline:
            left = int(psql(uri, "SELECT COUNT(*) FROM jobs WHERE status IN ('queued', 'running')"))
            if left == 0:
                break
            time.sleep(0.5)
        # Give host1's late writes (if any) the chance to land before the checks.
        time.sleep(2 * HEARTBEAT_MS / 1000)

        id_list = ",".join(f"'{i}'" for i in ids)
        statuses = psql(uri, f"SELECT status, COUNT(*) FROM jobs WHERE id IN ({id_list}) GROUP BY 1")
        log("statuses:", statuses.replace("\n", ", "))
        ok = int(psql(uri, f"SELECT COUNT(*) FROM jobs WHERE id IN ({id_list}) AND status = 'succeeded'"))
        results = int(psql(uri, f"SELECT COUNT(*) FROM results WHERE job_id IN ({id_list})"))
        once = int(psql(uri, f"SELECT COUNT(*) FROM (SELECT job_id FROM job_runs WHERE job_id IN ({id_list}) "
                             "AND outcome = 'succeeded' GROUP BY job_id HAVING COUNT(*) = 1) t"))
        twice = int(psql(uri, f"SELECT COUNT(*) FROM (SELECT job_id FROM job_runs WHERE job_id IN ({id_list}) "
                              "AND outcome = 'succeeded' GROUP BY job_id HAVING COUNT(*) > 1) t"))
        # The result document must come from the attempt that succeeded (fencing).
        by_host = psql(uri, "SELECT host_id, outcome, COUNT(*) FROM job_runs GROUP BY 1, 2 ORDER BY 1, 2")
        log("runs by host and outcome:", by_host.replace("\n", ", "))
        expired = int(psql(uri, "SELECT COUNT(*) FROM job_runs WHERE outcome = 'lease_expired'"))
        expired_h0 = int(psql(uri, "SELECT COUNT(*) FROM job_runs WHERE outcome = 'lease_expired' "
                                   "AND host_id = 'host0'"))
        expired_h1 = int(psql(uri, "SELECT COUNT(*) FROM job_runs WHERE outcome = 'lease_expired' "
                                   "AND host_id = 'host1'"))
        late = int(psql(uri, "SELECT COUNT(*) FROM job_runs r JOIN jobs j ON j.id = r.job_id WHERE "
                             "r.outcome = 'succeeded' AND r.attempt <> j.attempts"))
        lost_events = sum(1 for e in hosts[1].events() if e.get("event") == "job.lease_lost")
        log(f"succeeded {ok}/{N_JOBS}, results {results}, exactly-once {once}, twice {twice}, "
            f"lease_expired runs {expired} (host0 {expired_h0}, host1 {expired_h1}), "
            f"host1 lease_lost events {lost_events}, succeeded runs of a stale attempt {late}")
        if ok != N_JOBS:
            failures.append(f"{N_JOBS - ok} jobs did not succeed")
        if results != N_JOBS or once != N_JOBS or twice:
            failures.append("a job has no result or more than one succeeded run")
        if late:
            failures.append(f"{late} succeeded runs are from a superseded attempt")
        if expired_h0 == 0:
            failures.append("no run of the killed host0 was taken over (the kill came too late?)")
        if expired_h1 == 0:
            failures.append("no run of the cut-off host1 was taken over")
        for h in hosts[1:]:
            if h.proc.poll() is not None:
                failures.append(f"host{h.i} exited during the test")
    finally:
        for h in hosts:
            h.stop()
        sh(PG_LOCAL, "stop", pg_dir, check=False)
        net.teardown()
    if failures:
        for f in failures:
            log("FAIL:", f)
        return 1
    log("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
