"""Who opens and who may see a live session: the caller of ``WS /api/v1/sessions`` (API
token or session cookie) and the courses that make a session visible to staff."""

from __future__ import annotations

from dataclasses import dataclass
from urllib.parse import urlsplit

from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession
from starlette.requests import HTTPConnection

from server.accounts.courses import STAFF_ROLES
from server.accounts.sessions import session_user
from server.accounts.tokens import bearer_user
from server.db.models import Enrolment, User, UserRole
from server.errors import NotAuthenticated


@dataclass(frozen=True)
class Principal:
    """A user as the session registry sees them."""

    user_id: int
    username: str
    admin: bool
    #: Courses the user is a member of (any role), and those where they are staff.
    member_of: frozenset[int]
    staff_of: frozenset[int]


def principal(db: DbSession, user: User) -> Principal:
    rows = db.execute(select(Enrolment.course_id, Enrolment.role)
                      .where(Enrolment.user_id == user.id)).all()
    return Principal(user.id, user.username, user.role == UserRole.ADMIN,
                     frozenset(c for c, _ in rows),
                     frozenset(c for c, role in rows if role in STAFF_ROLES))


def connection_user(db: DbSession, conn: HTTPConnection, cookie_name: str) -> User:
    """The user of a WebSocket handshake: ``Authorization: Bearer <token>`` (scripts), else
    the session cookie of a page on this server (its ``Origin`` must be this server's, so
    another site's page cannot open a session in the user's name). NotAuthenticated saying
    what to send otherwise."""
    auth = conn.headers.get("authorization")
    if auth is not None:
        return bearer_user(db, auth)
    secret = conn.cookies.get(cookie_name)
    if not secret:
        raise NotAuthenticated("send 'Authorization: Bearer <token>' (set SHOWLAB_TOKEN to an "
                               "API token of yours) or log in first")
    origin = conn.headers.get("origin")
    if origin is not None and urlsplit(origin).netloc != conn.headers.get("host"):
        raise NotAuthenticated(f"a session cookie is accepted from this server's own pages "
                               f"only, not from {origin}")
    user = session_user(db, secret)
    if user is None:
        raise NotAuthenticated("the session has ended; log in again")
    return user
