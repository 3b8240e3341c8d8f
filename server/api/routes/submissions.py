"""``POST|GET /assignments/{id}/submissions`` and ``GET /submissions/{id}``.

A submission is a multipart upload with the file in the field ``script``, or JSON
``{"script": "..."}``. It is checked (size, UTF-8, Python), versioned and its runs queued in
the request's one transaction, so a refused upload leaves no record. A student sees only
their own submissions; staff see every submission of their courses.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Request, status
from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.orm import object_session, selectinload
from starlette.datastructures import UploadFile

from server.accounts.access import visible_submission
from server.accounts.assignments import visible_assignment
from server.accounts.courses import is_staff
from server.accounts.scores import current_runs, run_score_visible, submission_score
from server.accounts.submissions import create_submission, decode_script
from server.api.deps import CurrentUser, Db, ObjectId, Page, State
from server.api.paging import paginate
from server.api.schemas import AdjustmentOut, RunSummary, ScriptIn, SubmissionOut
from server.api.schemas import Page as PageOut
from server.db.models import Adjustment, Assignment, Run, Submission, User
from server.errors import InvalidInput

router = APIRouter(tags=["submissions"])

SCRIPT_BODY = {"requestBody": {"required": True, "content": {
    "multipart/form-data": {"schema": {
        "type": "object", "required": ["script"],
        "properties": {"script": {"type": "string", "format": "binary"}}}},
    "application/json": {"schema": {
        "type": "object", "required": ["script"], "additionalProperties": False,
        "properties": {"script": {"type": "string"}}}}}}}


async def script_bytes(request: Request) -> bytes:
    """The uploaded script's bytes, from a multipart field ``script`` or JSON."""
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if kind == "multipart/form-data":
        form = await request.form()
        part = form.get("script")
        if isinstance(part, UploadFile):
            return await part.read()
        if isinstance(part, str):
            return part.encode()
        raise InvalidInput("send the script as the multipart file field 'script'")
    if kind == "application/json":
        try:
            return ScriptIn.model_validate_json(await request.body()).script.encode()
        except ValidationError as exc:
            raise InvalidInput('send JSON {"script": "<the script text>"}',
                               exc.errors(include_url=False, include_context=False)) from None
    raise InvalidInput("send the script as multipart/form-data (file field 'script') or "
                       'application/json {"script": "..."}')


ScriptBytes = Annotated[bytes, Depends(script_bytes)]


@router.post("/assignments/{assignment_id}/submissions", response_model=SubmissionOut,
             status_code=status.HTTP_201_CREATED, openapi_extra=SCRIPT_BODY,
             responses={401: {}, 404: {}, 413: {}, 422: {}, 429: {}})
def post_submission(assignment_id: ObjectId, data: ScriptBytes, user: CurrentUser, db: Db,
                    state: State) -> SubmissionOut:
    """Submit a script: it is graded in every scenario (poll ``GET /submissions/{id}``).
    429 ``limit_reached`` when the submission limit is used up."""
    row, role = visible_assignment(db, user, assignment_id)
    script = decode_script(data, state.settings.max_script_bytes)
    sub = create_submission(db, row, user, script)
    return submission_out(row, sub, is_staff(user, role))


@router.get("/assignments/{assignment_id}/submissions", response_model=PageOut[SubmissionOut],
            responses={401: {}, 404: {}})
def get_submissions(assignment_id: ObjectId, user: CurrentUser, db: Db,
                    page: Page) -> PageOut[SubmissionOut]:
    """Your submissions of the assignment, newest first."""
    row, role = visible_assignment(db, user, assignment_id)
    query = (select(Submission)
             .where(Submission.assignment_id == row.id, Submission.user_id == user.id)
             .options(selectinload(Submission.runs), selectinload(Submission.adjustments))
             .order_by(Submission.version.desc()))
    staff = is_staff(user, role)
    return paginate(db, query, page, lambda sub: submission_out(row, sub, staff))


@router.get("/submissions/{submission_id}", response_model=SubmissionOut,
            responses={401: {}, 404: {}})
def get_submission(submission_id: ObjectId, user: CurrentUser, db: Db) -> SubmissionOut:
    """A submission with its runs and, once every run finished, its score."""
    sub, row, staff = visible_submission(db, user, submission_id)
    return submission_out(row, sub, staff)


def submission_out(row: Assignment, sub: Submission, staff: bool) -> SubmissionOut:
    """The submission as ``staff`` or its student sees it: the counted runs, the earlier
    ones as history, and the adjustments once the score shows (always to staff)."""
    score = submission_score(row, sub, staff)
    current = current_runs(sub)
    history = sorted(set(sub.runs) - set(current), key=lambda r: r.id)
    adjustments = None
    if staff or score.score is not None:
        adjustments = [adjustment_out(a) for a in sorted(sub.adjustments, key=lambda a: a.id)]
    return SubmissionOut(id=sub.id, assignment_id=sub.assignment_id, user_id=sub.user_id,
                         version=sub.version, sha256=sub.sha256, submitted_at=sub.submitted_at,
                         late=sub.late, late_days=sub.late_days, kind=sub.kind.value,
                         status=score.status,
                         score=score.score, raw_score=score.raw, max_score=row.max_score,
                         runs=[_summary(row, staff, r) for r in current],
                         history=[_summary(row, staff, r) for r in history],
                         adjustments=adjustments)


def _summary(row: Assignment, staff: bool, r: Run) -> RunSummary:
    return RunSummary(id=r.id, scenario=r.scenario, visibility=r.visibility.value,
                      status=r.status.value,
                      score=r.score if run_score_visible(row, staff, r) else None,
                      max_score=r.max_score)


def adjustment_out(a: Adjustment) -> AdjustmentOut:
    db = object_session(a)
    author = db.get(User, a.author_id) if db is not None and a.author_id else None
    return AdjustmentOut(id=a.id, submission_id=a.submission_id, points=a.points,
                         comment=a.comment, author_id=a.author_id,
                         author=author.username if author else None, created_at=a.created_at)
