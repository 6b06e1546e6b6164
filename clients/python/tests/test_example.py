"""clients/python/examples/ga_aga_study.py, the notebook-style example, end to end against a
fresh agad: it must run, and (with matplotlib) write its plots."""
import os
import subprocess
import sys
import tempfile
import unittest

from .daemon import Daemon

HERE = os.path.dirname(os.path.abspath(__file__))
EXAMPLE = os.path.join(os.path.dirname(HERE), "examples", "ga_aga_study.py")


class ExampleTest(unittest.TestCase):
    def test_the_study_example_runs(self):
        d = Daemon("--workers", "2")
        try:
            with tempfile.TemporaryDirectory() as out:
                env = dict(os.environ, AGA_URL=d.url)
                r = subprocess.run([sys.executable, EXAMPLE, "--out", out], capture_output=True, text=True, env=env,
                                   timeout=600)
                self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
                self.assertIn("velocity bending", r.stdout)
                self.assertTrue(os.path.getsize(os.path.join(out, "sweep.csv")) > 0)
                try:
                    import matplotlib  # noqa: F401
                except ImportError:
                    return
                for png in ("passes.png", "sweep.png"):
                    with open(os.path.join(out, png), "rb") as f:
                        self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", png)
        finally:
            d.stop()


if __name__ == "__main__":
    unittest.main()
