"""The watch routes, all through the course server's one port:

* ``GET /sessions/{id}/view`` — the viser client of the session's live view (proxied from
  the session's loopback viser server); with ``?watch=<token>`` (a watch link) it keeps the
  token in a cookie scoped to this view and redirects to the plain address;
* ``GET /sessions/{id}/view/{path}`` — anything else the client loads from beneath it;
* ``WS /sessions/{id}/view`` — the client's WebSocket (the viser client connects to its own
  address), pumped to the viser server both ways;
* ``POST /api/v1/sessions/{id}/watch-links`` — a shareable link with a signed, expiring
  watch token (the owner, the course's staff and admins).

Access (:mod:`server.watch.access`): everyone not allowed gets 404, as for a session that
does not exist. :func:`install` adds the routes and the registry (``app.state.watch``) to the
app and closes the registry when the app shuts down.
"""

from __future__ import annotations

import time
from datetime import UTC, datetime

from fastapi import APIRouter, FastAPI, Request, WebSocket, status
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool
from starlette.requests import HTTPConnection
from starlette.responses import RedirectResponse, Response

from server.api.deps import CurrentUser, Db, State
from server.api.errors import error_response
from server.api.lifespan import at_shutdown
from server.api.state import ServerState
from server.errors import NotFound
from server.watch.access import WATCH_COOKIE, WATCH_PARAM, may_connect, may_watch
from server.watch.host import LiveHost, ShowClosed
from server.watch.proxy import proxy_get, pump
from server.watch.registry import WatchRegistry
from server.watch.tokens import DEFAULT_LIFETIME_S, MAX_LIFETIME_S, token_expiry, watch_token

router = APIRouter(tags=["watch"])
api_router = APIRouter(prefix="/api/v1", tags=["watch"])


class WatchLinkIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    #: How long the link opens the view, s.
    lifetime_s: int = Field(DEFAULT_LIFETIME_S, ge=60, le=MAX_LIFETIME_S)


class WatchLinkOut(BaseModel):
    session_id: str
    #: The view's address with the watch token; anyone holding it can watch until expiry.
    url: str
    expires_at: datetime


def registry_of(conn: HTTPConnection) -> WatchRegistry:
    return conn.app.state.watch


def _not_found(session_id: str) -> NotFound:
    return NotFound(f"no live session {session_id!r} to watch: it has ended, or you may not "
                    "watch it (log in as its owner or as staff of its course, or open a watch "
                    "link the owner made)")


def _watchable(conn: HTTPConnection, state: ServerState, session_id: str) -> LiveHost:
    """The session's host if this connection may watch it; NotFound otherwise."""
    host = registry_of(conn).get(session_id)
    if host is None or not may_connect(conn, state, host.show):
        raise _not_found(session_id)
    return host


def _cookie_secure(state: ServerState, conn: HTTPConnection) -> bool:
    mode = state.settings.cookie_secure
    return mode == "always" or (mode == "auto" and conn.url.scheme == "https")


async def _proxied_get(host: LiveHost, path: str, request: Request) -> Response:
    """One GET from the show's viser server (started for it if nobody watches yet)."""
    try:
        port = await run_in_threadpool(host.attach)
    except ShowClosed:
        raise _not_found(host.show.id) from None
    try:
        return await proxy_get(port, path, request.headers.get("accept-encoding"))
    finally:
        await run_in_threadpool(host.detach)


@router.get("/sessions/{session_id}/view", include_in_schema=False)
async def view_page(session_id: str, request: Request) -> Response:
    state: ServerState = request.app.state.showlab
    host = await run_in_threadpool(_watchable, request, state, session_id)
    token = request.query_params.get(WATCH_PARAM)
    if token is None:
        return await _proxied_get(host, "", request)
    # A watch link: the WebSocket the client opens carries cookies, not this query.
    answer = RedirectResponse(request.url.path, status_code=status.HTTP_303_SEE_OTHER)
    expiry = token_expiry(state.settings.secret, session_id, token)
    if expiry is not None:
        answer.set_cookie(WATCH_COOKIE, token, max_age=max(int(expiry - time.time()), 1),
                          path=request.url.path, httponly=True, samesite="lax",
                          secure=_cookie_secure(state, request))
    return answer


@router.get("/sessions/{session_id}/view/{path:path}", include_in_schema=False)
async def view_asset(session_id: str, path: str, request: Request) -> Response:
    state: ServerState = request.app.state.showlab
    host = await run_in_threadpool(_watchable, request, state, session_id)
    return await _proxied_get(host, path, request)


@router.websocket("/sessions/{session_id}/view")
async def view_socket(websocket: WebSocket, session_id: str) -> None:
    state: ServerState = websocket.app.state.showlab
    if not _same_site(websocket):
        await _deny(websocket, 403, "forbidden", "a page of another site may not open this view")
        return
    try:
        host = await run_in_threadpool(_watchable, websocket, state, session_id)
        port = await run_in_threadpool(host.attach)
    except (NotFound, ShowClosed):
        await _deny(websocket, 404, "not_found", _not_found(session_id).message)
        return
    try:
        await pump(websocket, port)
    finally:
        await run_in_threadpool(host.detach)


def _same_site(websocket: WebSocket) -> bool:
    """A browser's handshake names the page's origin: it must be this server (as the browser
    addressed it: ``Host``, or ``X-Forwarded-Host`` behind a reverse proxy). Clients that are
    no browser send no Origin."""
    origin = websocket.headers.get("origin")
    if origin is None:
        return True
    served_as = {websocket.headers.get("host"), websocket.headers.get("x-forwarded-host")}
    return origin.partition("://")[2] in served_as - {None}


async def _deny(websocket: WebSocket, status_code: int, code: str, message: str) -> None:
    """Refuse the handshake with an HTTP answer where the server can send one, else close
    (policy violation) before accepting."""
    if "websocket.http.response" in websocket.scope.get("extensions", {}):
        await websocket.send_denial_response(error_response(status_code, code, message))
    else:
        await websocket.close(code=1008, reason=message[:120])


@api_router.post("/sessions/{session_id}/watch-links", response_model=WatchLinkOut,
                 status_code=status.HTTP_201_CREATED, responses={401: {}, 404: {}})
def post_watch_link(session_id: str, request: Request, user: CurrentUser, db: Db,
                    state: State, body: WatchLinkIn | None = None) -> WatchLinkOut:
    """A link that opens the session's live view for anyone who has it, until it expires
    (``lifetime_s``, default 4 h, at most 7 days). The owner, the course's staff and admins
    may make one; for everyone else the session does not exist (404)."""
    host = registry_of(request).get(session_id)
    if host is None or not may_watch(db, user, host.show):
        raise _not_found(session_id)
    expires_at = int(time.time()) + (body or WatchLinkIn()).lifetime_s
    token = watch_token(state.settings.secret, session_id, expires_at)
    url = request.url_for("view_page", session_id=session_id).include_query_params(
        **{WATCH_PARAM: token})
    return WatchLinkOut(session_id=session_id, url=str(url),
                        expires_at=datetime.fromtimestamp(expires_at, UTC))


def install(app: FastAPI, registry: WatchRegistry | None = None) -> WatchRegistry:
    """Add the watch routes and a registry (``app.state.watch``) to ``app``; the registry
    in ``app.state.watch`` at shutdown is closed then (every view stopped)."""
    app.state.watch = registry or WatchRegistry()
    app.include_router(router)
    app.include_router(api_router)
    at_shutdown(app, lambda: app.state.watch.close())
    return app.state.watch
