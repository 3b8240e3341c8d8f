"""API tokens: named, expiring, revocable; the secret is shown once and stored as SHA-256."""

from __future__ import annotations

from datetime import timedelta

from sqlalchemy import Select, select
from sqlalchemy.orm import Session as DbSession

from server.accounts.credentials import (
    DISPLAY_PREFIX_LENGTH,
    TOKEN_PREFIX,
    hash_secret,
    new_secret,
)
from server.accounts.sessions import LAST_SEEN_RESOLUTION
from server.db.base import utcnow
from server.db.models import ApiToken, User
from server.errors import InvalidInput, NotAuthenticated, NotFound

#: The longest a token may live, days (a leaked token must die on its own eventually).
MAX_LIFETIME_DAYS = 366


def create_token(db: DbSession, user: User, name: str,
                 lifetime_days: int) -> tuple[ApiToken, str]:
    """Make a token for ``user``; returns the row and the secret (shown once, never stored)."""
    name = name.strip()
    if not name:
        raise InvalidInput("give the token a name (e.g. where it is used)")
    if not 1 <= lifetime_days <= MAX_LIFETIME_DAYS:
        raise InvalidInput(f"a token lives 1 to {MAX_LIFETIME_DAYS} days, not {lifetime_days}")
    secret = new_secret(TOKEN_PREFIX)
    now = utcnow()
    row = ApiToken(user_id=user.id, name=name[:100], token_hash=hash_secret(secret),
                   prefix=secret[:DISPLAY_PREFIX_LENGTH], created_at=now,
                   expires_at=now + timedelta(days=lifetime_days))
    db.add(row)
    db.flush()
    return row, secret


def token_user(db: DbSession, secret: str) -> User | None:
    """The active owner of a valid (known, unexpired, unrevoked) token, or None; records the
    use in ``last_used_at`` (to the minute)."""
    if not secret.startswith(TOKEN_PREFIX):
        return None
    row = db.scalar(select(ApiToken).where(ApiToken.token_hash == hash_secret(secret)))
    now = utcnow()
    if row is None or row.revoked_at is not None or row.expires_at <= now:
        return None
    if row.last_used_at is None or now - row.last_used_at >= LAST_SEEN_RESOLUTION:
        row.last_used_at = now
    return row.user if row.user.is_active else None


def tokens_of(user: User) -> Select[tuple[ApiToken]]:
    """The query of the user's tokens, newest first (revoked ones too)."""
    return select(ApiToken).where(ApiToken.user_id == user.id).order_by(ApiToken.id.desc())


def bearer_user(db: DbSession, header: str) -> User:
    """The owner of the API token in an ``Authorization: Bearer <token>`` header value;
    NotAuthenticated saying what is wrong otherwise."""
    scheme, _, secret = header.partition(" ")
    if scheme.lower() != "bearer" or not secret.strip():
        raise NotAuthenticated("the Authorization header must be 'Bearer <token>'")
    user = token_user(db, secret.strip())
    if user is None:
        raise NotAuthenticated("the API token is unknown, expired or revoked; "
                               "make a new one (POST /api/v1/tokens)")
    return user


def revoke_token(db: DbSession, user: User, token_id: int) -> ApiToken:
    """Revoke one of the user's tokens (NotFound for anyone else's); revoking twice is fine."""
    row = db.get(ApiToken, token_id)
    if row is None or row.user_id != user.id:
        raise NotFound(f"no token {token_id}")
    if row.revoked_at is None:
        row.revoked_at = utcnow()
    return row
