"""Logging in with a password: the one procedure the JSON API and the login page share.

Rate limit first (per account and per address), then the password; a failure is counted
(and committed even though the request then fails), a success clears the account's failures,
upgrades an outdated hash, ends the browser's previous session and starts a new one.
"""

from __future__ import annotations

from dataclasses import dataclass

from argon2 import PasswordHasher
from sqlalchemy.orm import Session as DbSession

from server.accounts.csrf import csrf_token
from server.accounts.passwords import needs_rehash, verify_password
from server.accounts.ratelimit import check_login_allowed, clear_account, record_failure
from server.accounts.sessions import create_session, end_session
from server.accounts.users import find_user
from server.db.models import Session, User
from server.errors import LoginFailed
from server.settings import Settings


@dataclass(frozen=True)
class LoggedIn:
    user: User
    #: The new session's secret (the session cookie's value) and its row.
    secret: str
    session: Session
    #: The session's CSRF token (``server.accounts.csrf``).
    csrf: str


def log_in(db: DbSession, settings: Settings, hasher: PasswordHasher, username: str,
           password: str, *, address: str, user_agent: str | None = None,
           old_secret: str | None = None) -> LoggedIn:
    """Check the password and start a session. Raises RateLimited when the account or the
    address has used up its failures, LoginFailed (never saying which part was wrong)."""
    username = username.strip().lower()
    check_login_allowed(db, settings, username, address)
    user = find_user(db, username)
    ok = verify_password(hasher, user.password_hash if user else None, password)
    if user is None or not ok or not user.is_active:
        record_failure(db, settings, username, address)
        db.commit()  # the failure counts even though the request fails
        raise LoginFailed("wrong username or password")
    clear_account(db, username)
    assert user.password_hash is not None
    if needs_rehash(hasher, user.password_hash):
        user.password_hash = hasher.hash(password)
    if old_secret:
        end_session(db, old_secret)
    secret, session = create_session(db, user, settings.session_lifetime_s, address=address,
                                     user_agent=user_agent)
    return LoggedIn(user, secret, session, csrf_token(settings.secret, secret))
