"""A course's gradebook: per student and assignment, the score that counts, and its Canvas
import CSV.

The score of a submission is :func:`server.accounts.scores.submission_score` as staff see
it (late penalty and manual adjustments applied). Per student and assignment the gradebook
takes the ``best`` finished submission (default) or the ``latest`` finished one; a student
with none has no entry (an empty cell); live submissions (practice) never count. Rows: the
course's students, by username.

Canvas CSV: ``"Student","ID","SIS User ID","SIS Login ID","Section"``, then one column per
assignment named ``"Title (id)"`` (the Showlab assignment id: Canvas adds a column it does
not know as a new assignment), a second row ``Points Possible`` with each maximum, then a
row per student; ``Student`` is "Last, First" when the display name has two parts.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from typing import Literal

from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession
from sqlalchemy.orm import selectinload

from server.accounts.scores import submission_score
from server.db.models import (
    Assignment,
    Course,
    CourseRole,
    Enrolment,
    Submission,
    SubmissionKind,
    User,
)

Policy = Literal["best", "latest"]
CANVAS_COLUMNS = ("Student", "ID", "SIS User ID", "SIS Login ID", "Section")


@dataclass(frozen=True)
class Entry:
    score: float
    submission_id: int
    version: int
    late_days: int


@dataclass(frozen=True)
class Gradebook:
    assignments: list[Assignment]
    #: (user, section) by username.
    students: list[tuple[User, str]]
    #: (user id, assignment id) -> the counted entry.
    entries: dict[tuple[int, int], Entry]


def build_gradebook(db: DbSession, course: Course, policy: Policy = "best") -> Gradebook:
    assignments = list(db.scalars(select(Assignment).where(Assignment.course_id == course.id)
                                  .order_by(Assignment.due_at.is_(None), Assignment.due_at,
                                            Assignment.id)))
    students = [(u, e.section) for e, u in db.execute(
        select(Enrolment, User).join(User).where(Enrolment.course_id == course.id,
                                                 Enrolment.role == CourseRole.STUDENT)
        .order_by(User.username))]
    by_id = {a.id: a for a in assignments}
    subs = db.scalars(select(Submission).where(Submission.assignment_id.in_(by_id),
                                               Submission.kind == SubmissionKind.GRADED)
                      .options(selectinload(Submission.runs),
                               selectinload(Submission.adjustments))
                      .order_by(Submission.version)).all()
    entries: dict[tuple[int, int], Entry] = {}
    for sub in subs:
        score = submission_score(by_id[sub.assignment_id], sub, staff=True).score
        if score is None:
            continue
        key = (sub.user_id, sub.assignment_id)
        if policy == "latest" or key not in entries or score > entries[key].score:
            entries[key] = Entry(score, sub.id, sub.version, sub.late_days)
    return Gradebook(assignments, students, entries)


def canvas_name(user: User) -> str:
    """"Last, First" from a two-part display name (else the name, or the username)."""
    parts = user.display_name.split()
    if len(parts) == 2:
        return f"{parts[1]}, {parts[0]}"
    return user.display_name or user.username


def canvas_csv(book: Gradebook) -> str:
    out = io.StringIO()
    writer = csv.writer(out, quoting=csv.QUOTE_ALL, lineterminator="\n")
    writer.writerow([*CANVAS_COLUMNS, *(f"{a.title} ({a.id})" for a in book.assignments)])
    writer.writerow(["Points Possible", "", "", "", "",
                     *(_points(a.max_score) for a in book.assignments)])
    for user, section in book.students:
        cells = [book.entries.get((user.id, a.id)) for a in book.assignments]
        writer.writerow([canvas_name(user), user.canvas_id or "", user.sis_user_id or "",
                         user.sis_login_id or user.username, section,
                         *("" if e is None else _points(e.score) for e in cells)])
    return out.getvalue()


def _points(x: float) -> str:
    return f"{x:.2f}".rstrip("0").rstrip(".")
