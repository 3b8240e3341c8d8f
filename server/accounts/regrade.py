"""Regrading: queue a new batch of runs for submissions, as a job with progress.

- One submission, or every student's *latest* submission of an assignment (students
  enrolled as such: staff submissions are left out). Before an
  assignment regrade its stored spec is re-read from its folder (a rubric or scenario
  change takes effect: the in-memory catalogue the workers grade from gets the new folder,
  and the spec, its SHA-256 and the max score of every course's assignment made from that
  folder follow it, except the courses that edited their spec in the editor
  (``server.assignments.overrides``: their edit stays); only the asked assignment's
  submissions are regraded).
- Each submission gets a new batch of runs (one per scenario, ``queue_runs``); that batch is
  the one its score counts (``server.accounts.scores.current_runs``). Older runs stay as
  history; the ones still queued are cancelled (nobody waits for them). Running ones finish
  and are kept, uncounted.
- The job (``jobs`` row, kind ``regrade``) lists its run ids in ``result["runs"]``;
  :func:`job_progress` counts them: ``total`` runs, ``done`` finished (any final status),
  ``failed`` those that could not grade. It is brought up to date whenever it is read.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sqlalchemy import exists, func, select, update
from sqlalchemy.orm import Session as DbSession

from server.accounts import audit
from server.accounts.assignments import spec_document
from server.accounts.scores import FINISHED
from server.accounts.submissions import queue_runs
from server.db.base import utcnow
from server.db.models import (
    Assignment,
    CourseRole,
    Enrolment,
    Job,
    JobStatus,
    Run,
    RunStatus,
    SpecOverride,
    Submission,
    SubmissionKind,
    User,
)
from server.errors import InvalidInput
from server.grading.loader import AssignmentFileError, Catalogue, load_assignment

KIND = "regrade"
SUPERSEDED = "replaced by a regrade before it started"


@dataclass(frozen=True)
class Progress:
    total: int
    done: int
    failed: int


def reload_spec(db: DbSession, catalogue: Catalogue, assignments_dir: Path,
                row: Assignment) -> bool:
    """Re-read ``row``'s folder into the catalogue and the rows made from it; returns
    whether ``row``'s spec changed (never while ``row`` has an edit of its own). InvalidInput
    listing the file's problems (line by line) when it no longer validates — everything is
    then kept as it was."""
    known = catalogue.assignments.get(row.slug)
    folder = known.folder if known else assignments_dir / row.slug
    try:
        loaded = load_assignment(folder)
    except AssignmentFileError as exc:
        raise InvalidInput(f"the assignment folder {row.slug!r} does not validate, so "
                           "nothing was regraded; fix it first",
                           [str(p) for p in exc.problems]) from None
    catalogue.assignments[row.slug] = loaded
    doc, sha = spec_document(loaded)
    before = row.spec_sha256
    edited = exists().where(SpecOverride.assignment_id == Assignment.id,
                            SpecOverride.sha256 == Assignment.spec_sha256)
    for same in db.scalars(select(Assignment).where(Assignment.slug == row.slug,
                                                    Assignment.spec_sha256 != sha, ~edited)):
        same.spec, same.spec_sha256, same.max_score = doc, sha, loaded.spec.max_points
    db.flush()
    return row.spec_sha256 != before


def latest_submissions(db: DbSession, row: Assignment) -> list[Submission]:
    """Each student's newest graded submission of ``row``, by user id: only users enrolled as
    students of its course (what staff submit to try an assignment is neither regraded with
    the class nor compared with it; a live submission is practice, never regraded)."""
    newest = (select(Submission.user_id, func.max(Submission.version).label("v"))
              .where(Submission.assignment_id == row.id,
                     Submission.kind == SubmissionKind.GRADED)
              .group_by(Submission.user_id).subquery())
    return list(db.scalars(select(Submission).join(
        newest, (Submission.user_id == newest.c.user_id) & (Submission.version == newest.c.v))
        .join(Enrolment, (Enrolment.user_id == Submission.user_id)
              & (Enrolment.course_id == row.course_id))
        .where(Submission.assignment_id == row.id, Enrolment.role == CourseRole.STUDENT)
        .order_by(Submission.user_id)))


def regrade(db: DbSession, row: Assignment, subs: list[Submission], actor: User,
            submission: Submission | None = None, **detail: object) -> Job:
    """Cancel the queued runs of ``subs``, queue a new batch for each, and return the job
    (of one ``submission``, or of the assignment; audit-logged with ``detail``)."""
    ids = [s.id for s in subs]
    if ids:
        db.execute(update(Run).where(Run.submission_id.in_(ids), Run.status == RunStatus.QUEUED)
                   .values(status=RunStatus.CANCELLED, failure_reason=SUPERSEDED,
                           finished_at=utcnow()).execution_options(synchronize_session=False))
    runs = [r.id for s in subs for r in queue_runs(db, row, s)]
    job = Job(kind=KIND, assignment_id=row.id,
              submission_id=submission.id if submission else None,
              requested_by_id=actor.id, status=JobStatus.RUNNING if runs else JobStatus.DONE,
              total=len(runs), result={"runs": runs, "submissions": ids},
              finished_at=None if runs else utcnow())
    db.add(job)
    db.flush()
    audit.record(db, actor, "regrade", target_type="job", target_id=job.id,
                 course_id=row.course_id, assignment_id=row.id, runs=len(runs), **detail)
    return job


def job_progress(db: DbSession, job: Job) -> Progress:
    """Count the job's runs by status and bring the job row up to date (``done``, and
    ``status`` ``done`` with ``finished_at`` once every run finished)."""
    run_ids = (job.result or {}).get("runs", [])
    statuses = list(db.scalars(select(Run.status).where(Run.id.in_(run_ids)))) if run_ids \
        else []
    done = sum(s in FINISHED for s in statuses)
    failed = sum(s == RunStatus.FAILED for s in statuses)
    job.done = done
    if done == job.total and job.status != JobStatus.DONE:
        job.status, job.finished_at = JobStatus.DONE, utcnow()
    return Progress(job.total, done, failed)
