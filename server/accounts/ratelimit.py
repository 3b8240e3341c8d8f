"""The login rate limit: failed attempts per account and per client address in a sliding
window (settings ``login_window_s``, ``login_max_failures_per_*``).

Kept in the database, not in memory: every server process (and a restarted one) sees the same
count, so neither more processes nor a restart widen the limit. A success clears the
account's failures but not the address's (one good password must not reset an attacker who
tries many accounts from one address).
"""

from __future__ import annotations

from datetime import timedelta

from sqlalchemy import delete, func, select, update
from sqlalchemy.orm import Session as DbSession

from server.db.base import utcnow
from server.db.models import LoginAttempt
from server.errors import RateLimited
from server.settings import Settings


def check_login_allowed(db: DbSession, settings: Settings, username: str, address: str) -> None:
    """Raise RateLimited when the account or the address has used up its failures."""
    now = utcnow()
    since = now - timedelta(seconds=settings.login_window_s)
    for match, limit, what in (
            ((LoginAttempt.username == username) & ~LoginAttempt.cleared,
             settings.login_max_failures_per_account, "this account"),
            (LoginAttempt.address == address, settings.login_max_failures_per_address,
             "your address")):
        count, oldest = db.execute(select(func.count(), func.min(LoginAttempt.at))
                                   .where(match, LoginAttempt.at > since)).one()
        if count >= limit:
            retry = max(1, int((oldest - since).total_seconds()) + 1)
            raise RateLimited(f"too many failed logins for {what}; try again in {retry} s",
                              retry_after_s=retry)


def record_failure(db: DbSession, settings: Settings, username: str, address: str) -> None:
    """Count a failed login (and drop attempts older than the window)."""
    now = utcnow()
    db.execute(delete(LoginAttempt).where(
        LoginAttempt.at <= now - timedelta(seconds=settings.login_window_s)))
    db.add(LoginAttempt(username=username[:64], address=address[:64], at=now))


def clear_account(db: DbSession, username: str) -> None:
    """After a successful login: the account's failures no longer count against it."""
    db.execute(update(LoginAttempt).where(LoginAttempt.username == username)
               .values(cleared=True))
