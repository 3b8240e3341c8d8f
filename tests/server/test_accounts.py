"""Accounts: password hashing, secrets, CSRF tokens, sessions, API tokens, the login rate
limit (on SQLite and PostgreSQL)."""

from __future__ import annotations

import hashlib
from datetime import timedelta

import pytest
from argon2 import PasswordHasher
from sqlalchemy import select

from server.accounts import passwords, ratelimit, sessions, tokens, users
from server.accounts.credentials import TOKEN_PREFIX, hash_secret, new_secret
from server.accounts.csrf import csrf_token, csrf_valid
from server.db.base import utcnow
from server.db.engine import transaction
from server.db.models import ApiToken, LoginAttempt, Session, UserRole
from server.errors import Conflict, InvalidInput, RateLimited
from tests.server.conftest import fast_settings


def test_argon2_round_trip_and_refusals(hasher: PasswordHasher) -> None:
    stored = passwords.hash_password(hasher, "correct horse")
    assert stored.startswith("$argon2id$")
    assert passwords.verify_password(hasher, stored, "correct horse")
    assert not passwords.verify_password(hasher, stored, "correct horsE")
    assert not passwords.verify_password(hasher, None, "correct horse")
    assert not passwords.verify_password(hasher, "not a hash", "correct horse")
    with pytest.raises(InvalidInput, match="at least 8"):
        passwords.hash_password(hasher, "short")


def test_stronger_parameters_ask_for_a_rehash(hasher: PasswordHasher) -> None:
    stored = passwords.hash_password(hasher, "correct horse")
    assert not passwords.needs_rehash(hasher, stored)
    assert passwords.needs_rehash(PasswordHasher(time_cost=2, memory_cost=64, parallelism=1),
                                  stored)


def test_secrets_are_random_and_stored_as_sha256() -> None:
    a, b = new_secret(TOKEN_PREFIX), new_secret(TOKEN_PREFIX)
    assert a != b and a.startswith(TOKEN_PREFIX) and len(a) == len(TOKEN_PREFIX) + 43
    assert hash_secret(a) == hashlib.sha256(a.encode()).hexdigest()


def test_csrf_token_is_bound_to_session_and_key() -> None:
    key = b"k" * 32
    token = csrf_token(key, "sls_one")
    assert csrf_valid(key, "sls_one", token)
    assert not csrf_valid(key, "sls_two", token)
    assert not csrf_valid(b"x" * 32, "sls_one", token)
    assert not csrf_valid(key, "sls_one", token[:-1] + ("0" if token[-1] != "0" else "1"))
    assert not csrf_valid(key, "sls_one", None)


def test_usernames_are_normalised_and_unique(db_factory, hasher) -> None:
    with transaction(db_factory) as db:
        user = users.create_user(db, hasher, "  Alice ", password="password1")
        assert user.username == "alice"
        with pytest.raises(Conflict):
            users.create_user(db, hasher, "ALICE")
        with pytest.raises(InvalidInput, match="username"):
            users.create_user(db, hasher, "al ice")


def test_sessions_expire_and_end_with_a_password_reset(db_factory, hasher) -> None:
    with transaction(db_factory) as db:
        user = users.create_user(db, hasher, "alice", password="password1")
        secret, row = sessions.create_session(db, user, 3600)
        assert sessions.session_user(db, secret) is user
        assert sessions.session_user(db, secret + "x") is None
        other, old = sessions.create_session(db, user, 3600)
        old.expires_at = utcnow() - timedelta(seconds=1)
        db.flush()
        assert sessions.session_user(db, other) is None
        db.flush()
        assert db.get(Session, old.id) is None           # the expired row is gone
        stale, row3 = sessions.create_session(db, user, 3600)
        row3.expires_at = utcnow() - timedelta(seconds=1)
        db.flush()
        sessions.create_session(db, user, 3600)          # a new login sweeps expired ones
        swept = select(Session).where(Session.token_hash == hash_secret(stale))
        assert db.scalar(swept.execution_options(populate_existing=True)) is None
        users.set_password(db, hasher, user, "password2")
        db.expire_all()
        assert sessions.session_user(db, secret) is None


