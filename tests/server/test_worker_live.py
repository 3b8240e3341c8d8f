"""``showlab worker`` processes against a real PostgreSQL server: a server on the
procrastinate queue (no graders of its own) and two workers grade every run exactly once
between them; a worker killed mid-run has its run retried by the other; SIGTERM lets a
worker finish its run and exit 0; against SQLite a worker refuses with the reason."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import text

from server.db.engine import make_engine
from server.db.models import Run, RunStatus
from tests.server.conftest import fresh_postgres_database
from tests.server.live import FAST_HASHING, ROOT, LiveServer
from tests.server.seed import PASSWORD, QUICK, seed_world
from tests.server.test_queue import _runs

#: A worker is dead after 5 s of silence (a loaded 2-core machine delays a beat by seconds);
#: heartbeats (and sweeps) every second.
QUEUE_ENV = {"SHOWLAB_QUEUE": "procrastinate", "SHOWLAB_WORKER_HEARTBEAT_S": "1",
             "SHOWLAB_WORKER_STALLED_S": "5"}
STARTER = (ROOT / "assignments" / QUICK / "starter.py").read_text()
#: The starter after 6 s of wall clock: a run slow enough to be caught while it runs, and
#: longer than a worker may stay silent (so a drain that stopped beating would be caught).
SLOW = "import time\ntime.sleep(6)\n" + STARTER


class Worker:
    """A ``showlab worker`` subprocess; ``name`` is what it writes in ``runs.worker``."""

    def __init__(self, env: dict[str, str], log: Path) -> None:
        self.log = log
        with open(log, "a") as out:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "server.cli", "worker", "--concurrency", "1"],
                cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT, text=True)
        self.name = f"{os.uname().nodename}:{self.proc.pid}"

    @property
    def output(self) -> str:
        return self.log.read_text()

    def end(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(30)


def _wait(url: str, ready, what: str, timeout_s: float = 90.0) -> dict[int, Run]:
    deadline = time.monotonic() + timeout_s
    while not ready(runs := _runs(url)):
        assert time.monotonic() < deadline, f"{what} in {timeout_s} s: " + ", ".join(
            f"{r.id}:{r.status.value}/{r.attempts}/{r.worker}" for r in runs.values())
        time.sleep(0.1)
    return runs


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[tuple[str, LiveServer, list[Worker]]]:
    """A seeded PostgreSQL database, its server on the procrastinate queue and two
    workers sharing the server's data folder; everything ended afterwards."""
    with fresh_postgres_database() as url:
        seed_world(url)
        server = LiveServer(tmp_path / "data", url, **QUEUE_ENV).start()
        workers = [Worker(server.env, tmp_path / f"worker{i}.log") for i in range(2)]
        try:
            yield url, server, workers
        finally:
            for w in workers:
                w.end()
            server.stop()


def _submit(server: LiveServer, script: str, n: int = 1) -> list[int]:
    with server.token_client("stu_a", PASSWORD) as stu:
        aid = next(a["id"] for a in stu.get(f"/courses/{_course(stu)}/assignments").json()[
            "items"] if a["slug"] == QUICK)
        made = [stu.post(f"/assignments/{aid}/submissions", json={"script": script})
                for _ in range(n)]
    assert all(m.status_code == 201 for m in made), [m.text for m in made]
    return [r["id"] for m in made for r in m.json()["runs"]]


def _course(stu) -> int:
    return stu.get("/courses").json()["items"][0]["id"]


