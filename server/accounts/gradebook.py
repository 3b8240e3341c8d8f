"""A course's gradebook: per student and assignment, the score that counts, and its Canvas
import CSV.

The score of a submission is :func:`server.accounts.scores.submission_score` as staff see
it (late penalty and manual adjustments applied). Per student and assignment the gradebook
takes the ``best`` or the ``latest`` finished submission, as the assignment's
``score_policy`` says (or as one ``policy`` asked for every column); a student
with none has no entry (an empty cell); live submissions (practice) never count.
Rows: the course's students, by username.

Canvas CSV: ``"Student","ID","SIS User ID","SIS Login ID","Section"``, then one column per
assignment named ``"Title (id)"`` (the Showlab assignment id: Canvas adds a column it does
not know as a new assignment), a second row ``Points Possible`` with each maximum, then a
row per student; ``Student`` is "Last, First" when the display name has two parts.

Moodle CSV (its "Import grades from CSV file"): one identifier column per student for the
teacher to map — ``Username`` (Moodle's username), then ``ID number`` (the SIS User ID, empty
without one) and ``Email address`` as alternatives — then ``First name`` / ``Last name`` for
the reader and one column per assignment named ``"Title (id)"``. No ``Points Possible`` row:
Moodle would read it as a student; the maximum is the grade item's, set in Moodle.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from typing import Literal

from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession
from sqlalchemy.orm import selectinload

from server.accounts.scores import current_runs, submission_score
from server.db.models import (
    Assignment,
    Course,
    CourseRole,
    Enrolment,
    ScenarioVisibility,
    Submission,
    SubmissionKind,
    User,
)

Policy = Literal["best", "latest"]
CANVAS_COLUMNS = ("Student", "ID", "SIS User ID", "SIS Login ID", "Section")
MOODLE_COLUMNS = ("Username", "ID number", "Email address", "First name", "Last name")


@dataclass(frozen=True)
class Entry:
    """The counted submission of one student and assignment: ``score`` (points) =
    ``raw`` x (1 - late penalty) + ``adjustment`` (the manual points); ``run_id`` is its
    first counted run (a test run when there is one), the one a gradebook cell links to."""

    score: float
    submission_id: int
    version: int
    late_days: int
    raw: float = 0.0
    adjustment: float = 0.0
    run_id: int | None = None

    @property
    def late_points(self) -> float:
        """Points the late penalty took (0 on time)."""
        return self.raw + self.adjustment - self.score


@dataclass(frozen=True)
class Gradebook:
    assignments: list[Assignment]
    #: (user, section) by username.
    students: list[tuple[User, str]]
    #: (user id, assignment id) -> the counted entry.
    entries: dict[tuple[int, int], Entry]


def build_gradebook(db: DbSession, course: Course, policy: Policy | None = None) -> Gradebook:
    """The course's gradebook; ``policy`` counts the best or latest submission in every
    column, None as each assignment's ``score_policy`` says."""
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
        counted = submission_score(by_id[sub.assignment_id], sub, staff=True)
        score = counted.score
        if score is None:
            continue
        key = (sub.user_id, sub.assignment_id)
        rule = policy or by_id[sub.assignment_id].score_policy
        if rule == "latest" or key not in entries or score > entries[key].score:
            entries[key] = Entry(score, sub.id, sub.version, sub.late_days,
                                 raw=counted.raw or 0.0,
                                 adjustment=sum(a.points for a in sub.adjustments),
                                 run_id=_linked_run(sub))
    return Gradebook(assignments, students, entries)


def _linked_run(sub: Submission) -> int | None:
    runs = current_runs(sub)
    tests = [r for r in runs if r.visibility == ScenarioVisibility.TEST]
    return (tests or runs)[0].id if runs else None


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


def moodle_csv(book: Gradebook) -> str:
    out = io.StringIO()
    writer = csv.writer(out, quoting=csv.QUOTE_MINIMAL, lineterminator="\n")
    writer.writerow([*MOODLE_COLUMNS, *(f"{a.title} ({a.id})" for a in book.assignments)])
    for user, _ in book.students:
        first, _, last = (user.display_name or user.username).partition(" ")
        cells = [book.entries.get((user.id, a.id)) for a in book.assignments]
        writer.writerow([user.username, user.sis_user_id or "", user.email or "", first, last,
                         *("" if e is None else _points(e.score) for e in cells)])
    return out.getvalue()


#: The export formats by name (``?format=`` of the CSV route).
EXPORTS = {"canvas": canvas_csv, "moodle": moodle_csv}


def _points(x: float) -> str:
    return f"{x:.2f}".rstrip("0").rstrip(".")
