"""The FastAPI app factory: ``create_app(settings)`` mounts every router under ``/api/v1``,
the error mapping, the body size limit, and OpenAPI at ``/docs``."""

from __future__ import annotations

import logging

from fastapi import APIRouter, FastAPI

from server.accounts.demo import format_logins
from server.api.errors import install_error_handlers
from server.api.limits import BodySizeLimit
from server.api.routes import (
    adjustments,
    assignment_spec,
    assignments,
    auth,
    client,
    courses,
    extensions,
    formations,
    gradebook,
    health,
    me,
    regrade,
    runs,
    sessions,
    shows,
    similarity,
    submissions,
    tokens,
)
from server.api.state import ServerState, open_state
from server.pages import mount_pages
from server.sessions.registry import registry_of
from server.settings import Settings
from server.watch import routes as watch
from server.watch.sessions import SessionViews

API_PREFIX = "/api/v1"
log = logging.getLogger("showlab.server")


def create_app(settings: Settings | None = None, state: ServerState | None = None) -> FastAPI:
    """The API app. Without ``state`` it opens one now (data folder, migrations, demo data —
    whose logins then go to the log, once)."""
    settings = settings or Settings()
    if state is None:
        state, logins = open_state(settings)
        if logins:
            log.warning("%s", format_logins(logins, f"http://{settings.host}:{settings.port}"))
    app = FastAPI(title="Showlab course server", version="1",
                  description="Accounts, courses, formations, assignments and graded runs.",
                  openapi_url=f"{API_PREFIX}/openapi.json")
    app.state.showlab = state
    install_error_handlers(app)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_request_bytes)
    api = APIRouter(prefix=API_PREFIX)
    for module in (health, auth, me, tokens, courses, formations, assignments, submissions,
                   runs, gradebook, similarity):
        api.include_router(module.router)
    api.include_router(adjustments.router)
    api.include_router(assignment_spec.router)
    api.include_router(extensions.router)
    api.include_router(regrade.router)
    api.include_router(sessions.router)
    api.include_router(shows.router)
    app.include_router(api)
    # /sessions/{id}/view and its watch links (docs/live-view.md), for every live session
    watch.install(app)
    registry_of(app).listeners.append(SessionViews(app.state))
    app.include_router(client.router)  # /client/<wheel>: the student library, no login
    mount_pages(app)  # the web pages at / (server/pages, docs/pages.md)
    return app
