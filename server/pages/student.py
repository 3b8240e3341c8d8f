"""What the student pages show, read through the domain layer (``server.accounts``): the
courses and assignments a user sees, per assignment their best score and submissions left,
their submission history and recent runs. Plain data for the templates; no HTTP here.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.orm import Session as DbSession
from sqlalchemy.orm import selectinload

from server.accounts.assignments import released
from server.accounts.courses import is_staff
from server.accounts.extensions import due_for
from server.accounts.scores import SubmissionScore, run_score_visible, submission_score
from server.accounts.submissions import counted_submissions
from server.db.models import Assignment, Course, CourseRole, Enrolment, Run, Submission, User

RECENT_RUNS = 10


@dataclass(frozen=True)
class AssignmentRow:
    assignment: Assignment
    due_at: datetime | None  # the user's own (an extension's when they have one)
    best: float | None  # best visible score of the user's submissions
    submitted: int
    left: int | None  # None: no limit


@dataclass(frozen=True)
class CourseBlock:
    course: Course
    role: CourseRole
    assignments: list[AssignmentRow]


@dataclass(frozen=True)
class HistoryRow:
    submission: Submission
    score: SubmissionScore
    runs: list[Run]


@dataclass(frozen=True)
class RecentRun:
    run: Run
    assignment: Assignment
    version: int
    score_visible: bool


def submissions_left(db: DbSession, row: Assignment, user: User) -> int | None:
    """How many more times ``user`` may submit now (None: no limit); counts the period's
    submissions as :func:`server.accounts.submissions.check_limit` does."""
    if row.submission_limit is None:
        return None
    where, _ = counted_submissions(row, user)
    used = db.scalar(select(func.count()).select_from(Submission).where(*where)) or 0
    return max(0, row.submission_limit - used)


def history(db: DbSession, row: Assignment, user: User, staff: bool) -> list[HistoryRow]:
    """The user's submissions of ``row``, newest first, with scores as they may see them."""
    subs = db.scalars(select(Submission)
                      .where(Submission.assignment_id == row.id, Submission.user_id == user.id)
                      .options(selectinload(Submission.runs),
                               selectinload(Submission.adjustments))
                      .order_by(Submission.version.desc())).all()
    return [HistoryRow(s, submission_score(row, s, staff), sorted(s.runs, key=lambda r: r.id))
            for s in subs]


def assignment_row(db: DbSession, row: Assignment, user: User, staff: bool) -> AssignmentRow:
    rows = history(db, row, user, staff)
    scores = [h.score.score for h in rows if h.score.score is not None]
    return AssignmentRow(row, due_for(db, row, user.id), max(scores) if scores else None,
                         len(rows), submissions_left(db, row, user))


def courses(db: DbSession, user: User) -> list[CourseBlock]:
    """The user's courses (by code) with the assignments they see, by due date."""
    out = []
    member = db.execute(select(Course, Enrolment.role).join(Enrolment)
                        .where(Enrolment.user_id == user.id).order_by(Course.code)).all()
    for course, role in member:
        staff = is_staff(user, role)
        where = [Assignment.course_id == course.id] + ([] if staff else [released()])
        rows = db.scalars(select(Assignment).where(*where)
                          .order_by(Assignment.due_at.is_(None), Assignment.due_at,
                                    Assignment.id)).all()
        shown = [assignment_row(db, r, user, staff) for r in rows]
        out.append(CourseBlock(course, role, shown))
    return out


def recent_runs(db: DbSession, user: User, limit: int = RECENT_RUNS) -> list[RecentRun]:
    """The user's newest runs (any assignment), newest first."""
    found = db.execute(select(Run, Submission, Assignment)
                       .join(Submission, Run.submission_id == Submission.id)
                       .join(Assignment, Submission.assignment_id == Assignment.id)
                       .where(Submission.user_id == user.id)
                       .order_by(Run.id.desc()).limit(limit)).all()
    return [RecentRun(run, row, sub.version, run_score_visible(row, False, run))
            for run, sub, row in found]
