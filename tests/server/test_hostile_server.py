"""The hostile scripts (tests/hostile_scripts.py) submitted by students to a real server —
uvicorn on loopback, a temporary data folder, two grading workers, the bubblewrap sandbox —
all at once, with one honest submission among them. Each hostile run ends with what the
student can read through the API (status, failure reason, output); the honest one gets full
marks, and ``GET /api/v1/healthz`` answers throughout.

The test assignment is one drone with an 8 s wall-clock limit (small, so the endless runs end
soon); its rubric gives full marks to a script that takes off and lands without error.
"""

from __future__ import annotations

import textwrap
import threading
from pathlib import Path

import httpx
import pytest
from argon2 import PasswordHasher

from server.accounts.assignments import create_assignment
from server.accounts.courses import create_course, enrol
from server.accounts.users import create_user
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.migrate import upgrade
from server.db.models import CourseRole, UserRole
from server.grading.loader import load_assignment
from tests import hostile_scripts as hostile
from tests.runner.conftest import live_pids_with, needs_bwrap
from tests.server.live import LiveServer, wait_for

pytestmark = needs_bwrap

PASSWORD = "password-for-tests"
SECRET = "hunter2-server-secret"
WALL_S = 8
HONEST = "from client_api import connect\nd = connect(0)\nd.takeoff(1.0)\nd.land()\n"
ASSIGNMENT = textwrap.dedent(f"""
    title: Hostile
    summary: One drone takes off and lands.
    drones: 1
    target: {{file: target.csv, spacing_m: 1.0}}
    constraints: {{fidelity: kinematic, time_limit_s: 20, wall_limit_s: {WALL_S}}}
    scenarios:
      - {{name: calm, kind: validation, seed: 1}}
    rubric:
      - {{name: landed, weight: 50, check: warning_codes excludes not_landed}}
      - {{name: script-ok, weight: 50, check: script.outcome == "ok"}}
""")


def make_assignment(folder: Path) -> Path:
    folder.mkdir(parents=True)
    (folder / "assignment.yaml").write_text(ASSIGNMENT)
    (folder / "target.csv").write_text("x,y,z\n0,0,1\n")
    (folder / "README.md").write_text("# Hostile\n")
    for name in ("starter.py", "solution.py"):
        (folder / name).write_text(HONEST)
    return folder


def seed(url: str, folder: Path) -> int:
    """An instructor, students ``mallory`` and ``alice`` in one course with the published
    test assignment; returns the assignment's id."""
    engine = make_engine(url)
    upgrade(engine)
    hasher = PasswordHasher(time_cost=1, memory_cost=64, parallelism=1)
    with transaction(make_session_factory(engine)) as db:
        course = create_course(db, "hostile", "Hostile")
        for name, role in (("teacher", CourseRole.INSTRUCTOR), ("mallory", CourseRole.STUDENT),
                           ("alice", CourseRole.STUDENT)):
            user = create_user(db, hasher, name, password=PASSWORD, role=UserRole.INSTRUCTOR
                               if role is CourseRole.INSTRUCTOR else UserRole.STUDENT)
            enrol(db, course, user, role)
        aid = create_assignment(db, course, load_assignment(folder), published=True).id
    engine.dispose()
    return aid


class HealthWatch:
    """Polls ``/healthz`` every 0.2 s in a thread; ``failures`` lists what was not a 200."""

    def __init__(self, url: str) -> None:
        self.url, self.failures, self.checks = f"{url}/api/v1/healthz", [], 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)

    def _poll(self) -> None:
        while not self._stop.wait(0.2):
            try:
                answer = httpx.get(self.url, timeout=5.0)
                if answer.status_code != 200:
                    self.failures.append(answer.status_code)
            except httpx.TransportError as exc:
                self.failures.append(repr(exc))
            self.checks += 1

    def __enter__(self) -> HealthWatch:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


@pytest.fixture
def listeners(tmp_path: Path):
    """The socket script and the connections its targets accepted."""
    sockets = tmp_path / "sockets"
    sockets.mkdir()
    with hostile.socket_targets(sockets, "showlab-hostile-server") as found:
        yield found


