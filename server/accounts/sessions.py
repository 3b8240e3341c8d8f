"""Browser sessions: server-side rows keyed by the SHA-256 of a random cookie secret.

Chosen over signed cookies because a row can be ended: logout, a password reset and expiry
take effect at once on the server, and the cookie carries nothing but a random id. The cost
is one indexed lookup per request, which the request makes anyway to load the user.
"""

from __future__ import annotations

from datetime import timedelta

from sqlalchemy import delete, select
from sqlalchemy.orm import Session as DbSession

from server.accounts.credentials import SESSION_PREFIX, hash_secret, new_secret
from server.db.base import utcnow
from server.db.models import Session, User

#: last_seen_at is written at most this often (spares a write on every request).
LAST_SEEN_RESOLUTION = timedelta(minutes=1)


def create_session(db: DbSession, user: User, lifetime_s: int, *, address: str | None = None,
                   user_agent: str | None = None) -> tuple[str, Session]:
    """Start a session for ``user``; returns its secret (the cookie value) and its row.
    The user's expired sessions are deleted on the way (they are never read again)."""
    secret = new_secret(SESSION_PREFIX)
    now = utcnow()
    db.execute(delete(Session).where(Session.user_id == user.id, Session.expires_at <= now))
    row = Session(user_id=user.id, token_hash=hash_secret(secret), created_at=now,
                  last_seen_at=now, expires_at=now + timedelta(seconds=lifetime_s),
                  address=address, user_agent=(user_agent or "")[:300] or None)
    db.add(row)
    db.flush()
    return secret, row


def session_user(db: DbSession, secret: str) -> User | None:
    """The active user of the session with this secret, or None (unknown, expired — then the
    row is deleted — or the user is disabled)."""
    if not secret.startswith(SESSION_PREFIX):
        return None
    row = db.scalar(select(Session).where(Session.token_hash == hash_secret(secret)))
    if row is None:
        return None
    now = utcnow()
    if row.expires_at <= now:
        db.delete(row)
        return None
    if now - row.last_seen_at >= LAST_SEEN_RESOLUTION:
        row.last_seen_at = now
    return row.user if row.user.is_active else None


def end_session(db: DbSession, secret: str) -> None:
    """Delete the session with this secret (nothing happens if there is none)."""
    db.execute(delete(Session).where(Session.token_hash == hash_secret(secret)))
