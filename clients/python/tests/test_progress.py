"""progress_detail in the job status (docs/api.md): what a running job reports besides its
fraction, as the daemon serves it and the client draws it."""
import io
import json
import os
import time
import unittest

from aga_client import Client, describe_progress

from .daemon import Daemon

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE_DIR = os.environ.get("AGA_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.dirname(HERE))))


def example(name):
    with open(os.path.join(SOURCE_DIR, "examples", name + ".json")) as f:
        return json.load(f)


class ProgressDetailTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.daemon = Daemon("--workers", "1", "--progress-interval-ms", "20")
        cls.client = Client(cls.daemon.url)

    @classmethod
    def tearDownClass(cls):
        cls.daemon.stop()

    def details_of(self, job, key, want=3, timeout=120):
        """The distinct progress_detail documents seen while the job runs, until `want` of them
        carry `key` (then the job is cancelled) or the job ends."""
        c = self.client
        job_id = c.submit(job)
        seen, deadline = [], time.monotonic() + timeout
        while time.monotonic() < deadline:
            st = c.status(job_id)
            self.assertIn("progress_detail", st)
            d = st["progress_detail"]
            if st["status"] != "running":
                self.assertIsNone(d, st)  # only a running job has one
            if d and key in d and (not seen or seen[-1][key] != d[key]):
                seen.append(d)
                if len(seen) >= want:
                    break
            if st["status"] in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.02)
        if c.status(job_id)["status"] in ("queued", "running"):
            c.cancel(job_id)
        c.wait(job_id, timeout=60, progress=False)
        self.assertIsNone(c.status(job_id)["progress_detail"])
        return seen

    def test_optimize_reports_generation_best_and_evaluations(self):
        job = example("optimize_mars_9kms")
        job["spec"].update(population=20, neighbourhood=4, generations=400, seeds=[1])
        seen = self.details_of(job, "generation")
        self.assertGreaterEqual(len(seen), 2, seen)
        for a, b in zip(seen, seen[1:]):
            self.assertLess(a["generation"], b["generation"])
            self.assertLess(a["evaluations"], b["evaluations"])
        for d in seen:
            self.assertIsInstance(d["best"], float)
            self.assertEqual(d["generations"], 400)
            self.assertGreaterEqual(d["evaluations"], 20 * d["generation"])
            self.assertGreaterEqual(d["elapsed_s"], 0.0)
            self.assertTrue(d["eta_s"] is None or d["eta_s"] >= 0.0, d)
        text = describe_progress(seen[-1])
        self.assertIn("gen %d/400" % seen[-1]["generation"], text)
        self.assertIn("evals", text)

    def test_montecarlo_reports_samples(self):
        job = example("montecarlo_mars_drag_tracking")
        job["spec"]["samples"] = 2000
        seen = self.details_of(job, "samples_done", want=2)
        self.assertGreaterEqual(len(seen), 1, seen)
        for d in seen:
            self.assertEqual(d["samples"], 2000)
            self.assertLessEqual(d["samples_done"], 2000)
        self.assertIn("samples", describe_progress(seen[-1]))

    def test_sweep_counts_its_cases_in_the_store(self):
        job = {"type": "sweep", "spec": {
            "base": {"type": "sleep", "spec": {"seconds": 0.05}},
            "axes": [{"path": "seconds", "from": 0.05, "to": 0.1, "count": 40}],
            "outputs": ["summary.slept_s"]}}
        seen = self.details_of(job, "cases_done", want=3)
        self.assertGreaterEqual(len(seen), 2, seen)
        for a, b in zip(seen, seen[1:]):
            self.assertLess(a["cases_done"], b["cases_done"])
        for d in seen:
            self.assertEqual(d["cases"], 40)
            self.assertLessEqual(d["cases_failed"], d["cases_done"])
        self.assertIn("cases %d/40" % seen[-1]["cases_done"], describe_progress(seen[-1]))

    def test_describe_progress_draws_every_kind(self):
        self.assertEqual(describe_progress(None), "")
        self.assertEqual(describe_progress({"cases_done": 3, "cases": 10, "eta_s": 41.6}), "cases 3/10  ETA 42 s")
        self.assertEqual(describe_progress({"evaluations": 5, "evaluations_total": 9}), "evals 5/9")


if __name__ == "__main__":
    unittest.main()
