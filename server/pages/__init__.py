"""The course server's web pages (docs/pages.md): Jinja2 templates from ``web/templates``,
static files from ``web/static``, routes per page group in ``server/pages/routes``.

:func:`mount_pages` adds them to the API's app: the routers at ``/``, the static files at
``/static``, and the HTML error pages for every path outside the API.
"""

from __future__ import annotations

from fastapi import APIRouter, FastAPI
from fastapi.staticfiles import StaticFiles

from server.pages.errors import install_page_errors
from server.pages.routes import (
    assignment_editor,
    assignments,
    auth,
    course,
    dashboard,
    gradebook,
    report,
    runs,
    shows,
    spec_editor,
    staff_run,
    studio,
)
from server.pages.templating import STATIC_DIR, STATIC_URL

ROUTERS = (auth, dashboard, assignments, runs, studio, shows, course, gradebook,
           assignment_editor, spec_editor, report, staff_run)


def mount_pages(app: FastAPI) -> None:
    """Mount the pages on ``app`` (after its API routes and error handlers)."""
    install_page_errors(app)
    pages = APIRouter(include_in_schema=False)
    for module in ROUTERS:
        pages.include_router(module.router)
    app.include_router(pages)
    app.mount(STATIC_URL, StaticFiles(directory=STATIC_DIR), name="static")
