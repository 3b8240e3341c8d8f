"""The PostgreSQL job queue (procrastinate, ``SHOWLAB_QUEUE=procrastinate``): "grade run N"
jobs that ``showlab worker`` processes on any machine take, graded by the same
:func:`server.grading.queue.execute` as the embedded queue.

The ``runs`` table stays the truth of a run's status (the API reads only it); a job only
carries the run's id. Invariants:

- **One job per run, written with it.** :func:`attach` installs the dispatch hook, so
  ``queue_runs`` defers a job for each new run through the session's own psycopg connection,
  in the transaction that inserts the runs: a crash leaves both or neither.
- **A job grades only a queued run.** The task claims its run by id (``queued`` ->
  ``running``, attempts + 1); a run cancelled by a regrade, or already finished, is skipped.
- **A dead worker's run is retried once, then failed** (the rule of
  :func:`server.grading.queue.interrupted`). Every worker's heartbeat is procrastinate's
  (``worker_heartbeat_s``); each worker also sweeps (:func:`sweep`, every heartbeat): the jobs
  procrastinate reports stalled (their worker silent for ``worker_stalled_s``) get their run
  re-queued and the job retried, or the run failed and the job finished as failed. The sweep
  is one transaction (procrastinate's own queries on the session's connection), idempotent,
  and one at a time (an advisory lock; the stalled jobs are read under it). It also defers a
  job for a queued run that has none (runs queued while the server used the embedded queue).
- **Schema.** procrastinate's tables are created at start (:func:`ensure_schema`, under the
  advisory lock) when missing, on PostgreSQL with this queue only.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import socket
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import procrastinate
from procrastinate import jobs as pjobs
from procrastinate import schema as pschema
from procrastinate import sql as psql
from procrastinate import worker as pworker
from psycopg.rows import dict_row
from sqlalchemy import Engine, select, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

from server.db.base import utcnow
from server.db.engine import transaction
from server.db.models import Run, RunStatus
from server.errors import ConfigError
from server.grading import dispatch
from server.grading.loader import Catalogue
from server.grading.queue import claim, execute, interrupted
from server.runner.sandbox import Mode
from server.settings import Settings
from server.sim.kernels.__main__ import warm_up

log = logging.getLogger("showlab.tasks")
GRADE_TASK = "showlab.grade_run"
#: Advisory lock keys: one schema creation, and one sweep, at a time over all processes.
_SCHEMA_LOCK, _SWEEP_LOCK = 0x5E0B1A7, 0x5E0B1A8
_QUEUED_WITHOUT_JOB = text(
    "SELECT r.id FROM runs r WHERE r.status = 'queued' AND NOT EXISTS ("
    "SELECT 1 FROM procrastinate_jobs j WHERE j.task_name = :task "
    "AND j.status IN ('todo', 'doing') AND (j.args->>'run_id')::bigint = r.id) ORDER BY r.id")


def require_procrastinate(settings: Settings, who: str) -> None:
    """ConfigError unless the settings select the procrastinate queue on PostgreSQL."""
    if make_url(settings.database).get_backend_name() != "postgresql":
        raise ConfigError(
            f"{who} needs PostgreSQL: the job queue lives in the database all graders share. "
            "Set SHOWLAB_DATABASE_URL=postgresql+psycopg://user:password@host/dbname (the "
            "server's) and SHOWLAB_QUEUE=procrastinate; with the embedded SQLite database, "
            "'showlab serve --workers N' grades in the server itself")
    if settings.queue != "procrastinate":
        raise ConfigError(f"{who} needs SHOWLAB_QUEUE=procrastinate (here it is "
                          f"{settings.queue!r}); set it for the server and every worker")


def conninfo(database_url: str) -> str:
    """The libpq URI of an SQLAlchemy PostgreSQL URL (procrastinate talks psycopg)."""
    return make_url(database_url).set(drivername="postgresql").render_as_string(
        hide_password=False)


def make_app(settings: Settings) -> procrastinate.App:
    """The worker's procrastinate App on the settings' database (asynchronous, opened by the
    worker)."""
    return procrastinate.App(connector=procrastinate.PsycopgConnector(
        conninfo=conninfo(settings.database)))


def make_deferrer(settings: Settings) -> procrastinate.App:
    """An App that only defers, through a caller's synchronous psycopg connection (never
    opened: it has no pool of its own)."""
    return procrastinate.App(connector=procrastinate.SyncPsycopgConnector(
        conninfo=conninfo(settings.database)))


def ensure_schema(engine: Engine) -> bool:
    """Create procrastinate's tables and functions if the database has none (one
    transaction, under an advisory lock: processes starting together take turns); returns
    whether it did."""
    with engine.begin() as conn:
        conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": _SCHEMA_LOCK})
        if conn.scalar(text("SELECT to_regclass('procrastinate_jobs')")) is not None:
            return False
        conn.exec_driver_sql(pschema.SchemaManager.get_schema().replace("%", "%%"))
    log.info("created procrastinate's schema")
    return True


def defer_runs(deferrer: procrastinate.App, db: Session, run_ids: Sequence[int]) -> None:
    """Defer one grading job per run through ``db``'s connection (its transaction), with
    :func:`make_deferrer`'s App."""
    raw = db.connection().connection.driver_connection
    deferrer.configure_task(GRADE_TASK, connection=raw).batch_defer(
        *[{"run_id": int(i)} for i in run_ids])


