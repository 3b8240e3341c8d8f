"""Submissions: a student's script for an assignment, checked, versioned and queued.

A script is at most ``max_script_bytes`` of UTF-8 Python that compiles; it is stored with
its SHA-256 and the next version number of that student and assignment, flagged late with
its late days, and queues one run per scenario of the assignment (telling the job queue, if
there is one: ``server.grading.dispatch``), all in the caller's transaction (a refused upload
leaves no record). The submission limit counts the student's submissions of the assignment,
within the last ``submission_period_s`` when that is set; live submissions (a kept live
session's flight, ``server.sessions.keep``) are practice and do not count against it, but
take version numbers from the same sequence (versions are unique per student and assignment).
"""

from __future__ import annotations

import ast
import hashlib
from datetime import datetime, timedelta

from sqlalchemy import func, select
from sqlalchemy.orm import Session as DbSession

from server.accounts.assignments import late_days
from server.accounts.extensions import due_for
from server.db.base import utcnow
from server.db.models import (
    Assignment,
    Run,
    ScenarioVisibility,
    Submission,
    SubmissionKind,
    User,
)
from server.errors import InvalidInput, LimitReached, TooLarge
from server.grading.dispatch import runs_queued


def decode_script(data: bytes, max_bytes: int) -> str:
    """The script's text; TooLarge above ``max_bytes``, InvalidInput for bytes that are not
    UTF-8 or text that is not Python (with the line of the syntax error)."""
    if len(data) > max_bytes:
        raise TooLarge(f"the script has {len(data)} bytes; at most {max_bytes} are accepted",
                       {"max_bytes": max_bytes})
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InvalidInput(f"the script is not UTF-8 text (byte {exc.start} cannot be read); "
                           "save it as UTF-8") from None
    if not text.strip():
        raise InvalidInput("the script is empty")
    try:
        ast.parse(text, filename="script.py")
    except SyntaxError as exc:
        raise InvalidInput(f"the script is not valid Python: line {exc.lineno}: {exc.msg}",
                           {"line": exc.lineno}) from None
    return text


def counted_submissions(row: Assignment, user: User) -> tuple[list, datetime | None]:
    """The filter of the submissions the limit counts (the user's graded ones of ``row``,
    within the period if there is one), and the period's start (None: no period)."""
    where = [Submission.assignment_id == row.id, Submission.user_id == user.id,
             Submission.kind == SubmissionKind.GRADED]
    since = None
    if row.submission_period_s is not None:
        since = utcnow() - timedelta(seconds=row.submission_period_s)
        where.append(Submission.submitted_at > since)
    return where, since


def check_limit(db: DbSession, row: Assignment, user: User) -> None:
    """LimitReached when the student has used up the assignment's graded submissions (detail:
    the limit, and when the next one frees with a period). Live submissions do not count."""
    if row.submission_limit is None:
        return
    where, since = counted_submissions(row, user)
    used = db.scalar(select(func.count()).select_from(Submission).where(*where)) or 0
    if used < row.submission_limit:
        return
    detail: dict[str, object] = {"limit": row.submission_limit, "used": used}
    if since is None:
        raise LimitReached(f"you have used all {row.submission_limit} submissions of this "
                           "assignment", detail)
    oldest = db.scalar(select(func.min(Submission.submitted_at)).where(*where))
    assert oldest is not None
    frees = oldest + timedelta(seconds=row.submission_period_s or 0)
    detail["retry_at"] = frees.isoformat()
    raise LimitReached(f"you have used all {row.submission_limit} submissions of this "
                       f"assignment for now; the next is possible at {frees:%Y-%m-%d %H:%M} UTC",
                       detail)


def create_submission(db: DbSession, row: Assignment, user: User, script: str) -> Submission:
    """Store ``script`` as the user's next version and queue a run per scenario."""
    check_limit(db, row, user)
    version = next_version(db, row, user)
    now = utcnow()
    days = late_days(due_for(db, row, user.id), now)
    sub = Submission(assignment_id=row.id, user_id=user.id, version=version, script=script,
                     sha256=hashlib.sha256(script.encode()).hexdigest(), submitted_at=now,
                     late=days > 0, late_days=days)
    db.add(sub)
    db.flush()
    queue_runs(db, row, sub)
    return sub


def next_version(db: DbSession, row: Assignment, user: User) -> int:
    """The user's next version number for ``row`` (1 + the highest of either kind)."""
    return 1 + (db.scalar(select(func.max(Submission.version)).where(
        Submission.assignment_id == row.id, Submission.user_id == user.id)) or 0)


def queue_runs(db: DbSession, row: Assignment, sub: Submission) -> list[Run]:
    """Queue one run per scenario of ``row``'s stored spec for ``sub``, as one batch (one
    ``queued_at``: the batch that counts, ``server.accounts.scores.current_runs``)."""
    now = utcnow()
    runs = [Run(submission_id=sub.id, scenario=scenario["name"],
                visibility=ScenarioVisibility(scenario["kind"]), queued_at=now,
                spec_sha256=row.spec_sha256) for scenario in row.spec["scenarios"]]
    db.add_all(runs)
    db.flush()
    runs_queued(db, [r.id for r in runs])
    db.expire(sub, ["runs"])
    return runs
