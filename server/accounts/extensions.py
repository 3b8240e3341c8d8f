"""Extensions: a later due date for one student on one assignment.

The student's own due date (:func:`due_for`) is the extension's when there is one, else the
assignment's; the late flag and late days of their submissions — and so the late penalty —
count from it. Granting, changing or withdrawing an extension recomputes the late days of
that student's submissions of the assignment, so the penalty always matches the due date in
force. Only students of the assignment's course get extensions.
"""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession

from server.accounts.assignments import late_days
from server.db.models import Assignment, CourseRole, Enrolment, Extension, Submission, User
from server.errors import InvalidInput, NotFound


def due_for(db: DbSession, row: Assignment, user_id: int) -> datetime | None:
    """The due date that holds for ``user_id``: their extension's, else the assignment's."""
    extended = db.scalar(select(Extension.due_at).where(Extension.assignment_id == row.id,
                                                        Extension.user_id == user_id))
    return extended if extended is not None else row.due_at


def course_student(db: DbSession, row: Assignment, key: int | str) -> User:
    """The student of ``row``'s course named by id or username; InvalidInput otherwise."""
    where = User.id == key if isinstance(key, int) else User.username == key.strip().lower()
    user = db.scalar(select(User).join(Enrolment, Enrolment.user_id == User.id).where(
        where, Enrolment.course_id == row.course_id, Enrolment.role == CourseRole.STUDENT))
    if user is None:
        raise InvalidInput(f"{key!r} is not a student of this assignment's course "
                           "(give the username or the user id of an enrolled student)")
    return user


def grant(db: DbSession, row: Assignment, student: User, due_at: datetime,
          granted_by: User) -> Extension:
    """Give ``student`` the due date ``due_at`` (replacing an earlier extension)."""
    ext = db.scalar(select(Extension).where(Extension.assignment_id == row.id,
                                            Extension.user_id == student.id))
    if ext is None:
        ext = Extension(assignment_id=row.id, user_id=student.id, due_at=due_at,
                        granted_by_id=granted_by.id)
        db.add(ext)
    else:
        ext.due_at, ext.granted_by_id = due_at, granted_by.id
    db.flush()
    recompute_late_days(db, row, student.id)
    return ext


def withdraw(db: DbSession, row: Assignment, extension_id: int) -> Extension:
    """Remove the extension (the assignment's due date holds again); NotFound if ``row``
    has no extension ``extension_id``."""
    ext = db.get(Extension, extension_id)
    if ext is None or ext.assignment_id != row.id:
        raise NotFound(f"no extension {extension_id} on assignment {row.id}")
    db.delete(ext)
    db.flush()
    recompute_late_days(db, row, ext.user_id)
    return ext


def recompute_late_days(db: DbSession, row: Assignment, user_id: int | None = None) -> int:
    """Recompute ``late`` and ``late_days`` of the submissions of ``row`` — one student's, or
    (``user_id`` None, after the assignment's due date moved) everyone's — from each
    student's due date now in force; returns how many submissions' late days changed."""
    extended = dict(db.execute(select(Extension.user_id, Extension.due_at).where(
        Extension.assignment_id == row.id)).all())
    where = [Submission.assignment_id == row.id]
    if user_id is not None:
        where.append(Submission.user_id == user_id)
    changed = 0
    for sub in db.scalars(select(Submission).where(*where)):
        days = late_days(extended.get(sub.user_id, row.due_at), sub.submitted_at)
        changed += days != sub.late_days
        sub.late_days, sub.late = days, days > 0
    return changed


def extensions_of(db: DbSession, row: Assignment) -> list[tuple[Extension, User]]:
    """The assignment's extensions with their students, by username."""
    return [(e, u) for e, u in db.execute(
        select(Extension, User).join(User, User.id == Extension.user_id)
        .where(Extension.assignment_id == row.id).order_by(User.username))]