def test_api_tokens_expire_revoke_and_record_use(db_factory, hasher) -> None:
    with transaction(db_factory) as db:
        user = users.create_user(db, hasher, "alice", password="password1")
        other = users.create_user(db, hasher, "bob", password="password1")
        row, secret = tokens.create_token(db, user, "laptop", 30)
        assert row.token_hash == hash_secret(secret) and secret.startswith(row.prefix)
        assert row.last_used_at is None
        assert tokens.token_user(db, secret) is user
        assert row.last_used_at is not None
        with pytest.raises(InvalidInput, match="1 to 366 days"):
            tokens.create_token(db, user, "long", 400)
        with pytest.raises(InvalidInput, match="name"):
            tokens.create_token(db, user, "  ", 30)
        with pytest.raises(Exception, match="no token"):
            tokens.revoke_token(db, other, row.id)       # someone else's: not found
        tokens.revoke_token(db, user, row.id)
        assert tokens.token_user(db, secret) is None
        row2, secret2 = tokens.create_token(db, user, "ci", 1)
        row2.expires_at = utcnow() - timedelta(seconds=1)
        assert tokens.token_user(db, secret2) is None
        assert db.get(ApiToken, row.id).revoked_at is not None


def test_login_rate_limit_per_account_and_per_address(db_factory, tmp_path) -> None:
    settings = fast_settings(tmp_path, login_max_failures_per_account=3,
                             login_max_failures_per_address=5, login_window_s=60)
    with transaction(db_factory) as db:
        for _ in range(3):
            ratelimit.check_login_allowed(db, settings, "alice", "10.0.0.1")
            ratelimit.record_failure(db, settings, "alice", "10.0.0.1")
        with pytest.raises(RateLimited, match="this account") as caught:
            ratelimit.check_login_allowed(db, settings, "alice", "10.0.0.9")
        assert 1 <= caught.value.retry_after_s <= 61
        # another account from the same address is still allowed until the address limit
        ratelimit.check_login_allowed(db, settings, "bob", "10.0.0.1")
        ratelimit.record_failure(db, settings, "bob", "10.0.0.1")
        ratelimit.record_failure(db, settings, "carol", "10.0.0.1")
        with pytest.raises(RateLimited, match="your address"):
            ratelimit.check_login_allowed(db, settings, "dave", "10.0.0.1")
        # a success clears the account's count, not the address's
        ratelimit.clear_account(db, "alice")
        ratelimit.check_login_allowed(db, settings, "alice", "10.0.0.2")
        with pytest.raises(RateLimited):
            ratelimit.check_login_allowed(db, settings, "alice", "10.0.0.1")


def test_old_failures_leave_the_window(db_factory, tmp_path) -> None:
    settings = fast_settings(tmp_path, login_max_failures_per_account=2, login_window_s=60)
    with transaction(db_factory) as db:
        old = utcnow() - timedelta(seconds=61)
        db.add_all([LoginAttempt(username="alice", address="a", at=old) for _ in range(5)])
        db.flush()
        ratelimit.check_login_allowed(db, settings, "alice", "a")
        ratelimit.record_failure(db, settings, "alice", "a")   # also prunes the old rows
        db.flush()
        assert db.query(LoginAttempt).count() == 1


def test_user_roles_are_checked_by_the_database(db_factory, hasher) -> None:
    from sqlalchemy import text
    from sqlalchemy.exc import IntegrityError

    with pytest.raises(IntegrityError), transaction(db_factory) as db:
        users.create_user(db, hasher, "alice", role=UserRole.ADMIN)
        db.execute(text("UPDATE users SET role = 'superuser'"))
