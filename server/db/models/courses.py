"""Courses and enrolments (a role per user per course)."""

from __future__ import annotations

import enum
from datetime import datetime

from sqlalchemy import ForeignKey, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from server.db.base import Base, UTCDateTime, str_enum, table_args, utcnow
from server.db.models.accounts import User


class CourseRole(enum.StrEnum):
    """A user's role in one course."""

    STUDENT = "student"
    TA = "ta"
    INSTRUCTOR = "instructor"


class Course(Base):
    """A course offering; ``code`` is its unique short name (e.g. ``ae4320-2026``)."""

    __tablename__ = "courses"

    id: Mapped[int] = mapped_column(primary_key=True)
    code: Mapped[str] = mapped_column(String(64), unique=True)
    title: Mapped[str] = mapped_column(String(200))
    term: Mapped[str] = mapped_column(String(64), default="")
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)

    enrolments: Mapped[list[Enrolment]] = relationship(
        back_populates="course", cascade="all, delete-orphan")


class Enrolment(Base):
    """``user`` takes part in ``course`` as ``role`` (one row per pair); ``section`` from the
    roster (Canvas's "Section" column)."""

    __tablename__ = "enrolments"
    __table_args__ = table_args(UniqueConstraint("course_id", "user_id"))

    id: Mapped[int] = mapped_column(primary_key=True)
    course_id: Mapped[int] = mapped_column(ForeignKey("courses.id", ondelete="CASCADE"))
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    role: Mapped[CourseRole] = mapped_column(str_enum(CourseRole, "course_role"))
    section: Mapped[str] = mapped_column(String(100), default="")
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)

    course: Mapped[Course] = relationship(back_populates="enrolments")
    user: Mapped[User] = relationship(back_populates="enrolments")