def attach(settings: Settings, engine: Engine, sessions: sessionmaker[Session]) -> None:
    """Prepare the server's side of the queue: check the settings, create procrastinate's
    schema when missing, and make ``queue_runs`` defer a job per run."""
    require_procrastinate(settings, "SHOWLAB_QUEUE=procrastinate")
    ensure_schema(engine)
    deferrer = make_deferrer(settings)
    dispatch.install(sessions, lambda db, run_ids: defer_runs(deferrer, db, run_ids))


@dataclass(frozen=True)
class Grader:
    """What a worker process grades with: the database, the assignment folders, the data
    folder the artefacts go to (shared with the server: docs/workers.md), the sandbox mode."""

    settings: Settings
    sessions: sessionmaker[Session]
    catalogue: Catalogue
    data_dir: Path
    mode: Mode = "auto"

    @property
    def name(self) -> str:
        return f"{socket.gethostname()}:{os.getpid()}"


def register(app: procrastinate.App, grader: Grader) -> None:
    """Add the grading task to ``app`` (a worker's)."""

    @app.task(name=GRADE_TASK, pass_context=True)
    def grade_run(context: procrastinate.JobContext, run_id: int) -> str:
        if claim(grader.sessions, grader.name, run_id) is None:
            log.info("run %d is no longer queued; job %s skipped", run_id, context.job.id)
            return "skipped"
        status = execute(grader.sessions, grader.catalogue, grader.data_dir, run_id,
                         grader.mode)
        log.info("run %d: %s (%s)", run_id, status.value, grader.name)
        return status.value


