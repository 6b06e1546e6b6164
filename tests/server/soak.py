#!/usr/bin/env python3
"""Soak of a real agad on loopback under a mixed valid load and one abusive client of each kind
(docs/reliability.md, "Soak under abuse").

Valid load: clients submit small simulate and sweep jobs (each with its own Idempotency-Key, so a
retry is safe), poll their status until they finish, fetch the result, and list jobs and results;
a prober times GET /v1/health twice a second; agad's RSS is sampled every 10 s.

Abusive clients, one thread each, for the whole run:
  chunked_oversize  a chunked POST streaming a 40 MB array in 64 KB chunks: 413 before 2 MB is sent
  slow_headers      8 connections sending a header line a second: 408, connection closed
  slow_bodies       8 connections declaring 1000 body bytes and sending one a second: 408
  framing           ambiguous framings (RFC 9112 section 6), each followed by a smuggled DELETE of
                    a canary job: exactly one 400 (501 for a coding before chunked), then the close
  idempotency_storm 16 concurrent POSTs under one key (one job, one id), then the key with another
                    job: 409
  deep_json         a body of 100,000 nested arrays: 400 at once

Passes (exit 0) when: every accepted job reached a terminal state and a succeeded one has its
result (0 lost), no valid request got a 5xx, every abusive request got its expected answer, the
canary survived every smuggling attempt, and agad is still up at the end.

    soak.py AGAD [--minutes M] [--workers N] [--clients N] [--keep DIR]
"""
import argparse
import http.client
import json
import os
import random
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(os.path.dirname(HERE))
TERMINAL = ("succeeded", "failed", "cancelled")
# The daemon's phases, shortened so that the slow clients are answered several times a minute.
HEADER_TIMEOUT_S, BODY_TIMEOUT_S = 5, 10


class Counters:
    def __init__(self):
        self.lock = threading.Lock()
        self.values = {}

    def add(self, key, n=1):
        with self.lock:
            self.values[key] = self.values.get(key, 0) + n

    def snapshot(self):
        with self.lock:
            return dict(sorted(self.values.items()))


