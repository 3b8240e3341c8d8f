"""A course server app in this process for the page tests: the seeded population of
tests/server/seed.py on a SQLite file, with one submission: ``stu_a``'s crossing_swap
starter, its runs graded for real (sandboxed, kinematic: a few seconds), driven with
Starlette's httpx test client."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from fastapi import FastAPI
from fastapi.testclient import TestClient

from server.api.app import create_app
from server.grading.queue import claim, execute
from server.settings import Settings
from tests.server.seed import PASSWORD, World, seed_world

#: Small limits, so the tests reach them quickly.
MAX_SCRIPT_BYTES = 8192
MAX_FAILURES = 3


@dataclass
class Site:
    app: FastAPI
    settings: Settings
    world: World

    def client(self) -> TestClient:
        return TestClient(self.app, base_url="http://testserver", follow_redirects=False,
                          raise_server_exceptions=False)

    def logged_in(self, username: str, password: str = PASSWORD) -> TestClient:
        """A client with a session of ``username``, logged in through the login page."""
        c = self.client()
        answer = log_in(c, username, password)
        assert answer.status_code == 303, answer.text
        return c


def login_token(c: TestClient) -> str:
    page = c.get("/login")
    return re.search(r'name="login_token" value="([^"]+)"', page.text).group(1)


def log_in(c: TestClient, username: str, password: str = PASSWORD, next_path: str = ""):
    return c.post("/login", data={"username": username, "password": password,
                                  "login_token": login_token(c), "next": next_path})


def form_token(page_html: str) -> str:
    """The session's CSRF token from a page's forms."""
    return re.search(r'name="csrf_token" value="([^"]+)"', page_html).group(1)


def make_site(root: Path) -> Site:
    url = f"sqlite:///{root / 'data' / 'showlab.db'}"
    (root / "data").mkdir(parents=True, exist_ok=True)
    world = seed_world(url, submitters=("stu_a",))  # the only runs the page tests read
    settings = Settings(data_dir=root / "data", database_url=url, demo=False, workers=0,
                        argon2_time_cost=1, argon2_memory_kib=64, argon2_parallelism=1,
                        max_script_bytes=MAX_SCRIPT_BYTES,
                        login_max_failures_per_account=MAX_FAILURES)
    app = create_app(settings)
    state = app.state.showlab
    while (run_id := claim(state.sessions, "tests")) is not None:
        execute(state.sessions, state.catalogue, settings.data_dir, run_id)
    return Site(app, settings, world)
