"""End-to-end tests of aga_client against a real agad."""
import io
import json
import os
import subprocess
import sys
import tempfile
import unittest
import urllib.error

from aga_client import AgaError, AgaWarning, Client

from .daemon import Daemon

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE_ROOT = os.path.dirname(HERE)
SOURCE_DIR = os.environ.get("AGA_SOURCE_DIR", os.path.dirname(os.path.dirname(PACKAGE_ROOT)))


def sleep_spec(seconds, fail=False):
    spec = {"seconds": seconds}
    if fail:
        spec["fail"] = True
    return spec


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.daemon = Daemon("--workers", "2")
        cls.client = Client(cls.daemon.url)

    @classmethod
    def tearDownClass(cls):
        cls.daemon.stop()

    def test_submit_wait_result_and_trajectory(self):
        c = self.client
        job_id = c.submit("sleep", sleep_spec(0.1), name="py")
        st = c.wait(job_id, timeout=60, progress=False)
        self.assertEqual(st["status"], "succeeded")
        self.assertEqual(st["name"], "py")
        self.assertEqual(c.status(job_id)["progress"], 1.0)
        self.assertEqual(c.result(job_id)["summary"]["slept_s"], 0.1)
        rows = c.trajectory(job_id)
        self.assertEqual(len(rows), 11)
        self.assertEqual(sorted(rows[0]), ["fraction", "t_s"])
        csv = c.trajectory(job_id, format="csv")
        self.assertTrue(csv.startswith("t_s,fraction\n"))
        self.assertEqual(len(csv.strip().splitlines()), 12)

    def test_warnings_are_raised(self):
        # A speed typed in km/s: accepted (202) with a warning naming the field, raised by submit.
        with open(os.path.join(SOURCE_DIR, "examples", "mars_9kms.json")) as f:
            job = json.load(f)
        job["spec"]["initial_state"]["velocity_mps"] = 9
        with self.assertWarns(AgaWarning) as caught:
            job_id = self.client.submit(job)
        self.assertIn("speed_below_circular", str(caught.warning))
        self.assertIn("spec.initial_state.velocity_mps", str(caught.warning))
        self.assertEqual(self.client.wait(job_id, timeout=60, progress=False)["status"], "succeeded")
        codes = [w["code"] for w in self.client.result(job_id)["warnings"]]
        self.assertIn("speed_below_circular", codes)
        # The summary: the warnings first, then the headline with units.
        text = self.client.summary(job_id)
        lines = text.split("\n")
        self.assertTrue(lines[0].startswith("warning: "), text)
        self.assertIn("[spec.initial_state.velocity_mps]", lines[0])
        self.assertTrue(any(l.startswith("AGA peak load: ") and l.endswith(" g0") for l in lines), text)

    def test_submit_accepts_a_whole_job_document(self):
        job_id = self.client.submit({"type": "sleep", "name": "doc", "spec": sleep_spec(0)})
        self.assertEqual(self.client.wait(job_id, timeout=60, progress=False)["name"], "doc")

    def test_errors_carry_the_server_document(self):
        with self.assertRaises(AgaError) as ctx:
            self.client.submit("sleep", {"seconds": "ten"})
        e = ctx.exception
        self.assertEqual(e.status, 400)
        self.assertEqual(e.code, "invalid_job")
        self.assertEqual(e.field, "spec.seconds")
        self.assertEqual(e.document["error"]["field"], "spec.seconds")
        with self.assertRaises(AgaError) as ctx:
            self.client.submit("warp", {})
        self.assertEqual(ctx.exception.field, "type")
        with self.assertRaises(AgaError) as ctx:
            self.client.status("0123456789abcdef0123456789abcdef")
        self.assertEqual(ctx.exception.status, 404)
        with self.assertRaises(ValueError):
            self.client.submit("sleep", {"seconds": float("nan")})

    def test_result_of_an_unfinished_job_is_409(self):
        job_id = self.client.submit("sleep", sleep_spec(60))
        with self.assertRaises(AgaError) as ctx:
            self.client.result(job_id)
        self.assertEqual(ctx.exception.status, 409)
        self.assertEqual(ctx.exception.code, "not_finished")
        self.assertEqual(self.client.cancel(job_id)["status"], "cancelled")
        self.assertEqual(self.client.status(job_id)["status"], "cancelled")

    def test_failed_job(self):
        job_id = self.client.submit("sleep", sleep_spec(0, fail=True))
        st = self.client.wait(job_id, timeout=60, progress=False)
        self.assertEqual(st["status"], "failed")
        self.assertEqual(st["error"]["code"], "run_failed")
        with self.assertRaises(AgaError) as ctx:
            self.client.run("sleep", sleep_spec(0, fail=True), timeout=60)
        self.assertEqual(ctx.exception.code, "job_failed")

    def test_wait_times_out(self):
        job_id = self.client.submit("sleep", sleep_spec(60))
        with self.assertRaises(TimeoutError):
            self.client.wait(job_id, timeout=0.2, progress=False)
        self.client.cancel(job_id)

    def test_progress_bar_on_a_terminal(self):
        class Tty(io.StringIO):
            def isatty(self):
                return True

        out = Tty()
        job_id = self.client.submit("sleep", sleep_spec(0.2))
        self.client.wait(job_id, timeout=60, stream=out)
        self.assertIn("100.0%", out.getvalue())
        self.assertIn("succeeded", out.getvalue())
        quiet = io.StringIO()  # not a terminal: no bar
        self.client.wait(job_id, timeout=60, stream=quiet)
        self.assertEqual(quiet.getvalue(), "")

    def test_list_and_results_filters(self):
        ids = [self.client.submit("sleep", sleep_spec(0), name="listed-%d" % i) for i in range(3)]
        for i in ids:
            self.client.wait(i, timeout=60, progress=False)
        jobs = self.client.list(type="sleep", status="succeeded", limit=1000)
        listed = [j["id"] for j in jobs if j["id"] in ids]
        self.assertEqual(listed, list(reversed(ids)))  # newest first
        self.assertEqual(len(self.client.list(limit=2)), 2)
        rows = self.client.results(name="listed-1")
        self.assertEqual([r["id"] for r in rows], [ids[1]])
        self.assertEqual(rows[0]["summary"]["slept_s"], 0)

    def test_idempotency_key(self):
        a = self.client.submit("sleep", sleep_spec(0), idempotency_key="py-key-1")
        b = self.client.submit("sleep", sleep_spec(0), idempotency_key="py-key-1")
        self.assertEqual(a, b)

    def test_delete_purges(self):
        job_id = self.client.submit("sleep", sleep_spec(0))
        self.client.wait(job_id, timeout=60, progress=False)
        self.assertTrue(self.client.delete(job_id)["deleted"])
        with self.assertRaises(AgaError) as ctx:
            self.client.status(job_id)
        self.assertEqual(ctx.exception.status, 404)

    def test_command_line_submit_wait(self):
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
            json.dump({"type": "sleep", "name": "cli", "spec": sleep_spec(0.05)}, f)
        try:
            env = dict(os.environ, AGA_URL=self.daemon.url, PYTHONPATH=PACKAGE_ROOT)
            out = subprocess.run([sys.executable, "-m", "aga_client", "submit", f.name, "--wait"],
                                 capture_output=True, text=True, env=env, timeout=120)
            self.assertEqual(out.returncode, 0, out.stderr)
            self.assertEqual(json.loads(out.stdout)["summary"]["slept_s"], 0.05)
            bad = subprocess.run([sys.executable, "-m", "aga_client", "status", "nope"],
                                 capture_output=True, text=True, env=env, timeout=120)
            self.assertEqual(bad.returncode, 2)
            self.assertIn("not_found", bad.stderr)
        finally:
            os.unlink(f.name)

    def test_curl_scripts(self):
        import shutil
        # scripts/setup.sh installs curl: a machine without it is set up wrong, which must fail.
        self.assertTrue(shutil.which("curl") and shutil.which("bash"), "curl or bash missing")
        env = dict(os.environ, AGA_URL=self.daemon.url)
        for script, args, key in (("sleep.sh", ["0.05"], "summary"), ("simulate.sh", [], "summary"),
                                  ("compare.sh", [], "aga")):
            path = os.path.join(SOURCE_DIR, "clients", "curl", script)
            out = subprocess.run(["bash", path] + args, capture_output=True, text=True, env=env, timeout=120)
            self.assertEqual(out.returncode, 0, script + ": " + out.stderr)
            self.assertIn(key, json.loads(out.stdout), script)

    def test_example_compare_job(self):
        path = os.path.join(SOURCE_DIR, "examples", "mars_9kms.json")
        self.assertTrue(os.path.exists(path), "examples/mars_9kms.json is missing")
        with open(path, encoding="utf-8") as f:
            job = json.load(f)
        result = self.client.run(job, timeout=120)
        self.assertIn("ga", result)
        self.assertIn("aga", result)
        rows = self.client.results(type="compare", body="Mars")
        self.assertTrue(rows)
        self.assertIn("exit_reason", rows[0])


