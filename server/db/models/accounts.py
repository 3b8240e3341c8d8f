"""Users, browser sessions, API tokens and login attempts (the rate limiter's record)."""

from __future__ import annotations

import enum
from datetime import datetime
from typing import TYPE_CHECKING

from sqlalchemy import ForeignKey, Index, String
from sqlalchemy.orm import Mapped, mapped_column, relationship

from server.db.base import Base, UTCDateTime, str_enum, table_args, utcnow

if TYPE_CHECKING:
    from server.db.models.courses import Enrolment


class UserRole(enum.StrEnum):
    """A user's role on the whole server (course roles are per enrolment)."""

    STUDENT = "student"
    INSTRUCTOR = "instructor"   # may create courses
    ADMIN = "admin"             # sees and manages everything


class User(Base):
    """A person who logs in. ``username`` is stored lower case and is unique.

    ``password_hash`` is an Argon2 PHC string, or None for an account that cannot log in with
    a password yet (imported from a roster without credentials). The Canvas identifiers come
    from a roster import and key the gradebook export.
    """

    __tablename__ = "users"

    id: Mapped[int] = mapped_column(primary_key=True)
    username: Mapped[str] = mapped_column(String(64), unique=True)
    display_name: Mapped[str] = mapped_column(String(200), default="")
    email: Mapped[str | None] = mapped_column(String(320))
    role: Mapped[UserRole] = mapped_column(str_enum(UserRole, "user_role"),
                                           default=UserRole.STUDENT)
    password_hash: Mapped[str | None] = mapped_column(String(255))
    is_active: Mapped[bool] = mapped_column(default=True)
    canvas_id: Mapped[str | None] = mapped_column(String(64))
    sis_user_id: Mapped[str | None] = mapped_column(String(64))
    sis_login_id: Mapped[str | None] = mapped_column(String(128))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    password_changed_at: Mapped[datetime | None] = mapped_column(UTCDateTime)

    enrolments: Mapped[list[Enrolment]] = relationship(
        back_populates="user", cascade="all, delete-orphan")


class Session(Base):
    """A browser login. The cookie holds a random token; only its SHA-256 is stored."""

    __tablename__ = "sessions"

    id: Mapped[int] = mapped_column(primary_key=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    expires_at: Mapped[datetime] = mapped_column(UTCDateTime)
    last_seen_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    address: Mapped[str | None] = mapped_column(String(64))
    user_agent: Mapped[str | None] = mapped_column(String(300))

    user: Mapped[User] = relationship()


class ApiToken(Base):
    """A named, expiring, revocable API token for scripts (``Authorization: Bearer``).

    The secret is shown once when made; the table keeps its SHA-256 and a short prefix to
    recognise it by in a list.
    """

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(primary_key=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(100))
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    prefix: Mapped[str] = mapped_column(String(16))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    expires_at: Mapped[datetime] = mapped_column(UTCDateTime)
    last_used_at: Mapped[datetime | None] = mapped_column(UTCDateTime)
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime)

    user: Mapped[User] = relationship()


class LoginAttempt(Base):
    """One failed password login, for the per-account and per-address rate limits.

    Rows older than the window are deleted as new ones come in. The account is keyed by the
    username as typed (lower case), so guessing at a name that does not exist is limited too.
    A successful login sets ``cleared`` on the account's rows: they stop counting against the
    account but still count against the address.
    """

    __tablename__ = "login_attempts"
    __table_args__ = table_args(Index("ix_login_attempts_username_at", "username", "at"),
                                Index("ix_login_attempts_address_at", "address", "at"))

    id: Mapped[int] = mapped_column(primary_key=True)
    username: Mapped[str] = mapped_column(String(64))
    address: Mapped[str] = mapped_column(String(64))
    at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
    cleared: Mapped[bool] = mapped_column(default=False)
