"""A real agad on an ephemeral port for the daemon tests in this folder."""
import os, re, subprocess, time


class Agad:
    def __init__(self, binary, workdir, *flags):
        self.log = open(os.path.join(workdir, "agad.log"), "w+")
        self.proc = subprocess.Popen([binary, "--listen", "127.0.0.1:0", "--db", os.path.join(workdir, "a.db"), *flags],
                                     stderr=self.log, stdout=self.log)
        port = None
        for _ in range(200):
            self.log.seek(0)
            m = re.search(r'"port":(\d+)', self.log.read())
            if m:
                port = int(m.group(1))
                break
            time.sleep(0.05)
        assert port, "agad did not report its port"
        self.url = f"http://127.0.0.1:{port}"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.proc.terminate()
        self.proc.wait(timeout=30)
