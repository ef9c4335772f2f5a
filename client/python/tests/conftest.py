"""Fixtures: a real semmapd on a free port of 127.0.0.1, stopped by its PID.

SEMMAPD names the semmapd binary (ctest sets it). Every wait is bounded in time.
"""
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import semmap  # noqa: E402


class Server:
    """One semmapd process over a data folder; start() again reuses the folder and port."""

    def __init__(self, binary, data_dir, token=None):
        self.binary, self.data_dir, self.token = binary, data_dir, token
        self.port, self.proc, self.url = 0, None, None
        self.log_path = os.path.join(data_dir, "semmapd.log")

    def start(self, timeout_s=60.0):
        args = [self.binary, "--host", "127.0.0.1", "--port", str(self.port), "--data-dir",
                os.path.join(self.data_dir, "db"), "--web-root", "none",
                "--log-requests", "false"]
        if self.token:
            args += ["--token", self.token]
        env = dict(os.environ)
        env.setdefault("ASAN_OPTIONS", "detect_leaks=0")
        log = open(self.log_path, "a")
        start = log.tell()
        self.proc = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=env)
        log.close()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with open(self.log_path) as f:
                f.seek(start)
                m = re.search(r'"url":"(http://127\.0\.0\.1:(\d+))/"', f.read())
            if m:
                self.url, self.port = m.group(1), int(m.group(2))
                return self
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        self.stop()
        with open(self.log_path) as f:
            raise RuntimeError("semmapd did not start:\n" + f.read()[-2000:])

    def stop(self, timeout_s=60.0):
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                os.kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait(10)
        code, self.proc = self.proc.returncode, None
        return code


def semmapd_binary():
    binary = os.environ.get("SEMMAPD")
    if not binary or not os.access(binary, os.X_OK):
        pytest.skip("SEMMAPD does not name a semmapd binary (ctest sets it)")
    return binary


@pytest.fixture(scope="session")
def server():
    data = tempfile.mkdtemp(prefix="semmap-py-")
    s = Server(semmapd_binary(), data).start()
    yield s
    s.stop()
    shutil.rmtree(data, ignore_errors=True)


@pytest.fixture
def own_server():
    """A server of the test's own, to stop and start again."""
    data = tempfile.mkdtemp(prefix="semmap-py-own-")
    s = Server(semmapd_binary(), data)
    yield s
    s.stop()
    shutil.rmtree(data, ignore_errors=True)


@pytest.fixture
def client(server):
    with semmap.Client(server.url, timeout_s=120) as c:
        yield c


_names = iter(range(1, 1 << 30))


@pytest.fixture
def name(request):
    """A session name no other test uses."""
    return "%s-%d" % (request.node.name[:80], next(_names))
