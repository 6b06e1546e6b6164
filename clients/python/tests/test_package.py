"""The client as a package: error classes, the kept connection, and `pip install` on Debian
with only Debian's packages (python3-setuptools as the build backend, no index)."""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

from aga_client import AgaError, Client, Conflict, InvalidJob, NotFound, Unauthorized

from .daemon import Daemon

PACKAGE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class ErrorsAndConnectionTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.daemon = Daemon("--workers", "1", "--token", "pkg-secret")

    @classmethod
    def tearDownClass(cls):
        cls.daemon.stop()

    def test_each_status_has_its_class(self):
        with Client(self.daemon.url, token="pkg-secret") as c:
            with self.assertRaises(InvalidJob) as ctx:
                c.submit("sleep", {"seconds": 601})
            self.assertEqual(ctx.exception.field, "spec.seconds")
            self.assertIsInstance(ctx.exception, AgaError)  # one except clause still catches all
            with self.assertRaises(NotFound):
                c.status("0" * 32)
            job_id = c.submit("sleep", {"seconds": 30})
            with self.assertRaises(Conflict):
                c.result(job_id)
            c.cancel(job_id)
        with self.assertRaises(Unauthorized):
            Client(self.daemon.url, token="wrong").list()

    def test_one_connection_is_kept_and_closed_by_the_context_manager(self):
        with Client(self.daemon.url, token="pkg-secret") as c:
            for _ in range(20):
                c.health()
                c.list(limit=1)
            self.assertEqual(c.connections_opened, 1)
        self.assertIsNone(c._conn)
        c.health()  # a closed client opens a new connection when used again
        self.assertEqual(c.connections_opened, 2)
        c.close()


class InstallTest(unittest.TestCase):
    def test_pip_installs_with_debian_packages_only(self):
        python = "/usr/bin/python3"
        probe = subprocess.run([python, "-c", "import venv, ensurepip, setuptools"], capture_output=True)
        if probe.returncode != 0:
            self.skipTest("Debian's python3-venv / python3-setuptools are not installed")
        # Without the test's PYTHONPATH, so that the venv imports what pip installed.
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        with tempfile.TemporaryDirectory() as work:
            venv = os.path.join(work, "venv")
            # --system-site-packages: the venv sees Debian's setuptools (and matplotlib).
            subprocess.run([python, "-m", "venv", "--system-site-packages", venv], check=True)
            src = os.path.join(work, "src")
            shutil.copytree(PACKAGE_ROOT, src, ignore=shutil.ignore_patterns("tests", "__pycache__", "*.egg-info",
                                                                             "build"))
            pip = subprocess.run([os.path.join(venv, "bin", "pip"), "install", "--no-index", "--no-build-isolation",
                                  "--quiet", src], capture_output=True, text=True, env=env)
            self.assertEqual(pip.returncode, 0, pip.stdout + pip.stderr)
            script = os.path.join(venv, "bin", "aga-client")
            self.assertTrue(os.path.exists(script), "no aga-client console script")
            out = subprocess.run([script, "--help"], capture_output=True, text=True, env=env)
            self.assertEqual(out.returncode, 0, out.stderr)
            self.assertIn("aga-client", out.stdout)
            check = subprocess.run([os.path.join(venv, "bin", "python"), "-c",
                                    "import aga_client, os; d = os.path.dirname(aga_client.__file__); "
                                    "print(os.path.exists(os.path.join(d, 'py.typed')), d)"],
                                   capture_output=True, text=True, cwd=work, env=env)
            self.assertTrue(check.stdout.startswith("True " + venv), check.stdout + check.stderr)


if __name__ == "__main__":
    unittest.main()
