"""Course assignments: a row linking a course to an assignment folder (``server.grading``)
with the policies instructors edit — release and due dates, the late penalty, the submission
limit, whether scores are published — and who may see it.

Rules (all times UTC):

- A student sees an assignment of their course once it is *released* (:func:`released`, the
  one definition, in SQL): ``published`` and ``release_at`` empty or past. Before that,
  and for anyone outside the course, it does not exist (NotFound). Staff (instructors,
  TAs, admins) see every assignment of their courses.
- A submission ``late_days`` = whole days, rounded up, past the student's due date (the
  assignment's, or their extension's; 1 s late is 1 day).
  The penalty is ``min(late_penalty_cap, late_penalty_per_day * late_days)`` of the score.
- Hidden (``test``) scenario scores show to students once ``scores_published`` is set and
  the due date has passed.
"""

from __future__ import annotations

import hashlib
import json
import math
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import ColumnElement, select
from sqlalchemy.orm import Session as DbSession
from sqlalchemy.orm import object_session

from server.accounts.courses import is_staff, visible_course
from server.db.base import utcnow
from server.db.models import Assignment, Course, CourseRole, User
from server.errors import Conflict, InvalidInput, NotFound
from server.grading.loader import Catalogue, LoadedAssignment

#: The policy fields an instructor sets (POST) and edits (PATCH).
POLICY_FIELDS = ("title", "release_at", "due_at", "late_penalty_per_day", "late_penalty_cap",
                 "submission_limit", "submission_period_s", "published", "scores_published",
                 "score_policy")
DAY = timedelta(days=1)


def spec_document(loaded: LoadedAssignment) -> tuple[dict[str, Any], str]:
    """The validated spec as JSON and its SHA-256 (over canonical JSON: a rubric change
    changes it, a reformatted YAML does not)."""
    doc = loaded.spec.model_dump(mode="json")
    return doc, spec_digest(doc)


def spec_digest(doc: dict[str, Any]) -> str:
    """SHA-256 of a spec document's canonical JSON (what runs are stamped with)."""
    canonical = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


def catalogue_entry(catalogue: Catalogue, slug: str) -> LoadedAssignment:
    """The loaded assignment folder ``slug``; InvalidInput naming the ones there are."""
    loaded = catalogue.assignments.get(slug)
    if loaded is None:
        known = ", ".join(sorted(catalogue.assignments)) or "none"
        raise InvalidInput(f"no assignment folder {slug!r} is loaded (loaded: {known})")
    return loaded


def check_policy(row: Assignment) -> None:
    """InvalidInput when the policies contradict each other."""
    if row.release_at and row.due_at and row.due_at < row.release_at:
        raise InvalidInput("due_at must not be before release_at")
    if row.submission_period_s is not None and row.submission_limit is None:
        raise InvalidInput("submission_period_s needs a submission_limit")


def create_assignment(db: DbSession, course: Course, loaded: LoadedAssignment,
                      **policy: Any) -> Assignment:
    """Add ``loaded`` to ``course`` with ``policy`` (keys of :data:`POLICY_FIELDS`);
    Conflict when the course already has that folder."""
    if db.scalar(select(Assignment.id).where(Assignment.course_id == course.id,
                                             Assignment.slug == loaded.slug)) is not None:
        raise Conflict(f"course {course.code!r} already has assignment {loaded.slug!r}")
    doc, sha = spec_document(loaded)
    row = Assignment(course_id=course.id, slug=loaded.slug, title=loaded.spec.title,
                     summary=loaded.spec.summary, spec=doc, spec_sha256=sha,
                     max_score=loaded.spec.max_points)
    update_assignment(row, {k: v for k, v in policy.items() if v is not None})
    db.add(row)
    db.flush()
    return row


def update_assignment(row: Assignment, changes: dict[str, Any]) -> dict[str, Any]:
    """Apply ``changes`` (policy fields only) and return what changed, as JSON-able values
    {field: [old, new]} for the audit log."""
    changed = {}
    for name, value in changes.items():
        if name not in POLICY_FIELDS:
            raise InvalidInput(f"{name!r} is not an assignment policy field")
        old = getattr(row, name)
        if old != value:
            changed[name] = [_jsonable(old), _jsonable(value)]
            setattr(row, name, value)
    check_policy(row)
    return changed


def _jsonable(value: Any) -> Any:
    return value.isoformat() if isinstance(value, datetime) else value


def released(now: datetime | None = None) -> ColumnElement[bool]:
    """The one definition of *released* (students see the assignment), as a SQL condition on
    ``Assignment``: ``published``, and ``release_at`` empty or not after ``now``."""
    now = now or utcnow()
    return Assignment.published.is_(True) & (
        Assignment.release_at.is_(None) | (Assignment.release_at <= now))


def is_released(row: Assignment, now: datetime | None = None) -> bool:
    """Whether the stored ``row`` is :func:`released` at ``now``, asked of the database
    through the session holding it (so one rule holds for a single assignment and for
    lists). ValueError for a row in no session."""
    db = object_session(row)
    if db is None:
        raise ValueError("is_released needs an assignment loaded from or added to a session")
    db.flush()
    return db.scalar(select(Assignment.id).where(Assignment.id == row.id, released(now))) \
        is not None


def visible_assignment(db: DbSession, user: User, assignment_id: int
                       ) -> tuple[Assignment, CourseRole | None]:
    """The assignment and the user's role in its course; NotFound when the user is not in
    the course, or is a student and it is not released (exactly as for a missing id)."""
    row = db.get(Assignment, assignment_id)
    try:
        if row is None:
            raise NotFound("")
        _, role = visible_course(db, user, row.course_id)
        if not is_staff(user, role) and not is_released(row):
            raise NotFound("")
    except NotFound:
        raise NotFound(f"no assignment {assignment_id}") from None
    return row, role


def late_days(due_at: datetime | None, at: datetime) -> int:
    """Whole days (rounded up) ``at`` lies past ``due_at`` (the student's own due date:
    ``server.accounts.extensions.due_for``); 0 on time or with no due date."""
    if due_at is None or at <= due_at:
        return 0
    return math.ceil((at - due_at) / DAY)


def late_factor(row: Assignment, days: int) -> float:
    """What remains of a score submitted ``days`` late (1.0 on time)."""
    return 1.0 - min(row.late_penalty_cap, row.late_penalty_per_day * days)


def scores_visible(row: Assignment, now: datetime | None = None) -> bool:
    """Whether students see their hidden-test scores now."""
    now = now or utcnow()
    return row.scores_published and (row.due_at is None or row.due_at <= now)
