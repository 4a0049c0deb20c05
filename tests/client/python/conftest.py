"""Fixtures of the Python client's tests: real roar-server processes on their embedded
PostgreSQL, started on free loopback ports, and the source tree's scenario files."""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Callable, List, Optional

import pytest

# The tests name their servers and tokens themselves.
os.environ.pop("ROAR_SERVER", None)
os.environ.pop("ROAR_TOKEN", None)

SOURCE_DIR = Path(os.environ.get("ROAR_SOURCE_DIR", Path(__file__).resolve().parents[3]))
SALAD = SOURCE_DIR / "robot" / "scenarios" / "salad"


def time_scale() -> float:
    """ROAR_TEST_TIME_SCALE, as the C++ tests read it: how much longer waits may take."""
    return max(1.0, float(os.environ.get("ROAR_TEST_TIME_SCALE", "1") or 1))


def wait_for(done: Callable[[], bool], timeout: float = 10.0, every: float = 0.02) -> bool:
    """Polls ``done`` until it is true or ``timeout`` x time_scale() seconds pass."""
    end = time.monotonic() + timeout * time_scale()
    while True:
        if done():
            return True
        if time.monotonic() > end:
            return False
        time.sleep(every)


def binary(name: str) -> str:
    path = os.environ.get(name)
    if not path or not os.access(path, os.X_OK):
        pytest.fail(f"${name} must name the built program (CTest sets it), got {path!r}")
    return path


class Server:
    """One roar-server process over a data directory; start() waits until it serves."""

    def __init__(self, data_dir: Path, args: List[str]):
        self.data_dir = data_dir
        self.args = args
        self.port = 0
        self.proc: Optional[subprocess.Popen] = None
        self.log_path = data_dir.parent / f"{data_dir.name}.log"

    @property
    def address(self) -> str:
        return f"127.0.0.1:{self.port}"

    def start(self) -> "Server":
        log = open(self.log_path, "w")
        self.proc = subprocess.Popen(
            [binary("ROAR_SERVER_BINARY"), "--listen", f"127.0.0.1:{self.port}", "--data-dir",
             str(self.data_dir), *self.args],
            stdout=subprocess.DEVNULL, stderr=log, stdin=subprocess.DEVNULL)
        log.close()

        def started() -> bool:
            if self.proc.poll() is not None:
                pytest.fail(f"roar-server exited {self.proc.returncode}:\n{self.log()}")
            return "event=server_started" in self.log()

        if not wait_for(started, timeout=120, every=0.05):
            self.stop()
            pytest.fail(f"roar-server did not start:\n{self.log()}")
        m = re.search(r"event=server_started.* port=(\d+)", self.log())
        assert m, self.log()
        self.port = int(m.group(1))
        return self

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def stop(self, sig: int = signal.SIGTERM) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout=60 * time_scale())
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


class Servers:
    """Makes servers in one temporary directory and stops them all at the end."""

    def __init__(self) -> None:
        self.base = Path(tempfile.mkdtemp(prefix="roar-py-"))
        # The embedded cluster runs as `postgres` when we are root: it must reach its directory.
        os.chmod(self.base, 0o755)
        self.servers: List[Server] = []

    def new(self, *args: str, name: Optional[str] = None) -> Server:
        server = Server(self.base / (name or f"pg{len(self.servers)}"), list(args))
        self.servers.append(server)
        return server.start()

    def close(self) -> None:
        for s in self.servers:
            s.stop()
        shutil.rmtree(self.base, ignore_errors=True)


@pytest.fixture(scope="module")
def servers():
    s = Servers()
    yield s
    s.close()


@pytest.fixture(scope="module")
def server(servers) -> Server:
    """A server with the salad scenario's knowledge (the paper's Table II and what its
    domain needs); background training off."""
    import roar
    srv = servers.new("--learners", "ha", "--retrain-after-observations", "0",
                      "--retrain-after", "0")
    with roar.Client(srv.address) as client:
        client.import_csv(str(SALAD / "knowledge.csv"))
        # The read model follows the database within milliseconds (LISTEN/NOTIFY).
        assert wait_for(lambda: _knows(client, "knife"))
    return srv


def _knows(client, obj: str) -> bool:
    import roar
    try:
        return bool(client.affordances(obj).affordances)
    except roar.NotFound:
        return False


@pytest.fixture
def client(server):
    import roar
    with roar.Client(server.address) as c:
        yield c
