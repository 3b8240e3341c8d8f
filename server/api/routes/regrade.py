"""``POST /submissions/{id}/regrade``, ``POST /assignments/{id}/regrade`` and
``GET /jobs/{id}``: regrading as a job with progress (``server.accounts.regrade``).

A submission regrade is for the course's staff; an assignment regrade (which first re-reads
the assignment's folder: a rubric change takes effect) for its instructors and admins, like
editing it. A job is seen by the staff of its course; to anyone else it does not exist.
"""

from __future__ import annotations

from fastapi import APIRouter, status

from server.accounts.access import require_editor, visible_submission
from server.accounts.assignments import visible_assignment
from server.accounts.courses import is_staff
from server.accounts.regrade import job_progress, latest_submissions, regrade, reload_spec
from server.api.deps import CurrentUser, Db, ObjectId, State
from server.api.schemas import JobOut
from server.db.models import Job
from server.errors import Forbidden, NotFound

router = APIRouter(tags=["grading"])


def job_out(db, job: Job) -> JobOut:
    progress = job_progress(db, job)
    return JobOut(id=job.id, kind=job.kind, status=job.status.value,
                  assignment_id=job.assignment_id, submission_id=job.submission_id,
                  total=progress.total, done=progress.done, failed=progress.failed,
                  runs=(job.result or {}).get("runs", []), created_at=job.created_at,
                  finished_at=job.finished_at)


@router.post("/submissions/{submission_id}/regrade", response_model=JobOut,
             status_code=status.HTTP_202_ACCEPTED, responses={401: {}, 403: {}, 404: {}})
def post_submission_regrade(submission_id: ObjectId, user: CurrentUser, db: Db) -> JobOut:
    """Grade the submission again in every scenario (poll ``GET /jobs/{id}``); the new
    runs count, the old stay in its history."""
    sub, row, staff = visible_submission(db, user, submission_id)
    if not staff:
        raise Forbidden("only the course's instructors and TAs regrade submissions")
    return job_out(db, regrade(db, row, [sub], user, submission=sub, submission_id=sub.id))


@router.post("/assignments/{assignment_id}/regrade", response_model=JobOut,
             status_code=status.HTTP_202_ACCEPTED,
             responses={401: {}, 403: {}, 404: {}, 422: {}})
def post_assignment_regrade(assignment_id: ObjectId, user: CurrentUser, db: Db,
                            state: State) -> JobOut:
    """Re-read the assignment's folder (rubric, scenarios) and regrade every student's latest
    submission (poll ``GET /jobs/{id}``). 422 when the folder no longer validates."""
    row, role = visible_assignment(db, user, assignment_id)
    require_editor(user, role)
    changed = reload_spec(db, state.catalogue, state.settings.assignments_dir, row)
    return job_out(db, regrade(db, row, latest_submissions(db, row), user,
                               spec_changed=changed, spec_sha256=row.spec_sha256))


@router.get("/jobs/{job_id}", response_model=JobOut, responses={401: {}, 404: {}})
def get_job(job_id: ObjectId, user: CurrentUser, db: Db) -> JobOut:
    """A job's progress: ``done`` of ``total`` runs finished, ``failed`` of them could not
    grade; ``status`` ``done`` once all finished."""
    job = db.get(Job, job_id)
    try:
        if job is None or job.assignment_id is None:
            raise NotFound("")
        _, role = visible_assignment(db, user, job.assignment_id)
        if not is_staff(user, role):
            raise NotFound("")
    except NotFound:
        raise NotFound(f"no job {job_id}") from None
    return job_out(db, job)
