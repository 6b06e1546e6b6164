"""The client as a package: error classes, the kept connection, and `pip install` into a fresh
venv of every Python 3.11+ on the machine with nothing downloaded (the in-tree build backend)."""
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


def _interpreters():
    """Every distinct Python 3.11+ here that can make a venv: Debian's and whatever `python3` is
    first on PATH (pyenv's on a developer's machine), so the install is tried with each."""
    found = []
    for candidate in ("/usr/bin/python3", shutil.which("python3"), sys.executable):
        if not candidate or not os.path.exists(candidate):
            continue
        probe = subprocess.run([candidate, "-c", "import sys, venv, ensurepip; print(sys.version_info >= (3, 11), "
                                "sys.base_prefix)"], capture_output=True, text=True)
        if probe.returncode != 0 or not probe.stdout.startswith("True"):
            continue
        if probe.stdout not in [p for _, p in found]:  # the same installation under two names
            found.append((candidate, probe.stdout))
    return [c for c, _ in found]


class InstallTest(unittest.TestCase):
    """`python3 -m pip install ./clients/python` into a fresh venv, as the README says: no
    `--system-site-packages`, no setuptools or `wheel` package, no index (the in-tree backend)."""

    def test_pip_installs_in_a_fresh_venv_with_every_python(self):
        interpreters = _interpreters()
        if not interpreters:
            self.skipTest("no Python 3.11+ with venv and ensurepip (Debian: python3-venv)")
        # Without the test's PYTHONPATH, so that the venv imports what pip installed.
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        for python in interpreters:
            with self.subTest(python=python), tempfile.TemporaryDirectory() as work:
                venv = os.path.join(work, "venv")
                subprocess.run([python, "-m", "venv", venv], check=True, env=env)
                src = os.path.join(work, "src")
                shutil.copytree(PACKAGE_ROOT, src,
                                ignore=shutil.ignore_patterns("tests", "__pycache__", "*.egg-info", "build"))
                # --no-index only so that a regression fails at once instead of waiting on a network.
                pip = subprocess.run([os.path.join(venv, "bin", "python"), "-m", "pip", "install", "--no-index",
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
                # The build leaves nothing in the source tree (no build/, no *.egg-info).
                left = sorted(set(os.listdir(src)) - set(os.listdir(PACKAGE_ROOT)))
                self.assertEqual(left, [], "the build wrote into the source tree")
                uninstall = subprocess.run([os.path.join(venv, "bin", "python"), "-m", "pip", "uninstall", "-y",
                                            "aga_client"], capture_output=True, text=True, env=env)
                self.assertEqual(uninstall.returncode, 0, uninstall.stdout + uninstall.stderr)
                self.assertFalse(os.path.exists(script), "the uninstall left the console script (RECORD)")


if __name__ == "__main__":
    unittest.main()
