#!/usr/bin/env python3
"""Soak and crash loop against a real agad (docs/reliability.md, "Soak and crash loops").

Clients submit short sleep jobs (some failing, some with Idempotency-Keys), poll, cancel and
purge for SECONDS while agad is SIGKILLed and restarted at random intervals (--kill-every S on
average; 0: never). At the end agad is restarted once more, everything still queued finishes, and
every accepted job is accounted for: present with a final state (succeeded, failed, cancelled),
or purged by a client. RSS is sampled while running; the report gives its first and last thirds.

    soak.py AGAD SECONDS [--kill-every S] [--clients N] [--workers N]
"""
import argparse
import http.client
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time


class Agad:
    def __init__(self, binary, folder, workers):
        self.binary, self.folder, self.workers = binary, folder, workers
        self.proc, self.port = None, None
        self.restarts = 0

    def start(self):
        log = open(os.path.join(self.folder, "agad.log"), "a")
        port = self.port or 0
        self.proc = subprocess.Popen(
            [self.binary, "--listen", f"127.0.0.1:{port}", "--db", os.path.join(self.folder, "soak.db"),
             "--workers", str(self.workers), "--shutdown-grace-s", "2"], stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        for line in self.proc.stdout:
            log.write(line)
            if '"listening"' in line:
                self.port = json.loads(line)["port"]
                break
        threading.Thread(target=lambda: [log.write(l) for l in self.proc.stdout], daemon=True).start()

    def kill9(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()
        self.restarts += 1

    def rss_kb(self):
        try:
            for line in open(f"/proc/{self.proc.pid}/status"):
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        except OSError:
            return None


def request(agad, method, path, body=None, headers=None):
    c = http.client.HTTPConnection("127.0.0.1", agad.port, timeout=10)
    try:
        c.request(method, path, body=json.dumps(body) if body is not None else None,
                  headers={"Content-Type": "application/json", **(headers or {})})
        r = c.getresponse()
        return r.status, r.read()
    finally:
        c.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("agad")
    ap.add_argument("seconds", type=float)
    ap.add_argument("--kill-every", type=float, default=3.0)
    ap.add_argument("--clients", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    rnd = random.Random(13)
    with tempfile.TemporaryDirectory() as folder:
        agad = Agad(a.agad, folder, a.workers)
        agad.start()
        accepted, purged, lock = {}, set(), threading.Lock()
        errors = {"5xx": 0, "503": 0, "transport": 0}
        stop = time.time() + a.seconds
        rss = []

        def client(k):
            r = random.Random(k)
            n = 0
            while time.time() < stop:
                n += 1
                try:
                    job = {"type": "sleep", "spec": {"seconds": r.choice([0, 0.05, 0.2, 1.0]),
                                                     "fail": r.random() < 0.1}}
                    headers = {"Idempotency-Key": f"c{k}-{n // 2}"} if r.random() < 0.2 else {}
                    status, text = request(agad, "POST", "/v1/jobs", job, headers)
                    if status >= 500 and status != 503:
                        errors["5xx"] += 1
                    if status == 503:
                        errors["503"] += 1
                    if status == 202:
                        with lock:
                            accepted[json.loads(text)["id"]] = True
                    with lock:
                        ids = list(accepted)
                    if ids:
                        jid = r.choice(ids)
                        roll = r.random()
                        if roll < 0.15:
                            status, _ = request(agad, "DELETE", "/v1/jobs/" + jid)
                        elif roll < 0.25:
                            # Recorded before sending: a kill may lose the reply of a purge
                            # that happened, and its job then rightly answers 404.
                            with lock:
                                purged.add(jid)
                            status, _ = request(agad, "DELETE", "/v1/jobs/" + jid + "?purge=1")
                        else:
                            status, _ = request(agad, "GET", "/v1/jobs/" + jid)
                        if status >= 500 and status != 503:
                            errors["5xx"] += 1
                except (OSError, http.client.HTTPException):
                    errors["transport"] += 1  # agad was being killed: expected, counted
                    time.sleep(0.05)

        threads = [threading.Thread(target=client, args=(k,)) for k in range(a.clients)]
        for t in threads:
            t.start()
        next_kill = time.time() + (rnd.expovariate(1 / a.kill_every) if a.kill_every > 0 else 1e18)
        while time.time() < stop:
            time.sleep(0.2)
            v = agad.rss_kb()
            if v:
                rss.append((time.time(), v))
            if time.time() >= next_kill:
                agad.kill9()
                agad.start()
                next_kill = time.time() + rnd.expovariate(1 / a.kill_every)
        for t in threads:
            t.join()
        # Drain: everything accepted reaches a final state (or was purged).
        # The queue left by the clients drains at the workers' pace: wait while it shrinks.
        missing, unfinished, finished = [], [], {}
        last_progress, last_count = time.time(), None
        while time.time() - last_progress < 30:
            missing, unfinished, finished = [], [], {}
            for jid in list(accepted):
                status, text = request(agad, "GET", "/v1/jobs/" + jid)
                if status == 404:
                    if jid not in purged:
                        missing.append(jid)
                elif json.loads(text)["status"] not in ("succeeded", "failed", "cancelled"):
                    unfinished.append(jid)
                else:
                    state = json.loads(text)["status"]
                    finished[state] = finished.get(state, 0) + 1
            if not unfinished:
                break
            if last_count is None or len(unfinished) < last_count:
                last_count, last_progress = len(unfinished), time.time()
            time.sleep(1)
        agad.proc.terminate()
        agad.proc.wait(30)
        third = max(1, len(rss) // 3)
        first = sorted(v for _, v in rss[:third])
        last = sorted(v for _, v in rss[-third:])
        report = {
            "seconds": a.seconds, "kills": agad.restarts, "accepted": len(accepted), "purge_requests": len(purged),
            "finished": finished, "missing": len(missing), "unfinished": len(unfinished),
            "http_5xx": errors["5xx"], "http_503_queue_full": errors["503"],
            "transport_errors_during_kills": errors["transport"],
            "rss_kb_start": rss[0][1] if rss else None, "rss_kb_end": rss[-1][1] if rss else None,
            "rss_kb_max": max(v for _, v in rss) if rss else None,
            "rss_median_kb_first_third": first[len(first) // 2] if first else None,
            "rss_median_kb_last_third": last[len(last) // 2] if last else None,
        }
        print(json.dumps(report))
        return 0 if not missing and not unfinished and errors["5xx"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
