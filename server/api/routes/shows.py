"""``/shows``: the show builder's shows of the current user (``server.shows``).

``GET|POST /shows``, ``GET|PUT|DELETE /shows/{id}``: the builder document
(:class:`server.shows.spec.ShowIn`); every step must name one of your formations, with no
more points than the first (the show flies the first formation's drone count).
``POST /shows/{id}/plan`` (202) plans it as a background job; ``GET /shows/{id}/plan`` is the
latest job: ``queued``, ``running``, ``done`` (with the report) or ``failed`` (with the
planner's message). Once done: ``GET /shows/{id}/files/{name}`` for ``show.py`` (a runnable
client_api script), ``plan.json``, ``skybrush.zip``, ``report.json``, ``recording.npz`` and
``preview.json`` (what the 3D preview plays). ``POST /shows/{id}/submit`` hands the show's
script to an assignment that accepts shows (``accepts: [..., show]`` in its YAML) as a
submission. Someone else's show answers 404.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from fastapi import APIRouter, BackgroundTasks, Response, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession

from server.accounts.assignments import visible_assignment
from server.accounts.courses import is_staff
from server.accounts.submissions import create_submission
from server.api.deps import CurrentUser, Db, ObjectId, Page, State
from server.api.paging import paginate
from server.api.routes.submissions import submission_out
from server.api.schemas import Page as PageOut
from server.api.schemas import SubmissionOut
from server.db.models import Formation, Job, JobStatus, Show, User
from server.errors import InvalidInput, NotFound
from server.shows import jobs
from server.shows.library import BUILDER, own_show
from server.shows.planning import OUTPUTS
from server.shows.spec import FORMAT, VERSION, ShowIn

router = APIRouter(prefix="/shows", tags=["shows"])


class ShowSummary(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    name: str
    n_drones: int
    created_at: datetime


class ShowOut(ShowSummary):
    spec: ShowIn


class PlanOut(BaseModel):
    job_id: int
    status: str = Field(description="queued, running, done or failed")
    error: str | None = Field(description="why it failed (the planner's message)")
    report: dict[str, Any] | None = Field(description="the planned flight's report (done)")
    duration_s: float | None
    n_drones: int | None
    transitions: list[dict[str, Any]] = Field(description="how each move was planned")
    formation_times_s: list[float]
    files: list[str] = Field(description="names GET /shows/{id}/files/{name} serves (done)")
    created_at: datetime
    finished_at: datetime | None


class SubmitIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    assignment_id: int = Field(ge=1, le=2**31 - 1)


def _checked(db: DbSession, user: User, spec: ShowIn) -> int:
    """The show's drone count; 422 naming the step whose formation is not yours or too big."""
    counts = []
    for k, step in enumerate(spec.steps):
        row = db.get(Formation, step.formation_id)
        where = ("body", "steps", k, "formation_id")
        if row is None or row.owner_id != user.id:
            raise RequestValidationError([{"loc": where, "type": "value_error",
                                           "msg": f"no formation {step.formation_id} of yours"}])
        if counts and row.n_points > counts[0]:
            raise RequestValidationError([{"loc": where, "type": "value_error", "msg": (
                f"formation {row.name!r} has {row.n_points} points, more than the "
                f"{counts[0]} drones of the first formation")}])
        counts.append(row.n_points)
    return counts[0]


def _out(row: Show) -> ShowOut:
    return ShowOut(id=row.id, name=row.name, n_drones=row.n_drones, created_at=row.created_at,
                   spec=ShowIn.model_validate(row.data["spec"]))


@router.get("", response_model=PageOut[ShowSummary], responses={401: {}})
def get_shows(user: CurrentUser, db: Db, page: Page) -> PageOut[ShowSummary]:
    """Your shows, newest first."""
    query = (select(Show).where(Show.owner_id == user.id, Show.kind == BUILDER)
             .order_by(Show.id.desc()))
    return paginate(db, query, page, ShowSummary.model_validate)


@router.post("", response_model=ShowOut, status_code=status.HTTP_201_CREATED,
             responses={401: {}, 422: {}})
def post_show(body: ShowIn, user: CurrentUser, db: Db) -> ShowOut:
    """Store a show (plan it with ``POST /shows/{id}/plan``)."""
    row = Show(owner_id=user.id, name=body.name.strip() or body.name, kind=BUILDER,
               n_drones=_checked(db, user, body),
               data={"format": FORMAT, "version": VERSION, "spec": body.model_dump(mode="json"),
                     "job_id": None})
    db.add(row)
    db.flush()
    return _out(row)


@router.get("/{show_id}", response_model=ShowOut, responses={401: {}, 404: {}})
def get_show(show_id: ObjectId, user: CurrentUser, db: Db) -> ShowOut:
    return _out(own_show(db, user, show_id))


