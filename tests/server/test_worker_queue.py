"""The procrastinate queue's pieces on a real PostgreSQL database: jobs are written in the
transaction that queues the runs; the sweep retries a dead worker's run once, then fails it,
and gives queued runs without a job one; the settings that cannot work are refused; a grader
with an outdated assignment folder re-reads it, and refuses a run it still differs from."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from pydantic import ValidationError
from sqlalchemy import select, text, update

from server.accounts.assignments import spec_document
from server.accounts.submissions import create_submission
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.models import Assignment, Run, RunStatus, User
from server.errors import ConfigError
from server.grading.loader import Catalogue, load_assignment
from server.grading.queue import current_assignment
from server.grading.tasks import GRADE_TASK, Grader, attach, sweep
from server.settings import REPO_ASSIGNMENTS
from tests.server.conftest import fast_settings
from tests.server.seed import PASSWORD, QUICK, seed_world


@pytest.fixture
def queue_db(postgres_url: str, tmp_path: Path):
    """A seeded database with the queue attached: (settings, session factory, world)."""
    world = seed_world(postgres_url)
    settings = fast_settings(tmp_path / "data", postgres_url, queue="procrastinate")
    engine = make_engine(postgres_url)
    sessions = make_session_factory(engine)
    attach(settings, engine, sessions)
    yield settings, sessions, world
    engine.dispose()


def _jobs(sessions) -> dict[int, str]:
    """run id -> its grading job's status."""
    with transaction(sessions) as db:
        return {int(r): s for r, s in db.execute(text(
            "SELECT args->>'run_id', status FROM procrastinate_jobs WHERE task_name = :t"),
            {"t": GRADE_TASK})}


def _submit(db, world, script: str = "pass") -> list[int]:
    a = db.get(Assignment, world.assignments["course-a", QUICK])
    user = db.scalar(select(User).where(User.username == "stu_a"))
    return [r.id for r in create_submission(db, a, user, script).runs]


def test_jobs_are_written_in_the_runs_transaction(queue_db) -> None:
    _, sessions, world = queue_db
    with pytest.raises(RuntimeError), transaction(sessions) as db:
        _submit(db, world)
        assert len(_jobs_in(db)) == 2  # visible inside the transaction...
        raise RuntimeError("the upload fails after the runs were queued")
    assert _jobs(sessions) == {}  # ...and gone with it
    with transaction(sessions) as db:
        runs = _submit(db, world)
    assert _jobs(sessions) == {r: "todo" for r in runs}


def _jobs_in(db) -> list[int]:
    return list(db.scalars(text("SELECT id FROM procrastinate_jobs")))


def _sweep(settings, sessions, tmp_path: Path) -> tuple[int, int, int]:
    return sweep(Grader(settings, sessions, Catalogue(), tmp_path))


def test_sweep_retries_a_dead_workers_run_once_then_fails_it(queue_db, tmp_path) -> None:
    settings, sessions, world = queue_db
    with transaction(sessions) as db:
        once, twice = _submit(db, world)
        # both taken by a worker that died: runs running, jobs 'doing' with no live worker
        for run_id, attempts in ((once, 1), (twice, 2)):
            db.execute(update(Run).where(Run.id == run_id).values(
                status=RunStatus.RUNNING, attempts=attempts, worker="gone:1"))
        db.execute(text("UPDATE procrastinate_jobs SET status = 'doing'"))
    orphans = world.runs["stu_a"] + world.runs["stu_b"]  # queued by the seed, no job
    assert _sweep(settings, sessions, tmp_path) == (1, 1, len(orphans))
    with transaction(sessions) as db:
        runs = {r.id: r for r in db.scalars(select(Run))}
    assert runs[once].status == RunStatus.QUEUED and runs[once].worker is None
    assert runs[twice].status == RunStatus.FAILED
    assert "stopped twice" in runs[twice].failure_reason
    jobs = _jobs(sessions)
    assert jobs[once] == "todo" and jobs[twice] == "failed"
    assert all(jobs[r] == "todo" for r in orphans)
    assert _sweep(settings, sessions, tmp_path) == (0, 0, 0)  # nothing left to do
    assert _jobs(sessions) == jobs


