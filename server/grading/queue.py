"""The run queue: grading runs taken from the ``runs`` table by in-process worker threads.

A submission queues one run per scenario (``server.accounts.submissions``): the scenarios of
a submission are graded in parallel by as many workers as there are, a run interrupted by a
crash retries only its own scenario, and each run has one visibility (validation or test).

- **Claim** (:func:`claim`): one atomic statement turns the oldest ``queued`` run into
  ``running`` for this worker, so two workers (threads or processes) never take the same run.
  SQLite: ``UPDATE ... WHERE id = (SELECT ... LIMIT 1) AND status = 'queued' RETURNING id``
  (SQLite serialises writers); PostgreSQL: ``SELECT ... FOR UPDATE SKIP LOCKED`` then the
  UPDATE, in one transaction. With a run id (the job queue's task, ``server.grading.tasks``)
  it takes that run if it is still queued.
- **Execute** (:func:`execute`): :func:`server.grading.grade.grade_scenario` in the real
  sandbox, then the artefacts — ``runs/<id>/recording.npz``, ``report.json``,
  ``output.txt`` (the script's stdout and stderr) under the data folder, each written
  atomically — and finally the run's row (score, criteria, report, failure reason, timings)
  in one transaction, if the run is still this grader's attempt. A run is ``done`` when
  graded (whatever the score), ``timed_out`` when the script hit its wall-clock limit (still
  graded as flown), ``failed`` with a reason when it could not be graded, or when this
  grader's assignment folder is not the spec it was queued with (:func:`current_assignment`).
  A run queued with a course's edit of the spec grades with that edit
  (:func:`server.assignments.overrides.edited_assignment`).
  ``worker`` stays on the run: who graded it.
- **Recover** (:func:`recover`, at start): runs left ``running`` by a killed server go back
  to ``queued`` if they were started once, and are ``failed`` with a reason after a second
  interrupted start (:func:`interrupted`, the rule the job queue's sweep applies to dead
  workers too). Queued runs are untouched. This assumes one server process owns the queue
  (the embedded default).
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import traceback
from collections.abc import Callable
from pathlib import Path

from sqlalchemy import select, text, update
from sqlalchemy.orm import Session, sessionmaker

from planner.atomic import write_atomic
from planner.findings import Outcome
from server.accounts.assignments import spec_document
from server.assignments.overrides import edited_assignment
from server.db.base import utcnow
from server.db.engine import transaction
from server.db.models import Assignment, Run, RunStatus, Submission
from server.grading.downloads import write_downloads
from server.grading.grade import ScenarioRun, grade_scenario
from server.grading.grader_process import GraderProcess
from server.grading.loader import (
    AssignmentFileError,
    Catalogue,
    LoadedAssignment,
    load_assignment,
)
from server.runner.sandbox import Mode, SandboxStartError

#: Grades one run: :func:`grade_run`'s arguments in, the run's columns out.
GradeRun = Callable[[LoadedAssignment, str, str, str, Path, int, Mode], dict[str, object]]

log = logging.getLogger("showlab.queue")
#: Starts a run gets: the first, and one retry after an interrupted start.
MAX_ATTEMPTS = 2
RUNS_DIR = "runs"
INTERRUPTED_TWICE = ("the grader stopped twice while grading this run (the server or its "
                     "grading worker was shut down or crashed), so it was not tried again; "
                     "ask your instructor to regrade it")

_CLAIM_SQLITE = text(
    "UPDATE runs SET status = 'running', worker = :worker, attempts = attempts + 1, "
    "started_at = :now WHERE id = (SELECT id FROM runs WHERE status = 'queued' "
    "ORDER BY queued_at, id LIMIT 1) AND status = 'queued' RETURNING id")
_CLAIM_ONE = text(
    "UPDATE runs SET status = 'running', worker = :worker, attempts = attempts + 1, "
    "started_at = :now WHERE id = :id AND status = 'queued' RETURNING id")
_PICK_POSTGRES = text(
    "SELECT id FROM runs WHERE status = 'queued' ORDER BY queued_at, id LIMIT 1 "
    "FOR UPDATE SKIP LOCKED")


def claim(sessions: sessionmaker[Session], worker: str, run_id: int | None = None) -> int | None:
    """Take the oldest queued run (or the run ``run_id``, if it is still queued) for
    ``worker`` (status ``running``, attempts + 1) and return its id; None when there is none
    to take."""
    now = utcnow().replace(tzinfo=None)  # the column holds naive UTC
    with transaction(sessions) as db:
        if run_id is not None:
            return db.scalar(_CLAIM_ONE, {"worker": worker, "now": now, "id": run_id})
        if db.get_bind().dialect.name == "postgresql":
            run_id = db.scalar(_PICK_POSTGRES)
            if run_id is None:
                return None
            db.execute(update(Run).where(Run.id == run_id).values(
                status=RunStatus.RUNNING, worker=worker, attempts=Run.attempts + 1,
                started_at=utcnow()))
            return run_id
        return db.scalar(_CLAIM_SQLITE, {"worker": worker, "now": now})


def interrupted(run: Run) -> bool:
    """The retry rule for a run whose grading stopped half way: back to ``queued`` after a
    first start (True), ``failed`` with a reason after the second (False)."""
    if run.attempts < MAX_ATTEMPTS:
        run.status, run.worker, run.started_at = RunStatus.QUEUED, None, None
        return True
    run.status, run.finished_at = RunStatus.FAILED, utcnow()
    run.failure_reason = INTERRUPTED_TWICE
    return False


def recover(sessions: sessionmaker[Session]) -> tuple[int, int]:
    """Runs a killed server left ``running``: re-queued (started once) or failed (started
    twice). Returns (re-queued, failed)."""
    with transaction(sessions) as db:
        stuck = db.scalars(select(Run).where(Run.status == RunStatus.RUNNING)).all()
        requeued = sum(interrupted(run) for run in stuck)
        failed = len(stuck) - requeued
    if stuck:
        log.warning("recovered interrupted runs: %d re-queued, %d failed", requeued, failed)
    return requeued, failed


def run_folder(data_dir: Path, run_id: int) -> Path:
    return data_dir / RUNS_DIR / str(run_id)


def write_artefacts(data_dir: Path, run_id: int, graded: ScenarioRun) -> dict[str, str]:
    """The run's files, each written atomically; returns name -> path relative to
    ``data_dir``."""
    folder = run_folder(data_dir, run_id)
    folder.mkdir(parents=True, exist_ok=True)
    graded.recording.save(folder / "recording.npz")
    graded.report.write(folder / "report.json")
    output = f"--- stdout\n{graded.stdout}\n--- stderr\n{graded.stderr}\n"
    write_atomic(folder / "output.txt", lambda p: p.write_text(output, encoding="utf-8"))
    rel = folder.relative_to(data_dir)
    extra = {name: str(rel / file) for name, file in
             write_downloads(folder, graded.recording).items()}
    return {"recording": str(rel / "recording.npz"), "report": str(rel / "report.json"),
            "output": str(rel / "output.txt"), **extra}


def execute(sessions: sessionmaker[Session], catalogue: Catalogue, data_dir: Path,
            run_id: int, mode: Mode = "auto", grader: GradeRun | None = None) -> RunStatus:
    """Grade the claimed run ``run_id`` and store its result; returns its final status. The
    result is stored only if the run is still this grader's (``running``, the same attempt):
    a run re-queued meanwhile (its grader looked dead) belongs to its next attempt.
    ``grader`` grades it (:func:`grade_run`'s signature; default: :func:`grade_run` in this
    process, e.g. ``GraderProcess.grade`` in a worker's own process)."""
    with transaction(sessions) as db:
        run = db.get(Run, run_id)
        assert run is not None and run.status == RunStatus.RUNNING
        sub = db.get(Submission, run.submission_id)
        assert sub is not None
        slug = db.scalar(select(Assignment.slug).where(Assignment.id == sub.assignment_id))
        script, name, scenario = sub.script, f"v{sub.version}.py", run.scenario
        spec_sha, attempt = run.spec_sha256, run.attempts
        edited = edited_assignment(db, catalogue, sub.assignment_id, slug or "", spec_sha)
    loaded = edited or current_assignment(catalogue, slug or "", spec_sha)
    fields: dict[str, object]
    if loaded is None and slug in catalogue.assignments:
        fields = _failed(f"this grader's copy of the assignment {slug!r} is not the one the "
                         "run was queued with (an older or newer rubric); your instructor "
                         "has to give every grader the same assignment folders and regrade")
    elif loaded is None or scenario not in {s.name for s in loaded.spec.scenarios}:
        fields = _failed(f"the assignment {slug!r} (scenario {scenario!r}) is not loaded on "
                         "the server; your instructor has to fix it and regrade")
    else:
        fields = (grader or grade_run)(loaded, scenario, script, name, data_dir, run_id,
                                       mode)
    with transaction(sessions) as db:
        run = db.get(Run, run_id, with_for_update=True)
        assert run is not None
        if run.status != RunStatus.RUNNING or run.attempts != attempt:
            log.warning("run %d was taken from this grader while it graded (now %s, attempt "
                        "%d); its result is not stored", run_id, run.status.value, run.attempts)
            return run.status
        for key, value in fields.items():
            setattr(run, key, value)
        run.finished_at = utcnow()  # run.worker stays: who graded it
        return run.status


def current_assignment(catalogue: Catalogue, slug: str,
                       spec_sha: str | None) -> LoadedAssignment | None:
    """The catalogue's folder ``slug`` if its spec is the one a run was queued with
    (``spec_sha``, the SHA-256 of ``spec_document``; None: any). A grader whose copy differs
    (a worker started before the instructor changed the rubric) re-reads the folder once;
    None when it is missing or still differs."""
    loaded = catalogue.assignments.get(slug)
    if loaded is None or spec_sha is None or spec_document(loaded)[1] == spec_sha:
        return loaded
    try:
        fresh = load_assignment(loaded.folder)
    except AssignmentFileError as exc:
        log.error("assignment %s no longer loads:\n%s", slug, exc)
        return None
    if spec_document(fresh)[1] != spec_sha:
        log.error("assignment %s: this grader's folder %s is not the spec runs are queued "
                  "with (%s)", slug, loaded.folder, spec_sha)
        return None
    catalogue.assignments[slug] = fresh
    return fresh


def _failed(reason: str) -> dict[str, object]:
    return {"status": RunStatus.FAILED, "failure_reason": reason}


def grade_run(loaded: LoadedAssignment, scenario: str, script: str, name: str,
              data_dir: Path, run_id: int, mode: Mode) -> dict[str, object]:
    """Grade one run and write its artefacts: the run's columns (:func:`graded_fields`), or
    ``failed`` with a reason when it could not be graded (never raises for a grading fault)."""
    try:
        graded = grade_scenario(loaded, scenario, script, name, mode)
        artefacts = write_artefacts(data_dir, run_id, graded)
    except SandboxStartError as exc:
        log.error("run %d: the sandbox could not start: %s", run_id, exc)
        return _failed("the grading sandbox could not start on the server (not your "
                       "script's fault); your instructor has been told")
    except Exception:  # noqa: BLE001 - a grading fault must fail the run, not the worker
        log.error("run %d: grading failed:\n%s", run_id, traceback.format_exc())
        return _failed("the server could not grade this run (not your script's fault); "
                       "your instructor has been told")
    return graded_fields(graded, artefacts)


def graded_fields(graded: ScenarioRun, artefacts: dict[str, str]) -> dict[str, object]:
    """A graded scenario as its run's columns: ``done`` (whatever the score) or ``timed_out``,
    the score, criteria, target formation, report, artefacts and, unless the script ended
    ok, why."""
    result = graded.result
    ok = result.outcome == Outcome.OK
    return {"status": RunStatus.TIMED_OUT if result.outcome == Outcome.TIMEOUT
            else RunStatus.DONE,
            "score": result.points, "max_score": result.max_points,
            "criteria": [c.model_dump(mode="json") for c in result.criteria],
            "target": None if result.target is None else result.target.model_dump(mode="json"),
            "report": graded.report.model_dump(mode="json"), "artefacts": artefacts,
            "failure_reason": None if ok else result.message}


class WorkerPool:
    """``n`` daemon threads that claim and execute runs until :meth:`stop`. Each worker is
    named ``host:pid:index`` (stored on the runs it holds) and grades in a process of its own
    (:class:`~server.grading.grader_process.GraderProcess`, started at its first run), so
    the graders and the API do not share one interpreter lock."""

    def __init__(self, sessions: sessionmaker[Session], catalogue: Catalogue, data_dir: Path,
                 n: int, poll_s: float = 0.5, mode: Mode = "auto") -> None:
        self._args = (sessions, catalogue, data_dir)
        self._mode, self._poll_s = mode, poll_s
        self._stop = threading.Event()
        prefix = f"{socket.gethostname()}:{os.getpid()}"
        self._threads = [threading.Thread(target=self._loop, args=(f"{prefix}:{i}",),
                                          name=f"showlab-worker-{i}", daemon=True)
                         for i in range(n)]

    def start(self) -> WorkerPool:
        for t in self._threads:
            t.start()
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        """Ask the workers to stop after their current run; wait up to ``timeout_s`` (a run
        still going is re-queued at the next start)."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout_s)

    def _loop(self, worker: str) -> None:
        sessions, catalogue, data_dir = self._args
        process = GraderProcess()
        try:
            while not self._stop.is_set():
                try:
                    run_id = claim(sessions, worker)
                    if run_id is None:
                        self._stop.wait(self._poll_s)
                        continue
                    status = execute(sessions, catalogue, data_dir, run_id, self._mode,
                                     process.grade)
                    log.info("run %d: %s (%s)", run_id, status.value, worker)
                except Exception:  # noqa: BLE001 - e.g. the database away: wait and go on
                    log.error("worker %s:\n%s", worker, traceback.format_exc())
                    self._stop.wait(self._poll_s)
        finally:
            process.close()