def sweep(grader: Grader) -> tuple[int, int, int]:
    """One pass over the stalled grading jobs and the queued runs without a job, in one
    transaction; returns (runs re-queued, runs failed, jobs deferred). Does nothing while
    another process sweeps (the jobs are read under the lock, so no two sweeps act on one)."""
    requeued = failed = 0
    with transaction(grader.sessions) as db:
        if not db.scalar(text("SELECT pg_try_advisory_xact_lock(:k)"), {"k": _SWEEP_LOCK}):
            return 0, 0, 0
        raw = db.connection().connection.driver_connection
        stalled = raw.cursor(row_factory=dict_row).execute(
            psql.queries["select_stalled_jobs_by_heartbeat"],
            {"queue": None, "task_name": GRADE_TASK,
             "seconds_since_heartbeat": grader.settings.worker_stalled_s}).fetchall()
        retry, finish = [], []
        for job_id, run_id in ((row["id"], row["args"]["run_id"]) for row in stalled):
            run = db.scalar(select(Run).where(Run.id == run_id).with_for_update())
            if run is not None and run.status == RunStatus.RUNNING:
                again = interrupted(run)
                requeued, failed = requeued + again, failed + (not again)
                log.warning("run %d: its worker stopped (job %d); %s", run_id, job_id,
                            "re-queued" if again else "failed: interrupted twice")
            if run is not None and run.status == RunStatus.QUEUED:
                retry.append(job_id)
            else:  # its run is over (or gone): so is the job
                ok = run is not None and run.status != RunStatus.FAILED
                finish.append((job_id, pjobs.Status.SUCCEEDED if ok else pjobs.Status.FAILED))
        # a re-queued run's job is still 'doing' here, so it is no orphan
        orphans = list(db.scalars(_QUEUED_WITHOUT_JOB, {"task": GRADE_TASK}))
        for job_id in retry:  # the job runs again; its task claims the re-queued run
            raw.execute(psql.queries["retry_job"],
                        {"job_id": job_id, "retry_at": utcnow(), "new_priority": None,
                         "new_queue_name": None, "new_lock": None})
        for job_id, status in finish:
            raw.execute(psql.queries["finish_job"],
                        {"job_id": job_id, "status": status.value, "delete_job": False})
        if orphans:
            defer_runs(make_deferrer(grader.settings), db, orphans)
    if orphans:
        log.warning("queued runs without a job got one: %s", orphans)
    return requeued, failed, len(orphans)


class JobWorker:
    """A procrastinate worker grading ``concurrency`` runs at a time, sweeping every
    heartbeat. :meth:`run` until :meth:`stop` (thread-safe) or, with ``handle_signals``,
    SIGTERM / SIGINT: then it takes no new job, lets the runs it holds finish, and returns
    (a second signal ends the process at once; the sweep of another worker retries its runs).
    """

    def __init__(self, grader: Grader, concurrency: int, handle_signals: bool = True) -> None:
        s = grader.settings
        self.grader, self.app = grader, make_app(s)
        register(self.app, grader)
        self._worker = pworker.Worker(
            self.app, name=grader.name, concurrency=concurrency,
            update_heartbeat_interval=s.worker_heartbeat_s,
            stalled_worker_timeout=s.worker_stalled_s,
            fetch_job_polling_interval=s.worker_heartbeat_s,
            install_signal_handlers=handle_signals, delete_jobs="successful")

    async def run(self) -> None:
        # load the simulator's kernels before registering: loading holds the GIL for seconds,
        # which would starve the heartbeat of a registered worker
        log.info("%s: simulator ready in %.1f s", self.grader.name, warm_up())
        async with self.app.open_async():
            sweeper = asyncio.create_task(self._sweep_forever(), name="showlab sweep")
            try:
                await self._worker.run()
            finally:
                sweeper.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await sweeper

    def stop(self) -> None:
        self._worker.stop()

    def start_thread(self) -> threading.Thread:
        """Run in a daemon thread (``showlab serve --workers N`` with this queue)."""
        thread = threading.Thread(target=asyncio.run, args=(self.run(),),
                                  name="showlab-job-worker", daemon=True)
        thread.start()
        return thread

    async def _sweep_forever(self) -> None:
        """Sweep, and beat: procrastinate stops its heartbeat when the worker is asked to
        stop, before the runs it holds finish, so a draining worker would look dead and its
        runs be retried while they are graded. Beating here until the end prevents that."""
        while True:
            try:
                if self._worker.worker_id is not None:
                    await self.app.job_manager.update_heartbeat(self._worker.worker_id)
                await asyncio.to_thread(sweep, self.grader)
            except Exception:  # noqa: BLE001 - e.g. the database away: try again later
                log.exception("sweep failed")
            await asyncio.sleep(self.grader.settings.worker_heartbeat_s)
