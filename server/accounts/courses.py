"""Courses, enrolments and who may see what in them.

The visibility rule every route uses: a course is visible to its members and to admins; to
anyone else it does not exist (NotFound, never Forbidden).
"""

from __future__ import annotations

import re

from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession

from server.db.models import Course, CourseRole, Enrolment, User, UserRole
from server.errors import Conflict, InvalidInput, NotFound

COURSE_CODE_PATTERN = re.compile(r"[a-z0-9][a-z0-9._-]{0,63}")
#: Course roles that see the whole course (members, every submission, the gradebook).
STAFF_ROLES = frozenset({CourseRole.INSTRUCTOR, CourseRole.TA})


def create_course(db: DbSession, code: str, title: str, term: str = "") -> Course:
    norm = code.strip().lower()
    if not COURSE_CODE_PATTERN.fullmatch(norm):
        raise InvalidInput(f"course code {code!r}: use 1 to 64 letters, digits and . _ -")
    if db.scalar(select(Course).where(Course.code == norm)) is not None:
        raise Conflict(f"course {norm!r} already exists")
    course = Course(code=norm, title=title.strip() or norm, term=term)
    db.add(course)
    db.flush()
    return course


def find_course(db: DbSession, code_or_id: str) -> Course:
    """A course by its code (or its numeric id); NotFound naming it otherwise."""
    key = code_or_id.strip().lower()
    course = db.scalar(select(Course).where(Course.code == key))
    if course is None and key.isdigit():
        course = db.get(Course, int(key))
    if course is None:
        raise NotFound(f"no course {code_or_id!r}")
    return course


def enrol(db: DbSession, course: Course, user: User, role: CourseRole,
          section: str = "") -> tuple[Enrolment, bool]:
    """Put ``user`` in ``course`` as ``role`` (updating role and section if already there);
    returns the enrolment and whether it is new."""
    row = db.scalar(select(Enrolment).where(Enrolment.course_id == course.id,
                                            Enrolment.user_id == user.id))
    created = row is None
    if row is None:
        row = Enrolment(course_id=course.id, user_id=user.id, role=role, section=section)
        db.add(row)
    else:
        row.role = role
        row.section = section or row.section
    db.flush()
    return row, created


def course_role(db: DbSession, user: User, course_id: int) -> CourseRole | None:
    """The user's role in the course, or None when not a member."""
    return db.scalar(select(Enrolment.role).where(Enrolment.course_id == course_id,
                                                  Enrolment.user_id == user.id))


def visible_course(db: DbSession, user: User, course_id: int) -> tuple[Course, CourseRole | None]:
    """The course and the user's role in it (None for an admin who is not a member);
    NotFound when the user is neither a member nor an admin, exactly as if it did not exist."""
    course = db.get(Course, course_id)
    role = course_role(db, user, course_id) if course else None
    if course is None or (role is None and user.role != UserRole.ADMIN):
        raise NotFound(f"no course {course_id}")
    return course, role


def is_staff(user: User, role: CourseRole | None) -> bool:
    """Instructors and TAs of the course, and admins, see all of it."""
    return user.role == UserRole.ADMIN or role in STAFF_ROLES
