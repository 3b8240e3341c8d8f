"""Request dependencies: the shared state, a database transaction per request, the current
user (session cookie with CSRF check, or ``Authorization: Bearer``), and pagination."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Path, Query, Request
from sqlalchemy.orm import Session as DbSession

from server.accounts.csrf import csrf_valid
from server.accounts.sessions import session_user
from server.accounts.tokens import bearer_user
from server.api.state import ServerState
from server.db.models import User
from server.errors import CsrfFailed, NotAuthenticated

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
#: The largest id (and offset) the databases store: ids are 32-bit integers on PostgreSQL.
MAX_ID = 2**31 - 1
#: An object id in a path: 1 .. MAX_ID (anything else cannot exist: 422, not a database error).
ObjectId = Annotated[int, Path(ge=1, le=MAX_ID)]


def get_state(request: Request) -> ServerState:
    return request.app.state.showlab


State = Annotated[ServerState, Depends(get_state)]


def get_db(state: State) -> Iterator[DbSession]:
    """One transaction per request: committed when the route returns, before the response is
    sent (so an acknowledged write survives a killed server), rolled back entirely when it
    raises (so a failed request leaves no half record)."""
    with state.sessions() as db, db.begin():
        yield db


Db = Annotated[DbSession, Depends(get_db, scope="function")]


def client_address(request: Request) -> str:
    return request.client.host if request.client else "unknown"


def current_user(request: Request, state: State, db: Db) -> User:
    """The authenticated user. A bearer token wins over a cookie; a cookie-authenticated
    unsafe request must carry the session's CSRF token in the CSRF header."""
    settings = state.settings
    auth = request.headers.get("authorization")
    if auth is not None:
        return bearer_user(db, auth)
    secret = request.cookies.get(settings.session_cookie)
    if not secret:
        raise NotAuthenticated("log in first (POST /api/v1/auth/login) or send "
                               "'Authorization: Bearer <token>'")
    user = session_user(db, secret)
    if user is None:
        raise NotAuthenticated("the session has ended; log in again")
    if request.method not in SAFE_METHODS and not csrf_valid(
            settings.secret, secret, request.headers.get(settings.csrf_header)):
        raise CsrfFailed(f"send the {settings.csrf_header} header with the csrf_token the "
                         "login gave (also in the showlab_csrf cookie)")
    return user


CurrentUser = Annotated[User, Depends(current_user)]


@dataclass(frozen=True)
class PageParams:
    offset: int
    limit: int


def page_params(state: State, offset: Annotated[int, Query(ge=0, le=MAX_ID)] = 0,
                limit: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None) -> PageParams:
    """``?offset=&limit=``: limit defaults to the settings' page size and is capped at their
    maximum (the answer's ``limit`` says what was used)."""
    s = state.settings
    return PageParams(offset, min(limit or s.page_size_default, s.page_size_max))


Page = Annotated[PageParams, Depends(page_params)]
