"""Rendering pages: the Jinja2 environment over ``web/templates`` and :func:`render`.

Autoescaping is on for every template (text from users, scripts and README files is escaped
unless a helper built it as ``Markup``, like :func:`server.pages.markdown.render_markdown`).
Every page gets ``user`` (or None), ``csrf`` (the session's form token, or None), ``flashes``
(messages left by the previous request's redirect, shown once), ``nav`` (the current section,
given by the route), the ``static()`` URL helper and ``install_command`` (pip on this
server's wheel of the student library, :func:`install_command`). Filters: ``when`` (a UTC
datetime to minutes, or "—"), ``num`` (fixed decimals), ``prob`` (a probability in scientific
notation), ``points``.
"""

from __future__ import annotations

import math
from datetime import datetime
from pathlib import Path
from typing import Any

from fastapi import Request
from fastapi.responses import HTMLResponse
from jinja2 import Environment, FileSystemLoader, select_autoescape

from server.pages.flash import pop_flashes
from server.sessions.wheel import install_command as wheel_install_command

WEB_DIR = Path(__file__).resolve().parents[2] / "web"
TEMPLATES_DIR = WEB_DIR / "templates"
STATIC_DIR = WEB_DIR / "static"
STATIC_URL = "/static"
NONE = "—"
#: Sent with every page: scripts, styles, frames and form targets from this site only (the
#: pages have no inline script), so injected markup could not load or send anything.
SECURITY_HEADERS = {
    "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; object-src 'none'; "
                               "base-uri 'self'; form-action 'self'; frame-ancestors 'self'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "same-origin",
}


def install_command(request: Request) -> str:
    """The one command that installs the student library, as the pages show it: pip on this
    server's wheel (``GET /client/<wheel>``, :mod:`server.sessions.wheel`), at the address the
    page was asked for."""
    return wheel_install_command(str(request.base_url))


def when(value: datetime | None) -> str:
    """A UTC datetime as ``2026-12-17 06:30 UTC`` (the server stores UTC)."""
    return NONE if value is None else f"{value:%Y-%m-%d %H:%M} UTC"


def num(value: float | None, digits: int = 2) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return NONE
    return f"{value:.{digits}f}"


def prob(value: float | None) -> str:
    """A probability: ``0`` exactly, else two significant digits in scientific notation."""
    if value is None:
        return NONE
    return "0" if value == 0 else f"{value:.1e}"


def points(value: float | None) -> str:
    """Points with at most one decimal (``35``, ``12.5``)."""
    return NONE if value is None else f"{value:.1f}".removesuffix(".0")


def static(path: str) -> str:
    return f"{STATIC_URL}/{path}"


def make_environment() -> Environment:
    env = Environment(loader=FileSystemLoader(TEMPLATES_DIR),
                      autoescape=select_autoescape(default=True, default_for_string=True),
                      trim_blocks=True, lstrip_blocks=True)
    env.filters.update(when=when, num=num, prob=prob, points=points)
    env.globals.update(static=static)
    return env


ENV = make_environment()


def render(request: Request, template: str, status: int = 200, **context: Any) -> HTMLResponse:
    """The page ``template`` with ``context`` plus what every page gets (module docstring),
    with :data:`SECURITY_HEADERS`. Flash messages shown here are cleared on the response."""
    flashes, clear = pop_flashes(request)
    page = getattr(request.state, "page", None)
    body = ENV.get_template(template).render(
        request=request, user=page.user if page else None, csrf=page.csrf if page else None,
        flashes=flashes, install_command=install_command(request), **context)
    response = HTMLResponse(body, status_code=status, headers=SECURITY_HEADERS)
    if clear:
        clear(response)
    return response