class Agad:
    def __init__(self, binary, folder, workers):
        self.log_path = os.path.join(folder, "agad.log")
        self.log = open(self.log_path, "w")
        self.proc = subprocess.Popen(
            [binary, "--listen", "127.0.0.1:0", "--db", os.path.join(folder, "soak.db"), "--workers",
             str(workers), "--header-timeout-s", str(HEADER_TIMEOUT_S), "--body-timeout-s",
             str(BODY_TIMEOUT_S), "--shutdown-grace-s", "5"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.port = None
        for line in self.proc.stderr:
            self.log.write(line)
            if '"listening"' in line:
                self.port = json.loads(line)["port"]
                break
        if self.port is None:
            raise RuntimeError("agad did not start: see " + self.log_path)
        threading.Thread(target=self._copy_log, daemon=True).start()

    def _copy_log(self):
        for line in self.proc.stderr:
            self.log.write(line)
        self.log.flush()

    def rss_kb(self):
        try:
            with open(f"/proc/{self.proc.pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        return int(line.split()[1])
        except OSError:
            return None

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode


def request(port, method, path, body=None, headers=None, timeout=30):
    """(status, body bytes, headers); raises OSError / HTTPException on a transport failure."""
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    try:
        data = body if isinstance(body, (bytes, str)) or body is None else json.dumps(body)
        c.request(method, path, body=data, headers={"Content-Type": "application/json", **(headers or {})})
        r = c.getresponse()
        return r.status, r.read(), dict(r.getheaders())
    finally:
        c.close()


def simulate_job(rnd):
    job = json.load(open(os.path.join(SOURCE, "examples", "mars_long_pass.json")))
    job["name"] = "soak simulate"
    job["spec"]["initial_state"]["velocity_mps"] = 8800.0 + rnd.random() * 400.0
    job["spec"]["integrator"]["output_interval_s"] = 20.0
    return job


def sweep_job(rnd):
    base = simulate_job(rnd)
    base.pop("name")
    return {"type": "sweep", "name": "soak sweep", "spec": {
        "base": base,
        "axes": [{"path": "initial_state.flight_path_angle_deg", "from": -11.0, "to": -11.6, "count": 4}],
        "outputs": ["summary.exit_reason", "summary.velocity_bending_deg"]}}


def raw_exchange(port, data, timeout=15.0):
    """Sends `data` on one connection and reads until the daemon closes it (or `timeout`).
    Returns (answer bytes, closed by the daemon)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    try:
        s.sendall(data)
        out = b""
        deadline = time.time() + timeout
        while time.time() < deadline:
            try:
                b = s.recv(65536)
            except socket.timeout:
                return out, False
            except ConnectionResetError:
                return out, True
            if not b:
                return out, True
            out += b
        return out, False
    finally:
        s.close()


def statuses_of(answer):
    """The status code of every response in `answer` (pipelined responses included)."""
    return [int(line.split(b" ")[1]) for line in answer.split(b"\r\n") if line.startswith(b"HTTP/1.1 ")]


class Soak:
    def __init__(self, args, folder):
        self.args = args
        self.agad = Agad(args.agad, folder, args.workers)
        self.port = self.agad.port
        self.stop_at = time.time() + args.minutes * 60.0
        self.lock = threading.Lock()
        self.accepted = {}  # id -> kind
        self.valid = Counters()  # HTTP status (and "transport") of valid requests
        self.abuse = Counters()  # "kind:outcome"
        self.unexpected = []  # what an abusive request got that it should not have
        self.health_ms = []
        self.health_failures = 0
        self.rss = []  # (seconds since start, kB)
        self.t0 = time.time()

    def running(self):
        return time.time() < self.stop_at

    def unexpected_answer(self, kind, what):
        self.abuse.add(kind + ":unexpected")
        with self.lock:
            if len(self.unexpected) < 50:
                self.unexpected.append(f"{kind}: {what}")

    def valid_request(self, method, path, body=None, headers=None):
        try:
            status, data, h = request(self.port, method, path, body, headers)
        except (OSError, http.client.HTTPException):
            self.valid.add("transport")
            return None, None
        self.valid.add(str(status))
        return status, data

    # ---- valid load ----
    def client(self, k):
        rnd = random.Random(k)
        n = 0
        while self.running():
            n += 1
            kind = "sweep" if rnd.random() < 0.25 else "simulate"
            job = sweep_job(rnd) if kind == "sweep" else simulate_job(rnd)
            key = f"soak-{k}-{n}"
            status, data = None, None
            for _ in range(3):  # the same key: a retry cannot store the job twice
                status, data = self.valid_request("POST", "/v1/jobs", job, {"Idempotency-Key": key})
                if status is not None:
                    break
                time.sleep(0.5)
            if status != 202:
                time.sleep(0.5)
                continue
            jid = json.loads(data)["id"]
            with self.lock:
                self.accepted[jid] = kind
            deadline = time.time() + 120
            doc = None
            while time.time() < deadline:
                status, data = self.valid_request("GET", "/v1/jobs/" + jid)
                if status == 200:
                    doc = json.loads(data)
                    if doc["status"] in TERMINAL:
                        break
                time.sleep(0.2)
            if doc and doc["status"] == "succeeded":
                self.valid_request("GET", "/v1/jobs/" + jid + "/result")
                if kind == "sweep":
                    self.valid_request("GET", "/v1/jobs/" + jid + "/table?format=csv")
            if n % 5 == 0:
                self.valid_request("GET", "/v1/jobs?limit=20")
                self.valid_request("GET", "/v1/results?type=simulate&limit=10")

    def health_prober(self):
        while self.running():
            t = time.perf_counter()
            try:
                status, _, _ = request(self.port, "GET", "/v1/health", timeout=10)
                ms = (time.perf_counter() - t) * 1e3
                with self.lock:
                    self.health_ms.append(ms)
                if status != 200:
                    self.health_failures += 1
            except (OSError, http.client.HTTPException):
                self.health_failures += 1
            time.sleep(0.5)

    def rss_sampler(self):
        while True:
            v = self.agad.rss_kb()
            if v:
                self.rss.append((round(time.time() - self.t0), v))
            if not self.running():
                return
            time.sleep(min(10.0, max(0.1, self.stop_at - time.time())))

    # ---- abusive clients ----
    def chunked_oversize(self):
        chunk = b"[" + b"1," * 32767 + b"1"  # 64 KB of one large array's elements
        frame = b"%x\r\n" % len(chunk) + chunk + b"\r\n"
        while self.running():
            s = socket.socket()
            # Little in the socket buffers, so that what was sent is close to what agad read.
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 64 * 1024)
            s.settimeout(15)
            sent = 0
            answer = b""
            try:
                s.connect(("127.0.0.1", self.port))
                s.sendall(b"POST /v1/jobs HTTP/1.1\r\nHost: soak\r\nContent-Type: application/json\r\n"
                          b"Transfer-Encoding: chunked\r\n\r\n")
                while sent < 40 * 2**20:
                    if select.select([s], [], [], 0.005)[0]:
                        break  # the answer came
                    s.sendall(frame)
                    sent += len(chunk)
                while b"\r\n\r\n" not in answer:
                    b = s.recv(65536)
                    if not b:
                        break
                    answer += b
            except OSError:
                pass
            finally:
                s.close()
            if statuses_of(answer)[:1] == [413] and sent < 2 * 2**20:
                self.abuse.add("chunked_oversize:413")
            else:
                self.unexpected_answer("chunked_oversize", f"{answer[:60]!r} after {sent} bytes")
            time.sleep(0.5)

    def slow_clients(self, kind, first, drip, timeout_s):
        """8 connections each sending `first`, then one byte of `drip` a second until answered."""
        while self.running():
            socks = []
            for _ in range(8):
                s = socket.create_connection(("127.0.0.1", self.port), timeout=5)
                s.sendall(first)
                socks.append([s, b"", False])
            started = time.time()
            k = 0
            while any(not done for _, _, done in socks) and time.time() - started < timeout_s + 15:
                for entry in socks:
                    s, answer, done = entry
                    if done:
                        continue
                    s.setblocking(False)
                    try:
                        b = s.recv(65536)
                        entry[1] += b
                        if not b:
                            entry[2] = True
                    except BlockingIOError:
                        try:
                            s.send(drip[k % len(drip):k % len(drip) + 1])
                        except OSError:
                            entry[2] = True
                    except OSError:
                        entry[2] = True
                k += 1
                time.sleep(1.0)
            elapsed = time.time() - started
            for s, answer, done in socks:
                s.close()
                if done and statuses_of(answer)[:1] == [408] and elapsed < timeout_s + 15:
                    self.abuse.add(kind + ":408")
                else:
                    self.unexpected_answer(kind, f"{answer[:60]!r} closed={done} after {elapsed:.0f} s")
            if not self.running():
                return

    def slow_headers(self):
        self.slow_clients("slow_headers", b"GET /v1/health HTTP/1.1\r\n", b"X-Slow: 1\r\n", HEADER_TIMEOUT_S)

    def slow_bodies(self):
        self.slow_clients("slow_bodies",
                          b"POST /v1/jobs HTTP/1.1\r\nHost: soak\r\nContent-Type: application/json\r\n"
                          b"Content-Length: 1000\r\n\r\n", b"[" + b" " * 63, BODY_TIMEOUT_S)

    def framing(self, canary):
        smuggled = f"DELETE /v1/jobs/{canary}?purge=1 HTTP/1.1\r\nHost: soak\r\n\r\n".encode()
        post = b"POST /v1/jobs HTTP/1.1\r\nHost: soak\r\nContent-Type: application/json\r\n"
        cases = [
            ("length_and_chunked", post + b"Content-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n", 400),
            ("two_lengths", post + b"Content-Length: 2\r\nContent-Length: 3\r\n\r\n{} ", 400),
            ("length_list", post + b"Content-Length: 2, 2\r\n\r\n{}", 400),
            ("chunked_identity", post + b"Transfer-Encoding: chunked, identity\r\n\r\n0\r\n\r\n", 400),
            ("coding_before_chunked", post + b"Transfer-Encoding: gzip, chunked\r\n\r\n0\r\n\r\n", 501),
            ("bad_chunk_size", post + b"Transfer-Encoding: chunked\r\n\r\nzz\r\n", 400),
            ("chunk_bare_lf", post + b"Transfer-Encoding: chunked\r\n\r\n2\n{}\r\n0\r\n\r\n", 400),
            ("chunk_data_too_long", post + b"Transfer-Encoding: chunked\r\n\r\n2\r\n{}XX\r\n0\r\n\r\n", 400),
            ("obs_fold", post + b"X-Folded: a\r\n b\r\nContent-Length: 2\r\n\r\n{}", 400),
            ("space_before_colon", post + b"Content-Length : 2\r\n\r\n{}", 400),
            ("bare_cr", post + b"X-Cr: a\rb\r\nContent-Length: 2\r\n\r\n{}", 400),
        ]
        k = 0
        while self.running():
            name, head, want = cases[k % len(cases)]
            k += 1
            try:
                answer, closed = raw_exchange(self.port, head + smuggled)
            except OSError as e:
                self.unexpected_answer("framing", f"{name}: {e}")
                continue
            got = statuses_of(answer)
            if got == [want] and closed:
                self.abuse.add("framing:" + str(want))
            else:
                self.unexpected_answer("framing", f"{name}: {got} closed={closed}")
            time.sleep(0.2)

    def idempotency_storm(self):
        n = 0
        while self.running():
            n += 1
            key = f"storm-{n}"
            job = {"type": "sleep", "name": "storm", "spec": {"seconds": 0}}
            answers = []

            def post():
                try:
                    status, data, _ = request(self.port, "POST", "/v1/jobs", job, {"Idempotency-Key": key})
                    answers.append((status, json.loads(data).get("id") if status in (200, 202) else None))
                except (OSError, http.client.HTTPException, ValueError) as e:
                    answers.append(("transport", str(e)))

            threads = [threading.Thread(target=post) for _ in range(16)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            ids = {i for s, i in answers if s in (200, 202)}
            if len(ids) == 1 and all(s in (200, 202) for s, _ in answers):
                self.abuse.add("idempotency_storm:one_job")
                with self.lock:
                    self.accepted[ids.pop()] = "sleep"
            else:
                self.unexpected_answer("idempotency_storm", f"{answers}")
                for i in ids:
                    with self.lock:
                        self.accepted[i] = "sleep"
            other = {"type": "sleep", "name": "storm", "spec": {"seconds": 0.01}}
            try:
                status, _, _ = request(self.port, "POST", "/v1/jobs", other, {"Idempotency-Key": key})
            except (OSError, http.client.HTTPException) as e:
                status = str(e)
            if status == 409:
                self.abuse.add("idempotency_storm:409")
            else:
                self.unexpected_answer("idempotency_storm", f"key reused for another job: {status}")
            time.sleep(0.5)

    def deep_json(self):
        body = b"[" * 100000 + b"]" * 100000
        while self.running():
            t = time.perf_counter()
            try:
                status, _, _ = request(self.port, "POST", "/v1/jobs", body)
            except (OSError, http.client.HTTPException) as e:
                status = str(e)
            ms = (time.perf_counter() - t) * 1e3
            if status == 400:
                self.abuse.add("deep_json:400")
            else:
                self.unexpected_answer("deep_json", f"{status} in {ms:.0f} ms")
            time.sleep(0.5)

    # ---- the run ----
    def run(self):
        status, data = self.valid_request("POST", "/v1/jobs", {"type": "sleep", "name": "canary",
                                                               "spec": {"seconds": 0}})
        if status != 202:
            raise RuntimeError(f"the canary job was not accepted: {status} {data!r}")
        canary = json.loads(data)["id"]
        threads = [threading.Thread(target=self.client, args=(k,)) for k in range(self.args.clients)]
        threads += [threading.Thread(target=f) for f in (
            self.health_prober, self.rss_sampler, self.chunked_oversize, self.slow_headers, self.slow_bodies,
            self.idempotency_storm, self.deep_json)]
        threads.append(threading.Thread(target=self.framing, args=(canary,)))
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        # Drain: every accepted job reaches a terminal state; a succeeded one has its result.
        # Each job is checked until it is terminal, then not again.
        lost, states = [], {}
        with self.lock:
            left = dict(self.accepted)
        last_progress, last_left = time.time(), None
        while left:
            unfinished = {}
            for jid, kind in left.items():
                status, data = self.valid_request("GET", "/v1/jobs/" + jid)
                if status == 404:
                    lost.append(jid)
                    continue
                state = json.loads(data)["status"] if status == 200 else None
                if state not in TERMINAL:
                    unfinished[jid] = kind
                    continue
                states[kind + ":" + state] = states.get(kind + ":" + state, 0) + 1
                if state != "succeeded" or self.valid_request("GET", "/v1/jobs/" + jid + "/result")[0] != 200:
                    lost.append(jid)  # a valid job that did not succeed has no result
            left = unfinished
            if not left or time.time() - last_progress > 60:
                break
            if last_left is None or len(left) < last_left:
                last_left, last_progress = len(left), time.time()
            time.sleep(1)
        unfinished = list(left)
        canary_status, _ = self.valid_request("GET", "/v1/jobs/" + canary)
        try:
            _, metrics, _ = request(self.port, "GET", "/metrics")
            refused = [line for line in metrics.decode().splitlines() if line.startswith("aga_http_refused_total")]
        except (OSError, http.client.HTTPException):
            refused = []
        alive = self.agad.proc.poll() is None
        rc = self.agad.stop()
        valid = self.valid.snapshot()
        valid_5xx = sum(v for k, v in valid.items() if k.isdigit() and int(k) >= 500)
        health = sorted(self.health_ms)
        pct = lambda p: round(health[min(len(health) - 1, int(p * len(health)))], 1) if health else None
        third = max(1, len(self.rss) // 3)
        report = {
            "minutes": self.args.minutes, "workers": self.args.workers, "clients": self.args.clients,
            "accepted": len(self.accepted), "states": dict(sorted(states.items())), "lost": len(lost),
            "unfinished": len(unfinished), "valid_requests": valid, "valid_5xx": valid_5xx,
            "abuse": self.abuse.snapshot(), "unexpected": self.unexpected,
            "canary_status": canary_status, "health_ms": {"n": len(health), "p50": pct(0.5), "p99": pct(0.99),
                                                          "max": pct(1.0), "failures": self.health_failures},
            "rss_kb": {"start": self.rss[0][1] if self.rss else None, "end": self.rss[-1][1] if self.rss else None,
                       "max": max(v for _, v in self.rss) if self.rss else None,
                       "median_first_third": sorted(v for _, v in self.rss[:third])[third // 2] if self.rss else None,
                       "median_last_third": sorted(v for _, v in self.rss[-third:])[third // 2] if self.rss else None,
                       "samples": self.rss},
            "refused_metrics": refused, "agad_alive_at_end": alive, "agad_exit": rc,
            "lost_ids": lost[:20], "unfinished_ids": unfinished[:20],
        }
        ok = (not lost and not unfinished and valid_5xx == 0 and not self.unexpected and canary_status == 200
              and alive and rc == 0 and self.health_failures == 0)
        report["verdict"] = "PASS" if ok else "FAIL"
        return ok, report


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("agad")
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--clients", type=int, default=2)
    ap.add_argument("--keep", help="keep agad's folder (its log and database) here")
    a = ap.parse_args()
    folder = tempfile.mkdtemp(prefix="aga_soak.")
    try:
        ok, report = Soak(a, folder).run()
        print(json.dumps(report), flush=True)
        if a.keep:
            shutil.copytree(folder, a.keep, dirs_exist_ok=True)
        return 0 if ok else 1
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
