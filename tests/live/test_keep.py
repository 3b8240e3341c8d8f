"""A kept live session of an assignment's scenario becomes a run of the user's: a live
submission of the script's text with one finished run, scored as the grader scores it,
served by ``/api/v1/runs/{id}`` and the run page like any graded run, and ignored by the
gradebook and the submission limit (practice)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import httpx
import pytest
from sqlalchemy import select
from sqlalchemy.orm import Session as DbSession

from planner.recording import Recording
from server.accounts.gradebook import build_gradebook
from server.accounts.submissions import check_limit
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.models import Assignment, Course, Run, Submission, SubmissionKind, User
from server.grading.loader import load_assignment
from server.settings import REPO_ASSIGNMENTS
from tests.live.test_flight import client_env, fly_client
from tests.server.seed import QUICK

#: A student with no graded submission in the seed.
STUDENT = "stu_a2"


@pytest.fixture(scope="module")
def kept(server, tmp_path_factory):
    """The solution flown live on the ``calm`` scenario with keep: (session, solution text)."""
    token, _ = server.token(STUDENT)
    solution = load_assignment(REPO_ASSIGNMENTS / QUICK).folder / "solution.py"
    script = tmp_path_factory.mktemp("keep") / "my_swap.py"
    script.write_text(solution.read_text())
    env = client_env(server, token, SHOWLAB_ASSIGNMENT=str(server.world.assignments[
        "course-a", QUICK]), SHOWLAB_SCENARIO="calm", SHOWLAB_SPEED="0", SHOWLAB_KEEP="1")
    flown = fly_client(script, env)
    assert flown.returncode == 0, flown.stderr
    with server.bearer(STUDENT) as c:
        session = c.get("/sessions").json()["items"][0]
    return session, script.read_text()


def test_a_kept_scenario_session_is_a_live_submission_of_the_scripts_text(server, kept):
    session, text = kept
    assert session["status"] == "finished" and session["run_id"] is not None
    with _db(server) as db:
        run = db.get(Run, session["run_id"])
        sub = db.get(Submission, run.submission_id)
        assert sub.kind == SubmissionKind.LIVE and sub.script == text
        assert sub.user_id == db.scalar(select(User.id).where(User.username == STUDENT))
        assert (run.status.value, run.scenario, run.attempts) == ("done", "calm", 1)
        assert run.score == pytest.approx(session["score"]) and run.criteria
        assert set(run.artefacts) >= {"recording", "report", "output"}
        for path in run.artefacts.values():
            assert (server.data_dir / path).is_file()


def test_the_runs_api_and_the_run_page_serve_a_live_run(server, kept, tmp_path):
    session, _ = kept
    run_id = session["run_id"]
    with server.login(STUDENT) as c:
        got = c.get(f"/runs/{run_id}").json()
        assert got["status"] == "done" and got["score"] == pytest.approx(session["score"])
        assert got["criteria"] and got["report"]["drones"] > 0
        assert c.get(f"/submissions/{got['submission_id']}").json()["kind"] == "live"
        recording = c.get(f"/runs/{run_id}/recording")
        assert recording.status_code == 200
        assert c.get(f"/runs/{run_id}/report").status_code == 200
        assert c.get(f"/runs/{run_id}/output").status_code == 200
        with httpx.Client(base_url=server.url, cookies=c.cookies) as web:
            page = web.get(f"/runs/{run_id}")
            mine = web.get(f"/assignments/{server.world.assignments['course-a', QUICK]}")
        assert page.status_code == 200 and "calm" in page.text
        assert "live practice</span>" in mine.text   # the history marks the live submission
    (tmp_path / "r.npz").write_bytes(recording.content)
    meta = Recording.load(tmp_path / "r.npz").meta
    assert meta["scenario"] == "calm" and meta["script"]["name"] == "my_swap.py"
    with server.bearer("stu_b") as other:
        assert other.get(f"/runs/{run_id}").status_code == 404


def test_live_submissions_count_neither_in_the_gradebook_nor_against_the_limit(server, kept):
    with _db(server) as db:
        user = db.scalar(select(User).where(User.username == STUDENT))
        row = db.get(Assignment, server.world.assignments["course-a", QUICK])
        row.submission_limit = 1
        check_limit(db, row, user)  # the live submission is not one of the limit's
        book = build_gradebook(db, db.get(Course, row.course_id))
        assert (user.id, row.id) not in book.entries
        db.rollback()


@contextmanager
def _db(server) -> Iterator[DbSession]:
    """A transaction on the server's database."""
    engine = make_engine(server.database_url)
    try:
        with transaction(make_session_factory(engine)) as db:
            yield db
    finally:
        engine.dispose()
