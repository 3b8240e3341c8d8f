"""The staff side of grading: ``GET /runs/{id}/staff`` (a run with its submission's score
kept apart — automatic, late penalty, each manual adjustment with who and when — and the
forms to comment, adjust, publish the scores and regrade), ``POST /runs/{id}/staff/adjustments``,
``POST /assignments/{id}/publish``, ``POST /submissions/{id}/regrade``,
``POST /assignments/{id}/regrade`` and the regrade job's progress page ``GET /jobs/{id}``
(``GET /jobs/{id}/progress``: the progress bar alone, which the page polls).

A comment is an adjustment of 0 points (the comment is required either way: the student
sees it beside the score). Publishing scores and regrading a whole assignment are for its
instructors and admins (403 for a TA); the rest for all its staff. Everyone else: 404.
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from sqlalchemy import select

from server.accounts.access import require_editor, visible_submission
from server.accounts.adjustments import add_adjustment
from server.accounts.regrade import job_progress, latest_submissions, regrade, reload_spec
from server.accounts.scores import current_runs, submission_score
from server.accounts.staff_actions import edit_assignment
from server.api.deps import Db, ObjectId, State
from server.db.models import Job, JobStatus, Submission, User
from server.errors import InvalidInput, NotFound
from server.pages.flash import flash
from server.pages.forms import FormErrors, text_field
from server.pages.session import CheckedForm, PageUser
from server.pages.staff_access import may_edit, staff_assignment, staff_run
from server.pages.staff_forms import number_field
from server.pages.templating import render

router = APIRouter()
#: How often the job page asks for its progress, ms.
POLL_MS = 1000
MAX_COMMENT = 2000


def run_context(db, user: User, run_id: int, errors: FormErrors | None = None,  # noqa: ANN001
                values: dict | None = None) -> dict:
    run, row = staff_run(db, user, run_id)
    sub = run.submission
    student = db.get(User, sub.user_id)
    authors = dict(db.execute(select(User.id, User.username).where(
        User.id.in_({a.author_id for a in sub.adjustments if a.author_id}))).all())
    _, role = staff_assignment(db, user, row.id)
    score = submission_score(row, sub, staff=True)
    adjusted = sum(a.points for a in sub.adjustments)
    return dict(nav="course", run=run, row=row, sub=sub, student=student, score=score,
                adjusted=adjusted, late_points=0.0 if score.score is None
                else score.raw - (score.score - adjusted), runs=current_runs(sub),
                adjustments=[(a, authors.get(a.author_id, "(deleted user)"))
                             for a in sorted(sub.adjustments, key=lambda a: a.created_at)],
                editable=may_edit(user, role), errors=errors or FormErrors(),
                values=values or {}, max_comment=MAX_COMMENT)


@router.get("/runs/{run_id}/staff", response_class=HTMLResponse)
def staff_run_page(run_id: ObjectId, request: Request, db: Db, user: PageUser) -> HTMLResponse:
    return render(request, "staff/run.html", **run_context(db, user, run_id))


@router.post("/runs/{run_id}/staff/adjustments", response_model=None)
def post_adjustment(run_id: ObjectId, request: Request, db: Db, user: PageUser,
                    form: CheckedForm) -> Response:
    run, row = staff_run(db, user, run_id)
    errors = FormErrors()
    bound = max(row.max_score, 1.0)
    points = number_field(form, "points", errors, low=-bound, high=bound, empty=0.0)
    comment = text_field(form, "comment", errors, "say why: the student reads it beside the "
                         "score", max_length=MAX_COMMENT)
    if not errors and points is not None:
        add_adjustment(db, row, run.submission, user, points, comment)
        response = RedirectResponse(f"/runs/{run.id}/staff#adjustments", status_code=303)
        flash(request, response, "success", "Comment added." if points == 0 else
              f"Adjustment of {points:+g} points added.")
        return response
    values = {k: form.get(k) for k in ("points", "comment")}
    return render(request, "staff/run.html", status=422,
                  **run_context(db, user, run_id, errors, values))


def _back(form, fallback: str) -> str:  # noqa: ANN001
    """Where a form returns to: its ``back`` field when it is a path of this site."""
    back = form.get("back")
    ok = isinstance(back, str) and back.startswith("/") and not back.startswith("//")
    return back if ok else fallback


@router.post("/assignments/{assignment_id}/publish")
def publish_scores(assignment_id: ObjectId, request: Request, db: Db, user: PageUser,
                   form: CheckedForm) -> RedirectResponse:
    row, role = staff_assignment(db, user, assignment_id)
    require_editor(user, role)
    publish = form.get("publish") == "1"
    edit_assignment(db, row, {"scores_published": publish}, user)
    response = RedirectResponse(_back(form, f"/assignments/{row.id}/edit"), status_code=303)
    flash(request, response, "success", f"Scores of {row.title} are " + (
        "published: students see their hidden test scores once the due date has passed."
        if publish else "hidden from students again."))
    return response


@router.post("/submissions/{submission_id}/regrade")
def regrade_submission(submission_id: ObjectId, request: Request, db: Db, user: PageUser,
                       form: CheckedForm) -> RedirectResponse:
    sub, row, staff = visible_submission(db, user, submission_id)
    if not staff:
        raise NotFound(f"no submission {submission_id}")
    job = regrade(db, row, [sub], user, submission=sub, submission_id=sub.id)
    return RedirectResponse(f"/jobs/{job.id}", status_code=303)


@router.post("/assignments/{assignment_id}/regrade")
def regrade_assignment(assignment_id: ObjectId, request: Request, state: State, db: Db,
                       user: PageUser, form: CheckedForm) -> RedirectResponse:
    """Re-read the folder and regrade every student's latest submission; a folder that no
    longer validates changes nothing and its problems are shown on the editor."""
    row, role = staff_assignment(db, user, assignment_id)
    require_editor(user, role)
    try:
        changed = reload_spec(db, state.catalogue, state.settings.assignments_dir, row)
    except InvalidInput as exc:
        response = RedirectResponse(f"/assignments/{row.id}/edit", status_code=303)
        flash(request, response, "error", f"{exc.message}: " + "; ".join(exc.detail or []))
        return response
    job = regrade(db, row, latest_submissions(db, row), user, spec_changed=changed,
                  spec_sha256=row.spec_sha256)
    return RedirectResponse(f"/jobs/{job.id}", status_code=303)


def job_context(db, user: User, job_id: int) -> dict:  # noqa: ANN001
    job = db.get(Job, job_id)
    try:
        if job is None or job.assignment_id is None:
            raise NotFound("")
        row, _ = staff_assignment(db, user, job.assignment_id)
    except NotFound:
        raise NotFound(f"no job {job_id}") from None
    progress = job_progress(db, job)
    sub = db.get(Submission, job.submission_id) if job.submission_id else None
    return dict(nav="course", job=job, row=row, progress=progress, sub=sub,
                finished=job.status == JobStatus.DONE, poll_ms=POLL_MS,
                percent=100 if not progress.total else round(100 * progress.done
                                                             / progress.total))


@router.get("/jobs/{job_id}", response_class=HTMLResponse)
def job_page(job_id: ObjectId, request: Request, db: Db, user: PageUser) -> HTMLResponse:
    return render(request, "staff/job.html", **job_context(db, user, job_id))


@router.get("/jobs/{job_id}/progress", response_class=HTMLResponse)
def job_fragment(job_id: ObjectId, request: Request, db: Db, user: PageUser) -> HTMLResponse:
    response = render(request, "staff/_job_progress.html", **job_context(db, user, job_id))
    response.headers["Cache-Control"] = "no-store"
    return response