def test_procrastinate_queue_needs_postgresql(tmp_path: Path) -> None:
    from server.api.state import open_state

    with pytest.raises(ConfigError, match="needs PostgreSQL"):
        open_state(fast_settings(tmp_path / "data", queue="procrastinate"))


def test_a_worker_must_wait_longer_than_a_heartbeat(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="must be more than SHOWLAB_WORKER_HEARTBEAT_S"):
        fast_settings(tmp_path, worker_heartbeat_s=10, worker_stalled_s=5)


def test_a_grader_with_an_older_folder_reads_it_again(tmp_path: Path) -> None:
    folder = shutil.copytree(REPO_ASSIGNMENTS / QUICK, tmp_path / QUICK)
    old = load_assignment(folder)
    catalogue = Catalogue({QUICK: old})
    _, old_sha = spec_document(old)
    assert current_assignment(catalogue, QUICK, old_sha) is old
    assert current_assignment(catalogue, QUICK, None) is old
    yaml = folder / "assignment.yaml"
    yaml.write_text(yaml.read_text().replace("title:", "title: Changed -", 1))
    _, new_sha = spec_document(load_assignment(folder))
    assert new_sha != old_sha
    fresh = current_assignment(catalogue, QUICK, new_sha)  # the instructor's change
    assert fresh is not None and catalogue.assignments[QUICK] is fresh
    assert current_assignment(catalogue, QUICK, old_sha) is None  # no longer here


def test_an_artefact_missing_from_the_data_folder_is_a_404_naming_the_worker(
        tmp_path: Path) -> None:
    """A run graded by a worker that wrote its files elsewhere: 404 with the reason, not 500."""
    from fastapi.testclient import TestClient

    from server.api import create_app
    from server.api.state import open_state

    url = f"sqlite:///{tmp_path / 'data' / 'showlab.db'}"
    world = seed_world(url)
    settings = fast_settings(tmp_path / "data", url)
    state, _ = open_state(settings)
    run_id = world.runs["stu_a"][0]
    with transaction(state.sessions) as db:
        db.execute(update(Run).where(Run.id == run_id).values(
            status=RunStatus.DONE, worker="elsewhere:7",
            artefacts={"recording": f"runs/{run_id}/recording.npz"}))
    client = TestClient(create_app(settings, state), raise_server_exceptions=False)
    client.post("/api/v1/auth/login", json={"username": "stu_a", "password": PASSWORD})
    got = client.get(f"/api/v1/runs/{run_id}/recording")
    assert got.status_code == 404
    message = got.json()["error"]["message"]
    assert "elsewhere:7" in message and "SHOWLAB_DATA_DIR" in message


def test_a_grader_that_lost_its_run_stores_no_result(tmp_path: Path, monkeypatch) -> None:
    """The run was re-queued (its grader looked dead) and taken by another grader while the
    first still graded it: the first one's result is dropped, the second attempt keeps it."""
    from server.grading import queue
    from server.grading.loader import load_assignments

    url = f"sqlite:///{tmp_path / 'data' / 'showlab.db'}"
    run_id = seed_world(url).runs["stu_a"][0]
    engine = make_engine(url)
    sessions = make_session_factory(engine)
    assert queue.claim(sessions, "slow:1", run_id) == run_id

    def taken_meanwhile(*_args) -> dict[str, object]:
        with transaction(sessions) as db:
            queue.interrupted(db.get(Run, run_id))  # a sweep re-queues it...
        assert queue.claim(sessions, "other:2", run_id) == run_id  # ...another takes it
        return {"status": RunStatus.DONE, "score": 1.0}

    monkeypatch.setattr(queue, "grade_run", taken_meanwhile)
    got = queue.execute(sessions, load_assignments(REPO_ASSIGNMENTS), tmp_path, run_id)
    assert got == RunStatus.RUNNING
    with transaction(sessions) as db:
        run = db.get(Run, run_id)
        assert (run.status, run.attempts, run.worker, run.score) == (
            RunStatus.RUNNING, 2, "other:2", None)
    engine.dispose()
