"""The run queue on each database: concurrent claims take every queued run exactly once;
recovery re-queues a run interrupted once and fails one interrupted twice; and through a real
server, a SIGKILL during grading loses nothing and the interrupted run is retried."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
from sqlalchemy import select

from server.accounts.courses import create_course, enrol
from server.accounts.users import create_user
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.models import (
    Assignment,
    Course,
    CourseRole,
    Run,
    RunStatus,
    ScenarioVisibility,
    Submission,
)
from server.grading.queue import claim, recover
from tests.server.live import seeded_server
from tests.server.seed import PASSWORD, SUBMITTERS


def _submission_with_runs(db, hasher, n: int, **run_fields) -> list[int]:
    from server.accounts.assignments import create_assignment
    from server.grading.loader import load_assignments
    from server.settings import REPO_ASSIGNMENTS

    course = db.scalar(select(Course)) or create_course(db, "c", "C")
    user = create_user(db, hasher, f"u{n}{len(run_fields)}", password=PASSWORD)
    enrol(db, course, user, CourseRole.STUDENT)
    loaded = load_assignments(REPO_ASSIGNMENTS).assignments["crossing_swap"]
    a = db.scalar(select(Assignment)) or create_assignment(db, course, loaded, published=True)
    sub = Submission(assignment_id=a.id, user_id=user.id, version=1, script="pass",
                     sha256="0" * 64)
    db.add(sub)
    db.flush()
    runs = [Run(submission_id=sub.id, scenario=f"s{i}", visibility=ScenarioVisibility.TEST,
                **run_fields) for i in range(n)]
    db.add_all(runs)
    db.flush()
    return [r.id for r in runs]


def test_concurrent_claims_take_each_run_once(db_factory, hasher) -> None:
    with transaction(db_factory) as db:
        queued = set(_submission_with_runs(db, hasher, 24))
    taken: list[int] = []
    lock = threading.Lock()

    def worker(name: str) -> None:
        while (run_id := claim(db_factory, name)) is not None:
            with lock:
                taken.append(run_id)

    threads = [threading.Thread(target=worker, args=(f"w{i}",)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert sorted(taken) == sorted(queued)  # every run once, none twice
    with transaction(db_factory) as db:
        rows = db.scalars(select(Run)).all()
        assert {(r.status, r.attempts) for r in rows} == {(RunStatus.RUNNING, 1)}
        assert all(r.worker and r.started_at for r in rows)


def test_recover_retries_once_then_fails(db_factory, hasher) -> None:
    with transaction(db_factory) as db:
        once = _submission_with_runs(db, hasher, 2, status=RunStatus.RUNNING, attempts=1)
        twice = _submission_with_runs(db, hasher, 1, status=RunStatus.RUNNING, attempts=2)
        waiting = _submission_with_runs(db, hasher, 3)
    assert recover(db_factory) == (2, 1)
    with transaction(db_factory) as db:
        status = {r.id: r for r in db.scalars(select(Run)).all()}
        assert {status[i].status for i in once + waiting} == {RunStatus.QUEUED}
        failed = status[twice[0]]
        assert failed.status == RunStatus.FAILED and "stopped twice" in failed.failure_reason
    assert recover(db_factory) == (0, 0)


def _running(url: str, timeout_s: float = 60.0) -> list[Run]:
    """The runs being graded, once there is one."""
    deadline = time.monotonic() + timeout_s
    while not (running := [r for r in _runs(url).values() if r.status == RunStatus.RUNNING]):
        assert time.monotonic() < deadline, "no run started"
        time.sleep(0.05)
    return running


def _runs(url: str) -> dict[int, Run]:
    engine = make_engine(url)
    try:
        with transaction(make_session_factory(engine)) as db:
            return {r.id: r for r in db.scalars(select(Run)).all()}
    finally:
        engine.dispose()


@pytest.mark.parametrize("kind", ["sqlite", "postgresql"])
def test_killed_server_loses_nothing_and_retries(kind: str, tmp_path: Path) -> None:
    """SIGKILL while a run is graded: at restart the queued runs are still queued, the
    interrupted one is graded again (attempt 2), and every run finishes."""
    with seeded_server(kind, tmp_path, SHOWLAB_WORKERS="1") as (live, world):
        url = live.env["SHOWLAB_DATABASE_URL"]
        running = _running(url)
        live.kill()
        before = _runs(url)
        interrupted = running[0].id
        assert before[interrupted].status == RunStatus.RUNNING
        assert sum(r.status == RunStatus.QUEUED for r in before.values()) >= 2
        live.env["SHOWLAB_WORKERS"] = "2"
        live.start()
        with live.token_client("admin", PASSWORD) as admin:
            deadline = time.monotonic() + 120
            for name in SUBMITTERS:
                while admin.get(f"/submissions/{world.submissions[name]}").json()[
                        "status"] != "done":
                    assert time.monotonic() < deadline, "the runs did not finish"
                    time.sleep(0.2)
            retried = admin.get(f"/runs/{interrupted}").json()
        after = _runs(url)
        assert set(after) == set(before)
        assert {r.status for r in after.values()} == {RunStatus.DONE}
        assert retried["attempts"] == 2 and retried["status"] == "done"


def test_a_server_stopped_by_sigterm_finishes_the_run_it_grades(tmp_path: Path) -> None:
    """SIGTERM (docker compose stop, systemd) while a run is graded: the server stops its
    workers in its shutdown, so that run finishes (uvicorn ends the process with the signal
    after its shutdown: code after uvicorn.run never runs then)."""
    with seeded_server("sqlite", tmp_path, SHOWLAB_WORKERS="1") as (live, _):
        url = live.env["SHOWLAB_DATABASE_URL"]
        running = _running(url)
        live.stop()
        assert "Finished server process" in live.output
        after = _runs(url)
    assert after[running[0].id].status == RunStatus.DONE
    assert any(r.status == RunStatus.QUEUED for r in after.values())  # the rest wait