def test_two_workers_grade_each_run_once_and_survive_a_kill(cluster) -> None:
    url, server, workers = cluster
    names = {w.name for w in workers}
    # the seed's 4 runs were queued with no job (no queue hook then): a sweep gives them one
    submitted = _submit(server, STARTER)
    runs = _wait(url, lambda rs: all(r.status == RunStatus.DONE for r in rs.values()),
                 "not every run done")
    assert set(submitted) <= set(runs) and len(runs) == 6
    assert all(r.attempts == 1 for r in runs.values())  # each graded once
    assert {r.worker for r in runs.values()} == names  # by both workers
    graded = [line for w in workers for line in w.output.splitlines() if ": done (" in line]
    assert len(graded) == len(runs)
    with server.token_client("stu_a", PASSWORD) as stu:  # artefacts through the API
        some = submitted[0]
        assert stu.get(f"/runs/{some}/recording").status_code == 200
        assert stu.get(f"/runs/{some}/report").json()["script"]

    # SIGKILL the worker holding a slow run: the other worker retries it (attempt 2)
    slow = set(_submit(server, SLOW))
    held = _wait(url, lambda rs: any(rs[i].status == RunStatus.RUNNING for i in slow),
                 "no slow run started")
    victim_run = next(held[i] for i in slow if held[i].status == RunStatus.RUNNING)
    victim = next(w for w in workers if w.name == victim_run.worker)
    survivor = next(w for w in workers if w is not victim)
    victim.proc.send_signal(signal.SIGKILL)
    victim.proc.wait(10)
    runs = _wait(url, lambda rs: all(rs[i].status == RunStatus.DONE for i in slow),
                 "the slow runs did not finish")
    assert runs[victim_run.id].attempts == 2 and runs[victim_run.id].worker == survivor.name
    assert f"run {victim_run.id}: its worker stopped" in survivor.output

    # SIGTERM while it grades: the survivor finishes that run, takes no other, exits 0
    last = set(_submit(server, SLOW))
    held = _wait(url, lambda rs: any(rs[i].status == RunStatus.RUNNING for i in last),
                 "no run started")
    survivor.proc.send_signal(signal.SIGTERM)
    assert survivor.proc.wait(60) == 0
    runs = _runs(url)
    statuses = sorted((runs[i].status.value, runs[i].attempts) for i in last)
    assert statuses == [("done", 1), ("queued", 0)], statuses  # not taken from it meanwhile
    assert "its worker stopped" not in survivor.output.split("Stop requested")[-1]
    engine = make_engine(url)
    try:
        with engine.connect() as conn:  # the queued one still has its job, for a worker
            waiting = conn.scalar(text(
                "SELECT count(*) FROM procrastinate_jobs WHERE status = 'todo'"))
    finally:
        engine.dispose()
    assert waiting == 1


def test_worker_refuses_sqlite(tmp_path: Path) -> None:
    env = {**os.environ, **FAST_HASHING, "SHOWLAB_DATA_DIR": str(tmp_path / "data"),
           "SHOWLAB_DATABASE_URL": "", "SHOWLAB_QUEUE": "procrastinate"}
    done = subprocess.run([sys.executable, "-m", "server.cli", "worker"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "showlab worker needs PostgreSQL" in done.stderr
    assert "showlab serve --workers N" in done.stderr


def test_serve_grades_jobs_itself_only_when_asked(tmp_path: Path) -> None:
    """On the procrastinate queue ``showlab serve`` grades with ``--workers N`` /
    ``SHOWLAB_WORKERS`` (one job worker in the server process), and stops cleanly."""
    with fresh_postgres_database() as url:
        seed_world(url)
        engine = make_engine(url)
        with engine.begin() as conn:  # only the runs submitted below, to keep it short
            conn.execute(text("UPDATE runs SET status = 'cancelled'"))
        engine.dispose()
        server = LiveServer(tmp_path / "data", url, **QUEUE_ENV, SHOWLAB_WORKERS="1").start()
        try:
            submitted = set(_submit(server, STARTER))
            runs = _wait(url, lambda rs: all(rs[i].status == RunStatus.DONE
                                             for i in submitted), "not graded by the server")
            assert {runs[i].worker for i in submitted} == {
                f"{os.uname().nodename}:{server.proc.pid}"}
        finally:
            server.stop()
        assert "Traceback" not in server.output
