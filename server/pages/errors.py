"""Errors on pages: the same layout as every page, never a JSON body or a traceback.

:func:`install_page_errors` wraps each of the API's exception handlers
(``server.api.errors``): a request under :data:`API_PREFIXES` still gets the JSON error, any
other path gets ``error.html`` with the status and a message a person can act on. A guest
sent to a page that needs a login (:class:`~server.pages.session.LoginRequired`, or an
expired session) is redirected to ``/login?next=...``. Anything unexpected is a 500 page that
says nothing of the server's insides (the traceback goes to the log, as for the API).
"""

from __future__ import annotations

import inspect
import logging
from collections.abc import Callable
from http import HTTPStatus
from urllib.parse import quote

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError, WebSocketRequestValidationError
from fastapi.responses import RedirectResponse, Response
from sqlalchemy.exc import IntegrityError
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from server.errors import NotAuthenticated, ShowlabError
from server.pages.session import LoginRequired, context_of
from server.pages.templating import render

log = logging.getLogger("showlab.pages")
#: Paths answered in JSON (the API and its documentation).
API_PREFIXES = ("/api/", "/docs", "/redoc")
TITLES = {400: "Bad request", 403: "Not allowed", 404: "Page not found",
          405: "Not possible here", 409: "Changed meanwhile", 413: "Too large",
          422: "Not a valid address", 429: "Too many attempts", 500: "Something went wrong"}
HINTS = {404: "There is nothing here, or it is not yours to see. Check the address, or start "
              "from your dashboard.",
         500: "The server failed on this request; the error is in its log. Try again, and "
              "tell your instructor if it keeps happening."}


def is_page(request: Request) -> bool:
    return not request.url.path.startswith(API_PREFIXES)


def login_redirect(next_path: str) -> RedirectResponse:
    return RedirectResponse(f"/login?next={quote(next_path, safe='/')}", status_code=303)


def status_and_message(exc: Exception) -> tuple[int, str]:
    """What a person reads for ``exc``: its status and one sentence."""
    if isinstance(exc, ShowlabError):
        return exc.status, exc.message
    if isinstance(exc, RequestValidationError):
        return 422, ("a part of this address is not a value the server can read (an id is a "
                     "whole number from 1 up)")
    if isinstance(exc, StarletteHTTPException):
        if exc.status_code == 404:
            return 404, "There is no page at this address."
        return exc.status_code, exc.detail if isinstance(exc.detail, str) else \
            HTTPStatus(exc.status_code).phrase
    if isinstance(exc, IntegrityError):
        return 409, "the change conflicts with what was stored meanwhile; reload and retry"
    return 500, HINTS[500]


def _viewer(request: Request) -> None:
    """Put who is looking on the request (for the header), read in a session of its own:
    the request's one may have been rolled back (its objects expired), or never begun."""
    request.state.page = None
    state = request.app.state.showlab
    try:
        with state.sessions() as db:
            request.state.page = context_of(state, db, request)
    except Exception:  # noqa: BLE001 - an error page must render even without a database
        log.warning("error page without the viewer (no database)", exc_info=True)


def error_page(request: Request, exc: Exception) -> Response:
    if isinstance(exc, LoginRequired):
        return login_redirect(exc.next_path)
    if isinstance(exc, NotAuthenticated):
        return login_redirect(request.url.path)
    status, message = status_and_message(exc)
    if status >= 500:
        log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    _viewer(request)
    return render(request, "error.html", status=status, code=status,
                  title=TITLES.get(status, HTTPStatus(status).phrase), message=message,
                  hint=HINTS.get(status))


async def _call(handler: Callable, request: Request, exc: Exception) -> Response:
    if inspect.iscoroutinefunction(handler):
        return await handler(request, exc)
    return await run_in_threadpool(handler, request, exc)


def _dispatch(json_handler: Callable) -> Callable:
    async def handler(request: Request, exc: Exception) -> Response:
        return await _call(error_page if is_page(request) else json_handler, request, exc)
    return handler


def install_page_errors(app: FastAPI) -> None:
    """Call after ``server.api.errors.install_error_handlers``: each of its HTTP handlers
    keeps answering the API; pages get :func:`error_page`."""
    for exc_type, json_handler in list(app.exception_handlers.items()):
        if exc_type is not WebSocketRequestValidationError:
            app.add_exception_handler(exc_type, _dispatch(json_handler))
    app.add_exception_handler(LoginRequired, _dispatch(error_page))
