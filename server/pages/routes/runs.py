"""``GET /runs/{id}`` (status, then the result), ``GET /runs/{id}/fragment`` (the status and
result section alone, which the page polls while the run is queued or running),
``/runs/{id}/show.viser`` (the 3D scene), ``/runs/{id}/skybrush.zip`` and
``GET /viewer/client`` (the viser client the playback frame loads).

A student sees their own runs; anyone else's answers 404 as if it did not exist. A hidden
``test`` run shows its status, and its score once published, nothing else (its files: 403).
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, HTMLResponse
from sqlalchemy.orm import Session as DbSession

from planner.recording import Recording
from server.accounts.access import visible_run
from server.accounts.scores import FINISHED, current_runs, hidden_from, run_score_visible
from server.api.deps import Db, ObjectId, State
from server.api.state import ServerState
from server.db.models import Run, User
from server.errors import Forbidden, NotFound
from server.grading.downloads import SKYBRUSH_FILE, write_downloads
from server.pages import run_view
from server.pages.playback import client_file, scene_file
from server.pages.session import PageUser
from server.pages.templating import render

router = APIRouter()
#: How often the page asks for news of a queued or running run, ms.
POLL_MS = 1000


def run_context(state: ServerState, db: DbSession, user: User, run_id: int) -> dict:
    run, row, staff = visible_run(db, user, run_id)
    hidden = hidden_from(staff, run)
    finished = run.status in FINISHED
    ctx = dict(nav="assignments", run=run, row=row, staff=staff, hidden=hidden,
               finished=finished, poll_ms=POLL_MS,
               score_visible=run_score_visible(row, staff, run),
               siblings=current_runs(run.submission), version=run.submission.version,
               report=None)
    if finished and not hidden and run.report is not None:
        report = run.report
        recording = (run.artefacts or {}).get("recording")
        lengths = run_view.path_lengths(state.settings.data_dir / recording) \
            if recording else None
        ctx.update(report=report, figures=run_view.headline(report, run.target),
                   charts=run_view.charts(report, lengths), hotspots=report["hotspots"][:50])
    if finished and not hidden:
        output = (run.artefacts or {}).get("output")
        path = state.settings.data_dir / output if output else None
        if path is not None and path.exists():
            text, cut = run_view.clipped_output(path.read_text(encoding="utf-8",
                                                               errors="replace"))
            ctx.update(output=text, output_cut=cut)
    return ctx


@router.get("/runs/{run_id}", response_class=HTMLResponse)
def run_page(run_id: ObjectId, request: Request, state: State, db: Db,
             user: PageUser) -> HTMLResponse:
    return render(request, "run.html", **run_context(state, db, user, run_id))


@router.get("/runs/{run_id}/fragment", response_class=HTMLResponse)
def run_fragment(run_id: ObjectId, request: Request, state: State, db: Db,
                 user: PageUser) -> HTMLResponse:
    response = render(request, "_run_result.html", **run_context(state, db, user, run_id))
    response.headers["Cache-Control"] = "no-store"
    return response


def _shown_run(db: DbSession, user: User, run_id: int, what: str) -> Run:
    run, _, staff = visible_run(db, user, run_id)
    if hidden_from(staff, run):
        raise Forbidden(f"the {what} of a hidden test scenario is not shown to students")
    return run


@router.get("/runs/{run_id}/show.viser", response_class=FileResponse)
def run_scene(run_id: ObjectId, state: State, db: Db, user: PageUser) -> FileResponse:
    run = _shown_run(db, user, run_id, "3D playback")
    path = scene_file(state.settings.data_dir, run)
    if path is None:
        raise NotFound(f"run {run_id} has no playback yet (status {run.status.value})")
    return FileResponse(path, media_type="application/octet-stream",
                        headers={"Cache-Control": "private, max-age=3600"})


@router.get("/runs/{run_id}/skybrush.zip", response_class=FileResponse)
def run_skybrush(run_id: ObjectId, state: State, db: Db, user: PageUser) -> FileResponse:
    """The Skybrush CSV ZIP (made now from the recording for a run graded before it was
    kept)."""
    run = _shown_run(db, user, run_id, "Skybrush export")
    recording = (run.artefacts or {}).get("recording")
    if recording is None:
        raise NotFound(f"run {run_id} has no recording (status {run.status.value})")
    source = state.settings.data_dir / recording
    path = source.parent / SKYBRUSH_FILE
    if not path.exists() and not write_downloads(source.parent, Recording.load(source)):
        raise NotFound(f"run {run_id}'s recording cannot be written as Skybrush CSV")
    return FileResponse(path, media_type="application/zip",
                        filename=f"run{run.id}_skybrush.zip")


@router.get("/viewer/client", response_class=FileResponse)
def viewer_client() -> FileResponse:
    """The viser client build of the installed wheel (one file, the same for every run)."""
    return FileResponse(client_file(), media_type="text/html",
                        headers={"Cache-Control": "public, max-age=86400"})
