"""Planning a show as a background job: a ``jobs`` row (kind ``show_plan``) per request, run by
one planner thread of this server process, never on the event loop.

- :func:`request` (in the request's transaction) adds the job, ``queued``, and records it as
  the show's latest (``shows.data["job_id"]``); the route hands it to :func:`start` after the
  answer, i.e. after the commit, so the thread always finds the row.
- The thread (:func:`run`) marks it ``running``, copies the show and its formations out of the
  database, plans outside any transaction (:func:`server.shows.planning.plan_builder`), writes
  the files under ``<data>/shows/<show id>/job<job id>/`` (all or none), then stores ``done``
  with the report, or ``failed`` with the planner's message, in one transaction.
- A job this process is not running (the server stopped while it was queued or running) is
  ``failed`` with a message saying so the next time it is read (:func:`refresh`).

``result`` of a done job: ``show_id``, ``folder`` (relative to the data folder), ``report``
(the planner's report JSON without its timeline: ``report.json`` has it), ``duration_s``,
``n_drones``, ``transitions`` (how each move was planned) and ``formation_times_s``.
"""

from __future__ import annotations

import logging
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from sqlalchemy.orm import Session as DbSession

from planner.formation_files import formation_from_json_dict
from planner.formations import Formation
from server.db.base import utcnow
from server.db.engine import transaction
from server.db.models import Formation as FormationRow
from server.db.models import Job, JobStatus, Show, User
from server.shows.planning import plan_builder, write_outputs
from server.shows.spec import ShowIn

KIND = "show_plan"
STOPPED = "the server stopped before this plan finished; plan the show again"
INTERNAL = "planning failed inside the server (the error is in its log); please report it"
log = logging.getLogger("showlab.shows")

_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="showlab-show-plan")
_mine: set[int] = set()
_lock = threading.Lock()


def request(db: DbSession, user: User, show: Show) -> Job:
    """A queued planning job of ``show`` (its latest from now on)."""
    job = Job(kind=KIND, requested_by_id=user.id, status=JobStatus.QUEUED, total=1,
              result={"show_id": show.id})
    db.add(job)
    db.flush()
    show.data = {**show.data, "job_id": job.id}
    with _lock:
        _mine.add(job.id)
    return job


def start(state, job_id: int) -> None:
    """Hand a committed job to the planner thread."""
    _pool.submit(run, state, job_id)


def refresh(job: Job) -> Job:
    """``job``, failed with :data:`STOPPED` if it waits for a thread this process has not."""
    with _lock:
        ours = job.id in _mine
    if job.status in (JobStatus.QUEUED, JobStatus.RUNNING) and not ours:
        job.status, job.error, job.finished_at = JobStatus.FAILED, STOPPED, utcnow()
    return job


def formations_of(db: DbSession, owner_id: int, spec: ShowIn) -> list[Formation]:
    """Each step's formation, read now; ValueError naming a step whose formation is gone."""
    made = []
    for k, step in enumerate(spec.steps, start=1):
        row = db.get(FormationRow, step.formation_id)
        if row is None or row.owner_id != owner_id:
            raise ValueError(f"step {k}: formation {step.formation_id} no longer exists; pick "
                             "another formation for it")
        made.append(formation_from_json_dict(row.data))
    return made


def _finish(state, job_id: int, error: str | None, result: dict | None = None) -> None:
    with transaction(state.sessions) as db:
        job = db.get(Job, job_id)
        if job is None:
            return
        job.status = JobStatus.FAILED if error else JobStatus.DONE
        job.error, job.done, job.finished_at = error, 1, utcnow()
        if result is not None:
            job.result = {**(job.result or {}), **result}


def run(state, job_id: int) -> None:
    """The planner thread's work on one job (see the module docstring)."""
    try:
        with transaction(state.sessions) as db:
            job = db.get(Job, job_id)
            if job is None or job.status != JobStatus.QUEUED:
                return
            show = db.get(Show, job.result["show_id"])
            if show is None:
                job.status, job.error = JobStatus.FAILED, "the show was deleted"
                return
            show_id, spec = show.id, ShowIn.model_validate(show.data["spec"])
            try:
                formations = formations_of(db, show.owner_id, spec)
            except ValueError as exc:
                job.status, job.error, job.finished_at = JobStatus.FAILED, str(exc), utcnow()
                return
            job.status = JobStatus.RUNNING
        try:
            planned = plan_builder(spec, formations)
        except (ValueError, TypeError) as exc:
            _finish(state, job_id, "; ".join(line.strip() for line in str(exc).splitlines()
                                             if line.strip()))
            return
        folder = Path("shows") / str(show_id) / f"job{job_id}"
        write_outputs(planned, state.settings.data_dir / folder)
        _finish(state, job_id, None, {
            "folder": str(folder),
            "report": planned.report.model_dump(mode="json", exclude={"timeline"}),
            "duration_s": planned.plan.duration_s, "n_drones": planned.plan.n_drones,
            "transitions": planned.plan.meta.get("transitions", []),
            "formation_times_s": planned.plan.meta.get("formation_times_s", [])})
    except Exception:
        log.exception("show planning job %s failed", job_id)
        _finish(state, job_id, INTERNAL)
    finally:
        with _lock:
            _mine.discard(job_id)
