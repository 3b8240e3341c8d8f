"""Telling the queue that runs were queued, inside the transaction that queued them.

The embedded queue needs no telling: its workers read the ``runs`` table. A job queue
(``server.grading.tasks``, procrastinate) installs a hook on the session factory
(:func:`install`); :func:`runs_queued`, called where runs are queued
(``server.accounts.submissions.queue_runs``), passes it the session and the new runs' ids,
so the jobs are written in the same transaction as the runs: both are committed, or neither.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from sqlalchemy.orm import Session, sessionmaker

#: Key of the hook in ``Session.info``.
HOOK = "showlab.runs_queued"

RunsQueued = Callable[[Session, Sequence[int]], None]


def install(sessions: sessionmaker[Session], hook: RunsQueued) -> None:
    """Every session ``sessions`` makes from now on calls ``hook`` for the runs it queues."""
    sessions.configure(info={**sessions.kw.get("info", {}), HOOK: hook})


def runs_queued(db: Session, run_ids: Sequence[int]) -> None:
    """Hand the flushed runs ``run_ids`` to the installed hook, if any (same transaction)."""
    hook = db.info.get(HOOK)
    if hook is not None and run_ids:
        hook(db, run_ids)
