"""A worker's own grading process: it grades a run as this process would (same columns,
artefacts written), in another process; a process that dies mid-run fails only that run and
the next run gets a new one; it is killed when the thread that started it ends."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest

from server.db.models import RunStatus
from server.grading.grader_process import GRADER_DIED, GraderProcess
from server.grading.loader import load_assignment
from server.grading.queue import grade_run
from server.settings import REPO_ASSIGNMENTS
from tests.runner.conftest import needs_bwrap

pytestmark = needs_bwrap
LAND = "from client_api import current_show\ncurrent_show().connect(0).takeoff(1.0)\n"
SLOW = "import time\ntime.sleep(60)\n"


@pytest.fixture(scope="module")
def loaded():
    return load_assignment(REPO_ASSIGNMENTS / "lit_shape")


def _wait_started(process: GraderProcess, timeout_s: float = 60.0) -> int:
    deadline = time.monotonic() + timeout_s
    while process.pid is None:
        assert time.monotonic() < deadline, "the grading process did not start"
        time.sleep(0.05)
    return process.pid


def test_grades_like_this_process_in_another(loaded, tmp_path: Path) -> None:
    scenario = loaded.spec.scenarios[0].name
    process = GraderProcess()
    try:
        there = process.grade(loaded, scenario, LAND, "v1.py", tmp_path / "a", 1, "auto")
        pid = process.pid
        assert pid is not None and pid != os.getpid()
        again = process.grade(loaded, scenario, LAND, "v1.py", tmp_path / "a", 2, "auto")
        assert process.pid == pid  # one process serves run after run
    finally:
        process.close()
    assert process.pid is None
    here = grade_run(loaded, scenario, LAND, "v1.py", tmp_path / "b", 1, "auto")
    assert there["status"] == here["status"] == RunStatus.DONE
    for key in ("score", "max_score", "criteria", "failure_reason"):
        assert there[key] == here[key] == again[key]
    assert there["report"] == here["report"]  # the same flight, bit for bit
    assert set(there["artefacts"]) == set(here["artefacts"])
    for rel in there["artefacts"].values():
        assert (tmp_path / "a" / rel).is_file()


def test_a_process_that_dies_fails_only_its_run(loaded, tmp_path: Path) -> None:
    scenario = loaded.spec.scenarios[0].name
    process = GraderProcess()
    try:
        got: dict = {}
        grading = threading.Thread(target=lambda: got.update(process.grade(
            loaded, scenario, SLOW, "v1.py", tmp_path, 1, "auto")))
        grading.start()
        pid = _wait_started(process)
        time.sleep(1.0)
        os.kill(pid, signal.SIGKILL)
        grading.join(60)
        assert got == {"status": RunStatus.FAILED, "failure_reason": GRADER_DIED}
        assert process.pid is None
        after = process.grade(loaded, scenario, LAND, "v2.py", tmp_path, 2, "auto")
        assert after["status"] == RunStatus.DONE and process.pid not in (None, pid)
    finally:
        process.close()


def test_it_dies_with_the_thread_that_started_it(loaded, tmp_path: Path) -> None:
    scenario = loaded.spec.scenarios[0].name
    process = GraderProcess()
    started = threading.Event()

    def worker() -> None:  # grades once, then ends without closing its process
        process.grade(loaded, scenario, LAND, "v1.py", tmp_path, 1, "auto")
        started.set()

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join(120)
    assert started.is_set()
    child = process._process
    assert child is not None
    child.join(30)
    assert child.exitcode == -signal.SIGKILL
