"""The real a3pd on a temporary database and a free loopback port, for the tests.

The binary is $A3P_DAEMON, or the build's (build/bin/a3pd from the repository's root)."""
import os
import signal
import subprocess
import sys
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "clients", "python", "examples"))


class Daemon:
    def __init__(self, db, extra=()):
        self.binary = os.environ.get("A3P_DAEMON", os.path.join(ROOT, "build", "bin", "a3pd"))
        self.db = db
        self.extra = list(extra)
        self.port = 0
        self.token = None  # the admin token, with --new-admin-token
        self.proc = None
        self.start()

    def start(self):
        listen = f"127.0.0.1:{self.port}"
        self.proc = subprocess.Popen([self.binary, "--db", self.db, "--listen", listen, "--no-request-log",
                                      *self.extra], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        line = self.proc.stdout.readline()  # "listening on 127.0.0.1:PORT"
        assert line.startswith("listening on "), f"a3pd did not start: {line!r}"
        self.port = int(line.split()[2].rsplit(":", 1)[1])
        if "--new-admin-token" in self.extra and self.token is None:
            self.token = self.proc.stdout.readline().rsplit(": ", 1)[1].strip()

    @property
    def url(self):
        scheme = "https" if "--tls-cert" in self.extra else "http"
        return f"{scheme}://127.0.0.1:{self.port}"

    def kill9(self):
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self):
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(10)


@pytest.fixture
def daemon(tmp_path):
    d = Daemon(str(tmp_path / "a3p.db"))
    yield d
    d.stop()


@pytest.fixture
def make_daemon(tmp_path):
    made = []

    def make(*extra):
        d = Daemon(str(tmp_path / f"a3p-{len(made)}.db"), extra)
        made.append(d)
        return d

    yield make
    for d in made:
        d.stop()
