"""A kept live session of an assignment's scenario, stored as a run of the user's.

The finished show becomes a :class:`~server.db.models.Submission` of kind ``live`` (the
script's text as the client sent it, the user's next version number of the assignment) with
one :class:`~server.db.models.Run`: ``done`` or ``timed_out`` with the score and criteria the
grader's rubric gives the flight, the report, and the grader's artefacts (``recording.npz``,
``report.json``, ``output.txt``, the downloads) written atomically under
``<data dir>/runs/<id>/`` by :func:`server.grading.queue.write_artefacts`. So
``GET /api/v1/runs/{id}`` (``/recording``, ``/report``, ``/output``) and the run page serve it
as any graded run, and it survives a restart. A live submission is practice: the gradebook
and the submission limit ignore it (``SubmissionKind``).
"""

from __future__ import annotations

import hashlib
from datetime import datetime
from pathlib import Path

from sqlalchemy.orm import Session as DbSession
from sqlalchemy.orm import sessionmaker

from server.accounts.submissions import next_version
from server.db.base import utcnow
from server.db.engine import transaction
from server.db.models import (
    Assignment,
    Run,
    RunStatus,
    ScenarioVisibility,
    Submission,
    SubmissionKind,
    User,
)
from server.grading.grade import ScenarioRun
from server.grading.queue import graded_fields, run_folder, write_artefacts

#: The run's ``worker``: who "graded" it.
WORKER = "live session {id}"


def keep_as_run(sessions: sessionmaker[DbSession], data_dir: Path, *, session_id: str,
                owner_id: int, assignment_id: int, script: str, started_at: datetime,
                flown: ScenarioRun) -> tuple[int, Path]:
    """Store ``flown`` (scored by the assignment's rubric) as a live submission of
    ``owner_id`` with one finished run; returns the run's id and its artefacts' folder. The
    files are written inside the transaction: a failure leaves no row (and the run folder,
    if any, unreferenced)."""
    now = utcnow()
    with transaction(sessions) as db:
        row, user = db.get(Assignment, assignment_id), db.get(User, owner_id)
        assert row is not None and user is not None
        sub = Submission(assignment_id=row.id, user_id=user.id,
                         version=next_version(db, row, user), script=script,
                         sha256=hashlib.sha256(script.encode()).hexdigest(), submitted_at=now,
                         late=False, late_days=0, kind=SubmissionKind.LIVE)
        db.add(sub)
        db.flush()
        run = Run(submission_id=sub.id, scenario=flown.result.name,
                  visibility=ScenarioVisibility(flown.result.kind), status=RunStatus.RUNNING,
                  attempts=1, worker=WORKER.format(id=session_id), queued_at=started_at,
                  started_at=started_at, spec_sha256=row.spec_sha256)
        db.add(run)
        db.flush()
        for key, value in graded_fields(flown, write_artefacts(data_dir, run.id, flown)).items():
            setattr(run, key, value)
        run.finished_at = now
        return run.id, run_folder(data_dir, run.id)
