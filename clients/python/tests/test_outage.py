"""The client through an outage of agad's job store: 503 store_unavailable is retried with
backoff (Retry-After), a submission keeps one Idempotency-Key across its retries, and the error is
StoreUnavailable once the budget is spent."""
import http.server
import json
import os
import threading
import time
import unittest

from aga_client import AgaError, Client, StoreUnavailable

from .daemon import Daemon


class FlakyStore(http.server.BaseHTTPRequestHandler):
    """Answers the first `outage` requests with 503 store_unavailable, then as agad would."""
    outage = 2
    seen = []

    def log_message(self, *args):
        pass

    def _answer(self, status, doc, retry_after=None):
        body = json.dumps(doc).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        if retry_after is not None:
            self.send_header("Retry-After", retry_after)
        self.end_headers()
        self.wfile.write(body)

    def do_POST(self):
        self.rfile.read(int(self.headers.get("Content-Length", "0")))
        FlakyStore.seen.append(("POST", self.path, self.headers.get("Idempotency-Key")))
        if len(FlakyStore.seen) <= FlakyStore.outage:
            self._answer(503, {"error": {"code": "store_unavailable", "message": "down"}}, "0")
        else:
            self._answer(202, {"id": "j1", "status": "queued", "warnings": []})

    def do_GET(self):
        FlakyStore.seen.append(("GET", self.path, None))
        self._answer(503, {"error": {"code": "queue_full", "message": "full"}}, "0")


class RetryTest(unittest.TestCase):
    def setUp(self):
        FlakyStore.seen = []
        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), FlakyStore)
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        self.url = "http://127.0.0.1:%d" % self.server.server_address[1]

    def tearDown(self):
        self.server.shutdown()
        self.server.server_close()

    def test_submission_is_retried_under_one_key(self):
        c = Client(self.url, retry_for=10)
        self.assertEqual(c.submit("sleep", {"seconds": 0}), "j1")
        self.assertEqual(c.store_retries, 2)
        keys = {k for (_, _, k) in FlakyStore.seen}
        self.assertEqual(len(FlakyStore.seen), 3)
        self.assertEqual(len(keys), 1)  # the same key each time, so the job is stored once
        self.assertTrue(next(iter(keys)).startswith("py-"))

    def test_no_retry_budget_raises_at_once(self):
        c = Client(self.url, retry_for=0)
        with self.assertRaises(StoreUnavailable) as ctx:
            c.submit("sleep", {"seconds": 0})
        self.assertEqual(ctx.exception.status, 503)
        self.assertEqual(ctx.exception.retry_after, 0.0)
        self.assertEqual(len(FlakyStore.seen), 1)

    def test_other_503s_are_not_store_outages(self):
        # queue_full is the caller's to handle (it may mean: submit less), not retried here.
        c = Client(self.url, retry_for=10)
        with self.assertRaises(AgaError) as ctx:
            c.list()
        self.assertNotIsInstance(ctx.exception, StoreUnavailable)
        self.assertEqual(ctx.exception.code, "queue_full")
        self.assertEqual(len(FlakyStore.seen), 1)


class RealOutageTest(unittest.TestCase):
    def test_removed_database_gives_store_unavailable_after_the_budget(self):
        d = Daemon("--workers", "1", "--heartbeat-ms", "200")
        try:
            c = Client(d.url, retry_for=1.0)
            self.assertEqual(c.ready()["status"], "ready")
            for suffix in ("", "-wal", "-shm"):
                path = os.path.join(d.dir.name, "aga.db" + suffix)
                if os.path.exists(path):
                    os.remove(path)
            t0 = time.monotonic()
            with self.assertRaises(StoreUnavailable) as ctx:
                c.submit("sleep", {"seconds": 0})
            waited = time.monotonic() - t0
            self.assertGreaterEqual(waited, 1.0)
            self.assertLess(waited, 5.0)
            self.assertGreaterEqual(c.store_retries, 1)
            self.assertEqual(ctx.exception.code, "store_unavailable")
            self.assertEqual(c.health()["store"]["status"], "unavailable")
            with self.assertRaises(StoreUnavailable):
                Client(d.url, retry_for=0).ready()
        finally:
            d.stop()


if __name__ == "__main__":
    unittest.main()
