"""Submit-to-result latency of small jobs against a running agad (docs/service.md, Performance).

    PYTHONPATH=clients/python python3 clients/python/bench_latency.py [--url URL] [--n 30] [JOB.json]

For each of N submissions: POST, poll the status every 0.5 ms until finished, GET the result.
Prints the median and 90th percentile of the total, of the job's own run time (started_at to
finished_at, as the daemon recorded it) and of their difference, the service's overhead.
"""
import argparse
import datetime
import json
import os
import statistics
import time

from aga_client import Client

HERE = os.path.dirname(os.path.abspath(__file__))


def _ts(text):
    return datetime.datetime.strptime(text, "%Y-%m-%dT%H:%M:%S.%fZ").replace(
        tzinfo=datetime.timezone.utc).timestamp()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", default=os.environ.get("AGA_URL", "http://127.0.0.1:8470"))
    ap.add_argument("--token", default=os.environ.get("AGA_TOKEN"))
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("job", nargs="?", default=os.path.join(HERE, "..", "..", "examples", "mars_9kms.json"))
    args = ap.parse_args()
    with open(args.job, encoding="utf-8") as f:
        job = json.load(f)
    if job.get("type") == "compare":
        job["type"] = "simulate"  # one pass: the smallest job of docs/api.md
    c = Client(args.url, token=args.token)
    total, run = [], []
    for _ in range(args.n):
        t0 = time.perf_counter()
        job_id = c.submit(job)
        while True:  # a fixed, tight poll: wait() backs off, which would measure the client
            st = c.status(job_id)
            if st["status"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.0005)
        c.result(job_id)
        total.append((time.perf_counter() - t0) * 1e3)
        run.append((_ts(st["finished_at"]) - _ts(st["started_at"])) * 1e3)
    over = [a - b for a, b in zip(total, run)]

    def q(v):
        v = sorted(v)
        return statistics.median(v), v[min(len(v) - 1, int(0.9 * len(v)))]

    for label, v in (("total", total), ("job run", run), ("overhead", over)):
        print("%-9s median %7.1f ms   p90 %7.1f ms" % ((label,) + q(v)))


if __name__ == "__main__":
    main()
