"""A course server in this process for the watch tests and bench: the real app
(``create_app``) served by uvicorn on a free loopback port in a thread, so that a test can
register shows flown in this process in the same ``app.state.watch`` the routes read.

The population: ``owner`` (a student of course ``demo``, who flies), ``ta`` and ``instructor``
(its staff), ``classmate`` (another student of it), ``outsider`` (in no course), ``admin``.
Each has a browser session (``cookie(name)``) and an API token (``bearer(name)``), made
directly in the database (the login itself is tested in tests/server).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import uvicorn
from argon2 import PasswordHasher

from server.accounts.courses import create_course, enrol
from server.accounts.csrf import csrf_token
from server.accounts.sessions import create_session
from server.accounts.tokens import create_token
from server.accounts.users import create_user
from server.api.app import create_app
from server.api.state import open_state
from server.db.engine import transaction
from server.db.models import CourseRole, UserRole
from server.sessions.socket_handoff import HandoffWebSocketProtocol
from server.watch.registry import WatchRegistry
from tests.server.conftest import fast_settings
from tests.viewer.browser_helpers import wait_for

#: username -> (server role, role in course "demo" or None)
PEOPLE = {"owner": (UserRole.STUDENT, CourseRole.STUDENT),
          "ta": (UserRole.STUDENT, CourseRole.TA),
          "instructor": (UserRole.INSTRUCTOR, CourseRole.INSTRUCTOR),
          "classmate": (UserRole.STUDENT, CourseRole.STUDENT),
          "outsider": (UserRole.STUDENT, None),
          "admin": (UserRole.ADMIN, None)}


@dataclass
class CourseServer:
    url: str
    app: object
    registry: WatchRegistry
    course_id: int
    user_ids: dict[str, int] = field(default_factory=dict)
    sessions: dict[str, str] = field(default_factory=dict)
    tokens: dict[str, str] = field(default_factory=dict)
    csrf: dict[str, str] = field(default_factory=dict)

    @property
    def ws_url(self) -> str:
        return "ws" + self.url.removeprefix("http")

    def cookie(self, name: str) -> dict[str, str]:
        """The Cookie header of ``name``'s browser session."""
        return {"Cookie": f"showlab_session={self.sessions[name]}"}

    def bearer(self, name: str) -> dict[str, str]:
        return {"Authorization": f"Bearer {self.tokens[name]}"}

    def client(self, name: str | None = None) -> httpx.Client:
        """An HTTP client with ``name``'s session cookie (anonymous without a name)."""
        cookies = {} if name is None else {"showlab_session": self.sessions[name]}
        return httpx.Client(base_url=self.url, cookies=cookies, timeout=30.0)


def _seed(state, server: CourseServer) -> None:  # noqa: ANN001 - a ServerState
    hasher = PasswordHasher(time_cost=1, memory_cost=64, parallelism=1)
    with transaction(state.sessions) as db:
        course = create_course(db, "demo", "Demo")
        server.course_id = course.id
        for name, (role, course_role) in PEOPLE.items():
            user = create_user(db, hasher, name, role=role)
            if course_role is not None:
                enrol(db, course, user, course_role)
            server.user_ids[name] = user.id
            secret, _ = create_session(db, user, 3600)
            server.sessions[name] = secret
            server.csrf[name] = csrf_token(state.settings.secret, secret)
            server.tokens[name] = create_token(db, user, "tests", 1)[1]


@contextmanager
def course_server(data_dir: Path, registry: WatchRegistry | None = None
                  ) -> Iterator[CourseServer]:
    """The app on uvicorn in a thread; on exit uvicorn shuts down (the lifespan closes the
    registry: every view stopped) and the thread is joined."""
    settings = fast_settings(data_dir, demo=False, workers=0)
    state, _ = open_state(settings)
    app = create_app(settings, state)
    if registry is not None:
        app.state.watch = registry
    config = uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning",
                            lifespan="on", ws=HandoffWebSocketProtocol)  # as `showlab serve`
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, name="test-course-server", daemon=True)
    thread.start()
    try:
        wait_for(lambda: server.started, timeout_s=30.0, what="uvicorn to start")
        port = server.servers[0].sockets[0].getsockname()[1]
        course = CourseServer(f"http://127.0.0.1:{port}", app, app.state.watch, 0)
        _seed(state, course)
        yield course
    finally:
        server.should_exit = True
        thread.join(timeout=30.0)
        state.engine.dispose()
