"""Users: creation, passwords, lookup. Usernames are normalised to lower case."""

from __future__ import annotations

import re

from argon2 import PasswordHasher
from sqlalchemy import delete, select
from sqlalchemy.orm import Session as DbSession

from server.accounts.passwords import hash_password
from server.db.base import utcnow
from server.db.models import Session, User, UserRole
from server.errors import Conflict, InvalidInput, NotFound

#: What a username may look like (a Canvas SIS login or an e-mail address fits).
USERNAME_PATTERN = re.compile(r"[a-z0-9][a-z0-9._@+-]{0,63}")


def normalize_username(name: str) -> str:
    """Lower-cased, stripped ``name``; InvalidInput when it does not fit USERNAME_PATTERN."""
    norm = name.strip().lower()
    if not USERNAME_PATTERN.fullmatch(norm):
        raise InvalidInput(f"username {name!r}: use 1 to 64 letters, digits and . _ @ + - "
                           "(starting with a letter or digit)")
    return norm


def find_user(db: DbSession, username: str) -> User | None:
    return db.scalar(select(User).where(User.username == username.strip().lower()))


def get_user(db: DbSession, username: str) -> User:
    user = find_user(db, username)
    if user is None:
        raise NotFound(f"no user {username!r}")
    return user


def create_user(db: DbSession, hasher: PasswordHasher, username: str, *,
                role: UserRole = UserRole.STUDENT, password: str | None = None,
                display_name: str = "", email: str | None = None) -> User:
    """Add a user (Conflict if the name is taken); without a password the account cannot log
    in until one is set."""
    norm = normalize_username(username)
    if find_user(db, norm) is not None:
        raise Conflict(f"user {norm!r} already exists")
    user = User(username=norm, role=role, display_name=display_name or norm, email=email)
    if password is not None:
        user.password_hash = hash_password(hasher, password)
        user.password_changed_at = utcnow()
    db.add(user)
    db.flush()
    return user


def set_password(db: DbSession, hasher: PasswordHasher, user: User, password: str) -> None:
    """Set a new password and end every browser session of the user."""
    user.password_hash = hash_password(hasher, password)
    user.password_changed_at = utcnow()
    db.execute(delete(Session).where(Session.user_id == user.id))
