"""The staff pages' tests run against the real server: ``showlab serve`` on loopback
(tests/server/live.py) over the seeded population of tests/server/seed.py, with ``stu_a``'s
crossing_swap runs already graded for real (tests/pages/site.py), and no grading workers
(a regrade's runs stay queued, so its progress is what the test reads)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import httpx
import pytest

from tests.pages.site import form_token, log_in, make_site
from tests.server.live import LiveServer
from tests.server.seed import World


@dataclass
class Staffed:
    server: LiveServer
    world: World

    @contextmanager
    def client(self, username: str | None = None) -> Iterator[httpx.Client]:
        """A browser-like client of the pages, logged in as ``username`` (a guest: None)."""
        with httpx.Client(base_url=self.server.url, follow_redirects=False,
                          timeout=60.0) as c:
            if username is not None:
                answer = log_in(c, username)
                assert answer.status_code == 303, answer.text
            yield c

    @property
    def course(self) -> int:
        return self.world.courses["course-a"]

    @property
    def assignment(self) -> int:
        return self.world.assignments["course-a", "crossing_swap"]

    @property
    def run(self) -> int:
        return self.world.runs["stu_a"][0]


def post_form(c: httpx.Client, page: str, action: str, data: dict, files=None):  # noqa: ANN001
    """Open ``page`` for its CSRF token and post ``data`` to ``action`` as its form does."""
    token = form_token(c.get(page).text)
    return c.post(action, data={"csrf_token": token, **data}, files=files)


@pytest.fixture(scope="module")
def staffed(tmp_path_factory) -> Iterator[Staffed]:
    root = tmp_path_factory.mktemp("staff")
    site = make_site(root)
    site.app.state.showlab.engine.dispose()
    server = LiveServer(root / "data", site.settings.database_url).start()
    try:
        yield Staffed(server, site.world)
    finally:
        server.stop()