class OpenApiTest(unittest.TestCase):
    """Every route and method api/openapi.yaml names is one the daemon serves (read with a
    regular expression: the standard library has no YAML parser)."""

    def test_every_operation_has_a_unique_operation_id(self):
        import re
        path = os.path.join(SOURCE_DIR, "api", "openapi.yaml")
        with open(path, encoding="utf-8") as f:
            lines = f.read().split("\n")
        ids, operations = [], 0
        for i, line in enumerate(lines):
            if re.match(r"^    (get|post|delete|put|patch):\s*$", line):
                operations += 1
                # the operationId is the operation's first key (generated clients name methods by it)
                m = re.match(r"^      operationId: (\w+)\s*$", lines[i + 1] if i + 1 < len(lines) else "")
                self.assertTrue(m, "operation at line %d has no operationId" % (i + 1))
                ids.append(m.group(1))
        self.assertGreaterEqual(operations, 10)
        self.assertEqual(len(ids), len(set(ids)), ids)

    def test_documented_routes_exist(self):
        import re
        import urllib.request
        path = os.path.join(SOURCE_DIR, "api", "openapi.yaml")
        self.assertTrue(os.path.exists(path), "api/openapi.yaml is missing")
        routes, current = [], None
        with open(path, encoding="utf-8") as f:
            for line in f:
                m = re.match(r"^  (/\S*):\s*$", line)
                if m:
                    current = m.group(1)
                    continue
                m = re.match(r"^    (get|post|delete|put|patch):", line)
                if m and current:
                    routes.append((m.group(1).upper(), current))
        self.assertGreaterEqual(len(routes), 10)
        d = Daemon("--workers", "1")
        try:
            c = Client(d.url)
            for method, route in routes:
                job_id = c.submit("sleep", sleep_spec(0))
                c.wait(job_id, timeout=60, progress=False)
                url = d.url + route.replace("{id}", job_id).replace("{name}", "mars_9kms").replace(
                    "{file}", "app.js").replace("{k}", "0").replace("{type}", "simulate")
                body = json.dumps({"type": "sleep", "spec": sleep_spec(0)}).encode() if method == "POST" else None
                req = urllib.request.Request(url, data=body, method=method)
                try:
                    with urllib.request.urlopen(req, timeout=30) as resp:
                        status = resp.status
                except urllib.error.HTTPError as e:
                    status = e.code
                    # A 404 about the resource (a sleep job has no table, no case 0) is not a
                    # missing route; the router's own 404 says "no route".
                    try:
                        message = json.loads(e.read()).get("error", {}).get("message", "")
                    except ValueError:
                        message = ""
                    if status == 404 and route != "/assets/{file}" and not message.startswith("no route"):
                        status = 200
                if status == 404 and route == "/assets/{file}":
                    # no assets without a built viewer (no Node.js); the page says so
                    with urllib.request.urlopen(d.url + "/", timeout=30) as resp:
                        self.assertIn("viewer is not built", resp.read().decode())
                    continue
                self.assertNotIn(status, (404, 405), "%s %s" % (method, route))
        finally:
            d.stop()


class TokenTest(unittest.TestCase):
    def test_token(self):
        d = Daemon("--workers", "1", "--token", "py-secret")
        try:
            self.assertEqual(Client(d.url).health()["status"], "ok")
            with self.assertRaises(AgaError) as ctx:
                Client(d.url).list()
            self.assertEqual(ctx.exception.status, 401)
            with self.assertRaises(AgaError):
                Client(d.url, token="wrong").list()
            self.assertEqual(Client(d.url, token="py-secret").list(), [])
        finally:
            d.stop()

    def test_unreachable_daemon(self):
        with self.assertRaises(AgaError) as ctx:
            Client("http://127.0.0.1:9", timeout=5).health()
        self.assertEqual(ctx.exception.status, 0)
        self.assertEqual(ctx.exception.code, "connection_failed")


if __name__ == "__main__":
    unittest.main()
