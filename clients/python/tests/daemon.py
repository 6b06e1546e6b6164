"""Starts a real agad (path from $AGAD) on an ephemeral port with a temporary database."""
import json
import os
import subprocess
import tempfile
import time


class Daemon:
    def __init__(self, *args):
        self.dir = tempfile.TemporaryDirectory(prefix="aga_client_test_")
        self.log_path = os.path.join(self.dir.name, "agad.log")
        binary = os.environ.get("AGAD")
        if not binary or not os.access(binary, os.X_OK):
            raise RuntimeError("set AGAD to the agad binary (ctest does)")
        self._log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(
            [binary, "--listen", "127.0.0.1:0", "--db", os.path.join(self.dir.name, "aga.db")] + list(args),
            stdout=subprocess.DEVNULL, stderr=self._log)
        # A deadline that only guards against a hang; start-up takes milliseconds.
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            for event in self.events("listening"):
                self.url = "http://127.0.0.1:%d" % event["port"]
                return
            if self.proc.poll() is not None:
                raise RuntimeError("agad exited:\n" + self.log())
            time.sleep(0.005)
        raise RuntimeError("agad did not start:\n" + self.log())

    def log(self):
        with open(self.log_path, encoding="utf-8", errors="replace") as f:
            return f.read()

    def events(self, name):
        out = []
        for line in self.log().splitlines():
            try:
                doc = json.loads(line)
            except ValueError:
                continue
            if doc.get("event") == name:
                out.append(doc)
        return out

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        self.dir.cleanup()