def test_hostile_submissions_are_contained_and_the_server_carries_on(tmp_path, listeners):
    data = tmp_path / "data"
    url = f"sqlite:///{data / 'showlab.db'}"
    aid = seed(url, make_assignment(tmp_path / "assignments" / "hostile"))
    socket_script, accepted = listeners
    server = LiveServer(data, url, SHOWLAB_WORKERS="2", SHOWLAB_DEMO="0",
                        SHOWLAB_ASSIGNMENTS_DIR=str(tmp_path / "assignments"),
                        SHOWLAB_HOSTILE_SECRET=SECRET).start()
    try:
        with server.token_client("alice", PASSWORD) as alice, \
                server.token_client("mallory", PASSWORD) as mallory, \
                HealthWatch(server.url) as health:
            honest = submit(alice, aid, HONEST)
            others = [str(data / "showlab.db"), str(data / "runs" / str(honest["runs"][0]["id"])
                                                    / "output.txt"), str(data / "runs")]
            scripts = {
                "files": hostile.read_files(others), "environment": hostile.READ_ENVIRONMENT,
                "sockets": socket_script, "fork bomb": hostile.FORK_BOMB,
                "memory": hostile.ALLOCATE_TOO_MUCH, "endless loop": hostile.ENDLESS_LOOP,
                "detached child": hostile.DETACHED_CHILD,
                "gigabytes": hostile.PRINT_GIGABYTES, "disk": hostile.FILL_DISK,
                "patched client_api": hostile.TAKEOFF + hostile.PATCH_CLIENT_API}
            # one student's submissions are versioned in order: submitted one by one, graded
            # two at a time by the workers
            made = {name: submit(mallory, aid, text) for name, text in scripts.items()}
            runs = {name: finished(mallory, sub) for name, sub in made.items()}
            runs["honest"] = finished(alice, honest)
            output = {name: mallory.get(f"/runs/{run['id']}/output").text
                      for name, run in runs.items() if name != "honest"}
        assert health.failures == [] and health.checks > 10
    finally:
        server.stop()

    assert runs["honest"]["status"] == "done", runs["honest"]
    assert runs["honest"]["score"] == runs["honest"]["max_score"] == 100.0
    assert Path(others[1]).is_file()  # the other student's output was there to be read

    assert runs["files"]["status"] == "done"
    assert "READ" not in output["files"] and "WROTE" not in output["files"]
    assert output["files"].count("DENIED") == len(others) + 1

    assert SECRET not in output["environment"] and "SHOWLAB_DATABASE_URL" not in \
        output["environment"]
    assert SECRET not in str(runs["environment"]["report"])
    names = eval(output["environment"].split("--- stdout\n")[1].splitlines()[0])  # noqa: S307
    assert set(names) <= hostile.ALLOWED_ENVIRONMENT

    assert "CONNECTED" not in output["sockets"] and output["sockets"].count("REFUSED") == 4
    assert accepted == []

    assert "stopped after" in output["fork bomb"] and runs["fork bomb"]["status"] == "done"
    assert live_pids_with(hostile.FORK_MARKER) == []
    assert live_pids_with(hostile.DETACHED_MARKER) == []
    assert runs["detached child"]["status"] == "done" and "parent leaves" in output[
        "detached child"]

    assert runs["memory"]["status"] == "done" and runs["memory"]["score"] == 50.0
    assert "your script ran out of memory" in runs["memory"]["failure_reason"]

    assert runs["endless loop"]["status"] == "timed_out"
    assert f"after {WALL_S} s of real time" in runs["endless loop"]["failure_reason"]
    assert "looping" in output["endless loop"]

    assert runs["gigabytes"]["status"] in ("done", "timed_out")  # as far as it got in 8 s
    assert "more bytes cut" in output["gigabytes"] and len(output["gigabytes"]) < 70_000

    disk = output["disk"].split("--- stdout\n")[1].splitlines()
    assert disk[0] == "one file: EFBIG" and disk[1].startswith("disk: ENOSPC after")

    patched = runs["patched client_api"]
    assert patched["status"] == "done" and patched["score"] < patched["max_score"]
    assert "only client_api may use the pipe" in patched["failure_reason"]
    assert "the grader refused a message" in output["patched client_api"]


def submit(c: httpx.Client, aid: int, script: str) -> dict:
    made = c.post(f"/assignments/{aid}/submissions", json={"script": script})
    assert made.status_code == 201, made.text
    return made.json()


def finished(c: httpx.Client, sub: dict) -> dict:
    """The submission's one run once it finished (``GET /runs/{id}``)."""
    wait_for(c, f"/submissions/{sub['id']}", lambda s: s["status"] == "done", 180.0)
    return c.get(f"/runs/{sub['runs'][0]['id']}").json()
