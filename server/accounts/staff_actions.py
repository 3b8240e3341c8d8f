"""What the staff pages change, each with its audit entry in the same transaction: a
roster import, an extension granted or withdrawn, an assignment's policies edited, scores
published. (The JSON routes of the same actions record the same audit actions.)
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from argon2 import PasswordHasher
from sqlalchemy.orm import Session as DbSession

from server.accounts import audit
from server.accounts.assignments import update_assignment
from server.accounts.extensions import grant, withdraw
from server.accounts.roster import ImportedStudent, RosterRow, import_roster
from server.db.models import Assignment, Course, Extension, User


def import_students(db: DbSession, hasher: PasswordHasher, course: Course, rows: list[RosterRow],
                    actor: User, *, make_passwords: bool) -> list[ImportedStudent]:
    """Enrol ``rows`` (already checked: :func:`server.accounts.roster.read_roster` found no
    problem) as students of ``course``."""
    done = import_roster(db, hasher, course, rows, make_passwords=make_passwords)
    audit.record(db, actor, "roster.import", target_type="course", target_id=course.id,
                 course_id=course.id, rows=len(rows),
                 new_accounts=sum(d.created_user for d in done),
                 new_enrolments=sum(d.created_enrolment for d in done))
    return done


def grant_extension(db: DbSession, row: Assignment, student: User, due_at: datetime,
                    actor: User) -> Extension:
    ext = grant(db, row, student, due_at, actor)
    audit.record(db, actor, "extension.grant", target_type="extension", target_id=ext.id,
                 course_id=row.course_id, assignment_id=row.id, user_id=student.id,
                 due_at=ext.due_at.isoformat())
    return ext


def withdraw_extension(db: DbSession, row: Assignment, extension_id: int,
                       actor: User) -> Extension:
    ext = withdraw(db, row, extension_id)
    audit.record(db, actor, "extension.withdraw", target_type="extension", target_id=ext.id,
                 course_id=row.course_id, assignment_id=row.id, user_id=ext.user_id)
    return ext


def edit_assignment(db: DbSession, row: Assignment, changes: dict[str, Any],
                    actor: User) -> dict[str, Any]:
    """Apply policy ``changes`` (InvalidInput when they contradict each other); returns
    {field: [old, new]} of what changed, audit-logged when anything did."""
    changed = update_assignment(row, changes)
    if changed:
        audit.record(db, actor, "assignment.update", target_type="assignment",
                     target_id=row.id, course_id=row.course_id, changed=changed)
    return changed
