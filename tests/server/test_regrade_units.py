"""The bookkeeping under adjustments, extensions and regrades, in-process on each database
(the seeded population): the audit entries, late days recomputed from a student's own due
date, a regrade's new batch counting while the old runs stay, the superseded queued runs
cancelled, a job's progress, and a reloaded rubric reaching every course using the folder."""

from __future__ import annotations

import math
import shutil
from datetime import timedelta

import pytest
from sqlalchemy import select

from server.accounts.adjustments import add_adjustment
from server.accounts.extensions import due_for, grant, withdraw
from server.accounts.regrade import SUPERSEDED, job_progress, regrade, reload_spec
from server.accounts.scores import current_runs, submission_score
from server.accounts.submissions import create_submission
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.models import Assignment, AuditEntry, RunStatus, Submission, User
from server.errors import InvalidInput
from server.grading.loader import load_assignments
from server.settings import REPO_ASSIGNMENTS
from tests.server.seed import QUICK, seed_world


@pytest.fixture
def seeded(database_url: str):
    world = seed_world(database_url)
    engine = make_engine(database_url)
    yield make_session_factory(engine), world
    engine.dispose()


def _user(db, name: str) -> User:
    return db.scalar(select(User).where(User.username == name))


def test_adjustment_is_audited_and_counted(seeded) -> None:
    sessions, world = seeded
    with transaction(sessions) as db:
        sub = db.get(Submission, world.submissions["stu_a"])
        row = db.get(Assignment, sub.assignment_id)
        instr = _user(db, "instr_a")
        for bad in (math.nan, math.inf):
            with pytest.raises(InvalidInput):
                add_adjustment(db, row, sub, instr, bad, "why")
        with pytest.raises(InvalidInput, match="comment"):
            add_adjustment(db, row, sub, instr, 1.0, " ")
        add_adjustment(db, row, sub, instr, -1.5, " copied the starter ")
        for run in sub.runs:
            run.status, run.score = RunStatus.DONE, 10.0
        assert submission_score(row, sub, staff=True).score == pytest.approx(8.5)
    with transaction(sessions) as db:
        entry = db.scalar(select(AuditEntry).where(AuditEntry.action == "adjustment.create"))
        assert (entry.actor, entry.target_id) == ("instr_a", world.submissions["stu_a"])
        assert entry.detail == {"points": -1.5, "comment": "copied the starter"}


def test_extension_recomputes_late_days(seeded) -> None:
    sessions, world = seeded
    with transaction(sessions) as db:
        sub = db.get(Submission, world.submissions["stu_a"])
        row = db.get(Assignment, sub.assignment_id)
        row.due_at = sub.submitted_at - timedelta(hours=30)
        other = _user(db, "stu_a2")
        ext = grant(db, row, _user(db, "stu_a"), sub.submitted_at - timedelta(hours=1),
                    _user(db, "instr_a"))
        assert (sub.late, sub.late_days) == (True, 1)  # from the student's own due date
        assert due_for(db, row, other.id) == row.due_at  # others keep the assignment's
        grant(db, row, _user(db, "stu_a"), sub.submitted_at + timedelta(days=1),
              _user(db, "instr_a"))  # replaced, not a second row
        assert (sub.late, sub.late_days) == (False, 0)
        withdraw(db, row, ext.id)
        assert (sub.late, sub.late_days) == (True, 2)


def test_regrade_queues_a_new_batch_and_counts_it(seeded) -> None:
    sessions, world = seeded
    with transaction(sessions) as db:
        sub = db.get(Submission, world.submissions["stu_a"])
        row = db.get(Assignment, sub.assignment_id)
        first, second = sub.runs
        first.status, first.score = RunStatus.DONE, 1.0  # graded; `second` still queued
        job = regrade(db, row, [sub], _user(db, "instr_a"), submission=sub)
        db.refresh(second)
        assert (second.status, second.failure_reason) == (RunStatus.CANCELLED, SUPERSEDED)
        assert first.status == RunStatus.DONE  # history keeps what was graded
        new = current_runs(sub)
        assert {r.id for r in new} == set(job.result["runs"]) and len(new) == 2
        assert submission_score(row, sub, staff=True).status == "queued"
        assert job_progress(db, job).done == 0 and job.status.value == "running"
        new[0].status = RunStatus.FAILED
        new[1].status, new[1].score = RunStatus.DONE, 4.0
        db.flush()
        progress = job_progress(db, job)
        assert (progress.total, progress.done, progress.failed) == (2, 2, 1)
        assert job.status.value == "done" and job.finished_at is not None
        scored = submission_score(row, sub, staff=True)
        assert scored.raw == pytest.approx(4.0)  # the test scenario of the new batch


def test_a_jobs_progress_counts_its_own_runs_while_submissions_arrive(seeded) -> None:
    sessions, world = seeded
    with transaction(sessions) as db:
        sub = db.get(Submission, world.submissions["stu_a"])
        row = db.get(Assignment, sub.assignment_id)
        job = regrade(db, row, [sub], _user(db, "instr_a"))
        arrived = create_submission(db, row, _user(db, "stu_a2"), sub.script)  # same batch time
        for run in arrived.runs:
            run.queued_at = current_runs(sub)[0].queued_at
        for run in current_runs(sub):
            run.status = RunStatus.DONE
        db.flush()
        progress = job_progress(db, job)
        assert (progress.total, progress.done) == (2, 2) and job.status.value == "done"
        assert all(r.status == RunStatus.QUEUED for r in arrived.runs)  # not the job's


def test_reloaded_rubric_reaches_every_course_using_the_folder(seeded, tmp_path) -> None:
    sessions, world = seeded
    folders = tmp_path / "assignments"
    shutil.copytree(REPO_ASSIGNMENTS / QUICK, folders / QUICK)
    catalogue = load_assignments(folders)
    yaml_file = folders / QUICK / "assignment.yaml"
    yaml_file.write_text(yaml_file.read_text().replace("weight: 40", "weight: 60"))
    with transaction(sessions) as db:
        row = db.get(Assignment, world.assignments["course-a", QUICK])
        old_max = row.max_score
        assert reload_spec(db, catalogue, folders, row)
        assert not reload_spec(db, catalogue, folders, row)  # unchanged the second time
        other = db.get(Assignment, world.assignments["course-b", QUICK])
        assert row.max_score == other.max_score == pytest.approx(old_max + 20)
        assert other.spec_sha256 == row.spec_sha256
        assert catalogue.assignments[QUICK].spec.max_points == pytest.approx(old_max + 20)