@router.put("/{show_id}", response_model=ShowOut, responses={401: {}, 404: {}, 422: {}})
def put_show(show_id: ObjectId, body: ShowIn, user: CurrentUser, db: Db) -> ShowOut:
    """Replace the show's document (its last plan stays readable until you plan again)."""
    row = own_show(db, user, show_id)
    row.n_drones = _checked(db, user, body)
    row.name = body.name.strip() or body.name
    row.data = {**row.data, "spec": body.model_dump(mode="json")}
    db.flush()
    return _out(row)


@router.delete("/{show_id}", status_code=status.HTTP_204_NO_CONTENT,
               responses={401: {}, 404: {}})
def delete_show(show_id: ObjectId, user: CurrentUser, db: Db) -> Response:
    db.delete(own_show(db, user, show_id))
    return Response(status_code=status.HTTP_204_NO_CONTENT)


def _plan_out(job: Job) -> PlanOut:
    result = job.result or {}
    done = job.status == JobStatus.DONE
    return PlanOut(job_id=job.id, status=job.status.value, error=job.error,
                   report=result.get("report"), duration_s=result.get("duration_s"),
                   n_drones=result.get("n_drones"), transitions=result.get("transitions", []),
                   formation_times_s=result.get("formation_times_s", []),
                   files=list(OUTPUTS) if done else [], created_at=job.created_at,
                   finished_at=job.finished_at)


def _latest_job(db: DbSession, row: Show) -> Job | None:
    job_id = row.data.get("job_id")
    job = db.get(Job, job_id) if job_id else None
    return jobs.refresh(job) if job is not None and job.kind == jobs.KIND else None


@router.post("/{show_id}/plan", response_model=PlanOut, status_code=status.HTTP_202_ACCEPTED,
             responses={401: {}, 404: {}})
def post_plan(show_id: ObjectId, user: CurrentUser, db: Db, state: State,
              background: BackgroundTasks) -> PlanOut:
    """Plan the show on the server (poll ``GET /shows/{id}/plan``)."""
    job = jobs.request(db, user, own_show(db, user, show_id))
    background.add_task(jobs.start, state, job.id)
    return _plan_out(job)


@router.get("/{show_id}/plan", response_model=PlanOut, responses={401: {}, 404: {}})
def get_plan(show_id: ObjectId, user: CurrentUser, db: Db) -> PlanOut:
    """The show's latest plan: its status, and once done its report and files."""
    job = _latest_job(db, own_show(db, user, show_id))
    if job is None:
        raise NotFound(f"show {show_id} has not been planned yet (POST /shows/{show_id}/plan)")
    return _plan_out(job)


def _planned_folder(db: DbSession, user: User, show_id: int) -> tuple[Show, str]:
    row = own_show(db, user, show_id)
    job = _latest_job(db, row)
    if job is None or job.status != JobStatus.DONE:
        state = "has not been planned" if job is None else f"plan is {job.status.value}"
        raise NotFound(f"show {show_id} {state}: plan it first (POST /shows/{show_id}/plan)")
    return row, job.result["folder"]


@router.get("/{show_id}/files/{name}", response_class=FileResponse,
            responses={200: {"content": {m: {} for m in set(OUTPUTS.values())}}, 401: {},
                       404: {}, 422: {}})
def get_file(show_id: ObjectId, name: Literal[tuple(OUTPUTS)],  # type: ignore[valid-type]
             user: CurrentUser, db: Db, state: State) -> FileResponse:
    """A file of the show's latest done plan."""
    row, folder = _planned_folder(db, user, show_id)
    stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in row.name)[:60] or "show"
    return FileResponse(state.settings.data_dir / folder / name, media_type=OUTPUTS[name],
                        filename=f"{stem}_{name}")


@router.post("/{show_id}/submit", response_model=SubmissionOut,
             status_code=status.HTTP_201_CREATED, responses={401: {}, 404: {}, 422: {}, 429: {}})
def post_submit(show_id: ObjectId, body: SubmitIn, user: CurrentUser, db: Db,
                state: State) -> SubmissionOut:
    """Submit the show's planned script to an assignment that accepts shows; it is graded as
    any submission (poll ``GET /submissions/{id}``)."""
    row, folder = _planned_folder(db, user, show_id)
    assignment, role = visible_assignment(db, user, body.assignment_id)
    accepts = assignment.spec.get("accepts", ["script"])
    if "show" not in accepts:
        raise InvalidInput(f"{assignment.title!r} takes scripts, not shows (accepts: "
                           f"{', '.join(accepts)}); submit a script to it instead")
    drones = assignment.spec["drones"]
    if drones != row.n_drones:
        raise InvalidInput(f"{assignment.title!r} flies {drones} drones and your show "
                           f"{row.n_drones}; make formations of {drones} points")
    script = (state.settings.data_dir / folder / "show.py").read_text()
    sub = create_submission(db, assignment, user, script)
    return submission_out(assignment, sub, is_staff(user, role))
