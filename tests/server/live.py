"""A real course server for integration tests: ``python -m server.cli serve`` in a subprocess
on a free loopback port, with its own data folder and database, driven with httpx."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import httpx

if TYPE_CHECKING:
    from tests.server.seed import World

ROOT = Path(__file__).resolve().parents[2]
#: Cheap Argon2 for tests (the hashing cost is not what these tests measure).
FAST_HASHING = {"SHOWLAB_ARGON2_TIME_COST": "1", "SHOWLAB_ARGON2_MEMORY_KIB": "64",
                "SHOWLAB_ARGON2_PARALLELISM": "1"}
#: No grading unless a test asks for workers (``SHOWLAB_WORKERS``): runs stay queued.
NO_WORKERS = {"SHOWLAB_WORKERS": "0", "SHOWLAB_WORKER_POLL_S": "0.1"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveServer:
    """``start()`` waits until /api/v1/healthz answers; ``kill()`` is SIGKILL (a crash),
    ``stop()`` SIGTERM. ``output`` is what the server printed (stdout and stderr)."""

    def __init__(self, data_dir: Path, database_url: str = "", **env: str) -> None:
        self.data_dir = data_dir
        self.env = {**os.environ, **FAST_HASHING, **NO_WORKERS, "SHOWLAB_DATA_DIR": str(data_dir),
                    "SHOWLAB_DATABASE_URL": database_url, **env}
        self.proc: subprocess.Popen[str] | None = None
        self.port = 0
        self.log = data_dir.parent / f"{data_dir.name}-server.log"

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def database_url(self) -> str:
        return self.env["SHOWLAB_DATABASE_URL"]

    def start(self, timeout_s: float = 60.0) -> LiveServer:
        self.port = free_port()
        with open(self.log, "a") as log:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "server.cli", "serve", "--host", "127.0.0.1",
                 "--port", str(self.port)], cwd=ROOT, env=self.env, stdout=log,
                stderr=subprocess.STDOUT, text=True)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the server exited ({self.proc.returncode}):\n{self.output}")
            try:
                if httpx.get(f"{self.url}/api/v1/healthz", timeout=1.0).status_code == 200:
                    return self
            except httpx.TransportError:
                pass
            time.sleep(0.1)
        self.kill()
        raise RuntimeError(f"the server did not come up in {timeout_s} s:\n{self.output}")

    @property
    def output(self) -> str:
        return self.log.read_text() if self.log.exists() else ""

    def client(self, **kwargs) -> httpx.Client:
        return httpx.Client(base_url=f"{self.url}/api/v1", timeout=30.0, **kwargs)

    def token_client(self, username: str, password: str) -> httpx.Client:
        """A client authenticated by a fresh API token of ``username`` (logged in, token
        made with the session's CSRF token)."""
        with self.client() as c:
            login = c.post("/auth/login", json={"username": username, "password": password})
            assert login.status_code == 200, login.text
            made = c.post("/tokens", json={"name": "tests"},
                          headers={"X-CSRF-Token": login.json()["csrf_token"]})
            assert made.status_code == 201, made.text
        return self.client(headers={"Authorization": f"Bearer {made.json()['secret']}"})

    def _end(self, sig: int) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(sig)
            self.proc.wait(timeout=30)
        self.proc = None

    def kill(self) -> None:
        self._end(signal.SIGKILL)

    def stop(self) -> None:
        self._end(signal.SIGTERM)


def wait_for(c: httpx.Client, path: str, ready: Callable[[dict], bool],
             timeout_s: float = 120.0) -> dict:
    """Poll ``GET path`` until ``ready(answer JSON)``; AssertionError with the last answer
    after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        got = c.get(path).json()
        if ready(got):
            return got
        if time.monotonic() > deadline:
            raise AssertionError(f"{path} not ready in {timeout_s} s: {got}")
        time.sleep(0.2)


@contextmanager
def seeded_server(kind: str, root: Path, submitters: tuple[str, ...] | None = None,
                  **env: str) -> Iterator[tuple[LiveServer, World]]:
    """A started server with the seeded population (tests/server/seed.py; starter submissions
    by ``submitters``, by default seed.SUBMITTERS) on a fresh database of ``kind``
    (``sqlite`` or ``postgresql``), stopped afterwards."""
    from tests.server.conftest import fresh_postgres_database
    from tests.server.seed import SUBMITTERS, seed_world

    with ExitStack() as stack:
        if kind == "sqlite":
            url = f"sqlite:///{root / 'data' / 'showlab.db'}"
        else:
            url = stack.enter_context(fresh_postgres_database())
        world = seed_world(url, submitters=SUBMITTERS if submitters is None else submitters)
        server = LiveServer(root / "data", url, **env).start()
        stack.callback(server.stop)
        yield server, world
