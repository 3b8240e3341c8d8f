"""A course server in this process for the live-session tests: the FastAPI app on uvicorn in a
background thread, bound to a free loopback port, on a seeded SQLite database
(tests/server/seed.py). In-process so a test can look at the server's threads, its session
registry and its files; the scripts fly from client processes of their own."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx
import uvicorn

from server.api.app import create_app
from server.api.state import open_state
from server.sessions.registry import SessionRegistry, registry_of
from server.sessions.socket_handoff import HandoffWebSocketProtocol
from tests.server.conftest import fast_settings
from tests.server.live import free_port
from tests.server.seed import PASSWORD, World, seed_world


@dataclass
class InProcessServer:
    url: str
    app: object
    world: World
    data_dir: Path
    database_url: str

    @property
    def registry(self) -> SessionRegistry:
        return registry_of(self.app)

    def client(self, **kwargs) -> httpx.Client:
        return httpx.Client(base_url=f"{self.url}/api/v1", timeout=30.0, **kwargs)

    @contextmanager
    def login(self, username: str) -> Iterator[httpx.Client]:
        """A client logged in as ``username`` (cookie), its CSRF header set."""
        with self.client() as c:
            got = c.post("/auth/login", json={"username": username, "password": PASSWORD})
            assert got.status_code == 200, got.text
            c.headers["X-CSRF-Token"] = got.json()["csrf_token"]
            yield c

    def token(self, username: str, **body) -> tuple[str, int]:
        """A new API token of ``username``: its secret and id."""
        with self.login(username) as c:
            made = c.post("/tokens", json={"name": "live tests", **body})
        assert made.status_code == 201, made.text
        return made.json()["secret"], made.json()["token"]["id"]

    def bearer(self, username: str) -> httpx.Client:
        return self.client(headers={"Authorization": f"Bearer {self.token(username)[0]}"})


@contextmanager
def in_process_server(root: Path, handoff: bool = True, **settings: object
                      ) -> Iterator[InProcessServer]:
    """Seed a database under ``root``, serve it until the block ends (on uvicorn's plain
    WebSocket protocol if not ``handoff``: live sessions are then refused)."""
    url = f"sqlite:///{root / 'data' / 'showlab.db'}"
    world = seed_world(url)
    config = fast_settings(root / "data", url, **settings)
    state, _ = open_state(config)
    app = create_app(config, state)
    port = free_port()
    switch_interval = sys.getswitchinterval()  # the session registry sets the process's
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning",
                                           ws=HandoffWebSocketProtocol if handoff else "auto"))
    thread = threading.Thread(target=server.run, name="test-uvicorn", daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert thread.is_alive() and time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.02)
    try:
        yield InProcessServer(f"http://127.0.0.1:{port}", app, world, config.data_dir, url)
    finally:
        server.should_exit = True
        thread.join(timeout=30)
        state.engine.dispose()
        sys.setswitchinterval(switch_interval)
