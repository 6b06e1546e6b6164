"""The pipeline helpers (docs/studies.md, "Sweep") against a real agad: batch submission, waiting
for many, a sweep's table as rows, dicts, CSV and (when installed) pandas."""
import io
import unittest

from aga_client import AgaError, Client

from .daemon import Daemon


def sleep_job(seconds, fail=False):
    return {"type": "sleep", "spec": {"seconds": seconds, "fail": fail}}


class StudiesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.daemon = Daemon("--workers", "2")
        cls.client = Client(cls.daemon.url)

    @classmethod
    def tearDownClass(cls):
        cls.daemon.stop()

    def test_submit_many_wait_many_and_replay(self):
        jobs = [sleep_job(0.05 * i) for i in range(4)]
        keys = ["batch-%d" % i for i in range(4)]
        ids = self.client.submit_many(jobs, keys)
        self.assertEqual(len(set(ids)), 4)
        self.assertEqual(self.client.submit_many(jobs, keys), ids)  # a retry creates nothing
        stream = io.StringIO()
        done = self.client.wait_many(ids, stream=stream)
        self.assertEqual([d["status"] for d in done], ["succeeded"] * 4)
        with self.assertRaises(AgaError) as e:
            self.client.submit_many([sleep_job(0.1), sleep_job(-1)])
        self.assertEqual(e.exception.status, 400)
        self.assertTrue(e.exception.document["error"]["field"].startswith("[1].job"))

    def test_sweep_table_rows_csv_and_pandas(self):
        sweep = {"type": "sweep", "spec": {
            "base": sleep_job(0.0),
            "axes": [{"path": "seconds", "values": [0.0, 0.01]}, {"path": "fail", "values": [False, True]}],
            "outputs": ["summary.slept_s"]}}
        [job_id] = self.client.submit_many([sweep])
        self.client.wait_many([job_id], progress=False)
        table = self.client.table(job_id)
        self.assertEqual(table.columns, ["seconds", "fail", "summary.slept_s", "status", "error"])
        rows = list(table)
        self.assertEqual(len(rows), 4)
        self.assertEqual(rows[1]["status"], "failed")
        self.assertEqual(rows[1]["error"], "sleep job asked to fail")
        self.assertEqual(rows[2]["summary.slept_s"], 0.01)
        self.assertTrue(table.to_csv().startswith("seconds,fail,summary.slept_s,status,error\n"))
        self.assertTrue(self.client.table_csv(job_id).startswith("seconds,fail,"))
        self.assertEqual(self.client.case_result(job_id, 2)["summary"]["slept_s"], 0.01)
        self.assertEqual([c["status"] for c in self.client.cases(job_id)],
                         ["succeeded", "failed", "succeeded", "failed"])
        try:
            import pandas  # noqa: F401
        except ImportError:
            with self.assertRaises(ImportError):
                table.to_pandas()
        else:
            df = table.to_pandas()
            self.assertEqual(list(df.columns), table.columns)
            self.assertEqual(len(df), 4)


if __name__ == "__main__":
    unittest.main()
