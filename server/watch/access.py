"""Who may watch a live show.

The owner, the staff of the show's course (instructors and TAs) and admins, authenticated by
their session cookie or an API token (``Authorization: Bearer``); and anyone presenting a valid
watch token for that session (:mod:`server.watch.tokens`), in the ``watch`` query parameter or
in the watch cookie a watch link sets. To everyone else the show does not exist (404), exactly
like a session id that was never used.

Only for reads (the page, its assets, the WebSocket handshake): nothing here checks CSRF.
"""

from __future__ import annotations

from sqlalchemy.orm import Session as DbSession
from starlette.requests import HTTPConnection

from server.accounts.courses import course_role, is_staff
from server.accounts.sessions import session_user
from server.accounts.tokens import token_user
from server.api.state import ServerState
from server.db.models import User
from server.watch.show import WatchedShow
from server.watch.tokens import token_expiry

#: The cookie a watch link sets (Path=/sessions/{id}/view, so one per session).
WATCH_COOKIE = "showlab_watch"
#: The query parameter of a watch link.
WATCH_PARAM = "watch"


def may_watch(db: DbSession, user: User, show: WatchedShow) -> bool:
    """The owner, admins, and the staff of the show's courses."""
    if user.id == show.owner_id or is_staff(user, None):
        return True
    return any(is_staff(user, course_role(db, user, c)) for c in show.course_ids)


def connection_user(db: DbSession, conn: HTTPConnection, state: ServerState) -> User | None:
    """The user of a bearer token, else of the session cookie; None when neither is valid."""
    scheme, _, secret = conn.headers.get("authorization", "").partition(" ")
    if scheme.lower() == "bearer" and secret.strip():
        return token_user(db, secret.strip())
    cookie = conn.cookies.get(state.settings.session_cookie)
    return session_user(db, cookie) if cookie else None


def presented_watch_token(conn: HTTPConnection, state: ServerState, show_id: str) -> int | None:
    """The expiry of the valid watch token this connection presents (query or cookie)."""
    secret = state.settings.secret
    for token in (conn.query_params.get(WATCH_PARAM), conn.cookies.get(WATCH_COOKIE)):
        expiry = token_expiry(secret, show_id, token)
        if expiry is not None:
            return expiry
    return None


def may_connect(conn: HTTPConnection, state: ServerState, show: WatchedShow) -> bool:
    """Whether this request or WebSocket handshake may watch ``show`` (one short database
    transaction; call it off the event loop)."""
    if presented_watch_token(conn, state, show.id) is not None:
        return True
    with state.sessions() as db, db.begin():
        user = connection_user(db, conn, state)
        return user is not None and may_watch(db, user, show)
