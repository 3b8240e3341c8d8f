"""``GET /runs/{id}``, ``GET /runs/{id}/recording``, ``/report`` and ``/output``.

A run is one scenario of one submission. Its owner and the course's staff see it (anyone
else: 404). A student sees a hidden ``test`` run's status, and its score once scores are
published after the due date, but never its criteria, report, output or recording (403).
"""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import FileResponse
from sqlalchemy.orm import Session as DbSession

from server.accounts.access import visible_run
from server.accounts.scores import hidden_from, run_score_visible
from server.api.deps import CurrentUser, Db, ObjectId, State
from server.api.schemas import RunOut
from server.db.models import User
from server.errors import Forbidden, NotFound

router = APIRouter(prefix="/runs", tags=["runs"])
#: Artefact name -> (media type, download name).
ARTEFACTS = {"recording": ("application/octet-stream", "recording.npz"),
             "report": ("application/json", "report.json"),
             "output": ("text/plain; charset=utf-8", "output.txt")}


@router.get("/{run_id}", response_model=RunOut, responses={401: {}, 404: {}})
def get_run(run_id: ObjectId, user: CurrentUser, db: Db) -> RunOut:
    """Status, score, criteria, the report, the target formation's check and why it failed
    (hidden runs: status only)."""
    run, row, staff = visible_run(db, user, run_id)
    hidden = hidden_from(staff, run)
    show_score = run_score_visible(row, staff, run)
    return RunOut(id=run.id, submission_id=run.submission_id, scenario=run.scenario,
                  visibility=run.visibility.value, status=run.status.value,
                  attempts=run.attempts, queued_at=run.queued_at, started_at=run.started_at,
                  finished_at=run.finished_at, score=run.score if show_score else None,
                  max_score=run.max_score, criteria=None if hidden else run.criteria,
                  report=None if hidden else run.report,
                  target=None if hidden else run.target,
                  failure_reason=None if hidden else run.failure_reason, hidden=hidden)


def _artefact(state, db: DbSession, user: User, run_id: int, name: str) -> FileResponse:
    run, _, staff = visible_run(db, user, run_id)
    if hidden_from(staff, run):
        raise Forbidden(f"the {name} of a hidden test scenario is not shown to students")
    path = (run.artefacts or {}).get(name)
    if path is None:
        raise NotFound(f"run {run_id} has no {name} (status {run.status.value})")
    media, filename = ARTEFACTS[name]
    if not (state.settings.data_dir / path).is_file():  # graded where the folder is not ours
        raise NotFound(f"run {run_id}'s {name} is not in the server's data folder (graded by "
                       f"{run.worker or 'an unknown worker'}; the server and its workers "
                       "must share SHOWLAB_DATA_DIR, see docs/workers.md)")
    return FileResponse(state.settings.data_dir / path, media_type=media,
                        filename=f"run{run.id}_{filename}")


@router.get("/{run_id}/recording", response_class=FileResponse,
            responses={200: {"content": {"application/octet-stream": {}}}, 401: {}, 403: {},
                       404: {}})
def get_recording(run_id: ObjectId, user: CurrentUser, db: Db, state: State) -> FileResponse:
    """The flown show (``recording.npz``: ``showlab view`` plays it)."""
    return _artefact(state, db, user, run_id, "recording")


@router.get("/{run_id}/report", response_class=FileResponse,
            responses={200: {"content": {"application/json": {}}}, 401: {}, 403: {}, 404: {}})
def get_report(run_id: ObjectId, user: CurrentUser, db: Db, state: State) -> FileResponse:
    """The show's report (``planner.report`` JSON)."""
    return _artefact(state, db, user, run_id, "report")


@router.get("/{run_id}/output", response_class=FileResponse,
            responses={200: {"content": {"text/plain": {}}}, 401: {}, 403: {}, 404: {}})
def get_output(run_id: ObjectId, user: CurrentUser, db: Db, state: State) -> FileResponse:
    """What the script printed (stdout, then stderr; capped by the sandbox)."""
    return _artefact(state, db, user, run_id, "output")
