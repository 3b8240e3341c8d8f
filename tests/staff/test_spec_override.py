"""A course's edit of its assignment's spec (``server.assignments.overrides``): validated as the
YAML is with nothing stored on error, audit-logged, graded with by new runs (and by runs
queued with it after a reset), left alone by an assignment regrade's folder reload."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
from sqlalchemy import func, select

from server.accounts.regrade import reload_spec
from server.accounts.submissions import create_submission
from server.assignments.overrides import (
    SpecProblems,
    active_override,
    course_assignment,
    edited_assignment,
    reset_spec,
    save_spec,
)
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.models import Assignment, AuditEntry, Run, SpecOverride, User
from server.grading.loader import load_assignment, load_assignments
from server.grading.queue import claim, execute
from server.settings import REPO_ASSIGNMENTS
from tests.server.seed import QUICK, seed_world

SOLUTION = (REPO_ASSIGNMENTS / QUICK / "solution.py").read_text()


@pytest.fixture
def course(tmp_path: Path):
    """(session factory, catalogue, the course's assignment id, data folder)."""
    url = f"sqlite:///{tmp_path / 'data' / 'showlab.db'}"
    world = seed_world(url)
    engine = make_engine(url)
    yield (make_session_factory(engine), load_assignments(REPO_ASSIGNMENTS),
           world.assignments["course-a", QUICK], tmp_path / "data")
    engine.dispose()


def edited(spec: dict, d_safe_m: float = 0.6, safe_weight: float = 50.0) -> dict:
    doc = copy.deepcopy(spec)
    doc["constraints"]["d_safe_m"] = d_safe_m
    next(c for c in doc["rubric"] if c["name"] == "safe")["weight"] = safe_weight
    return doc


def user(db, name: str) -> User:
    return db.scalar(select(User).where(User.username == name))


def test_a_bad_edit_lists_every_problem_and_stores_nothing(course) -> None:
    sessions, catalogue, aid, _ = course
    with transaction(sessions) as db:
        row = db.get(Assignment, aid)
        before = row.spec_sha256
        doc = edited(row.spec, d_safe_m=-1.0, safe_weight=0.0)
        doc["rubric"][1]["check"] = "no_such_figure == 0"
        doc["target"]["spacing_m"] = "wide"
        with pytest.raises(SpecProblems) as caught:
            save_spec(db, catalogue, row, doc, user(db, "instr_a"))
        locs = {loc for loc, _ in caught.value.problems}
        assert {("constraints", "d_safe_m"), ("rubric", 0, "weight"),
                ("target", "spacing_m")} <= locs
        assert row.spec_sha256 == before
        assert db.scalar(select(func.count()).select_from(SpecOverride)) == 0
        doc = edited(row.spec)
        doc["rubric"][1]["check"] = "no_such_figure == 0"   # types fine, the name is not
        with pytest.raises(SpecProblems) as caught:
            save_spec(db, catalogue, row, doc, user(db, "instr_a"))
        assert caught.value.problems == [(("rubric", 1, "check"),
                                          "unknown field 'no_such_figure'")]
        assert row.spec_sha256 == before


def test_new_runs_grade_with_the_edit_and_queued_ones_keep_theirs(course) -> None:
    sessions, catalogue, aid, data_dir = course
    with transaction(sessions) as db:
        row = db.get(Assignment, aid)
        folder_sha = row.spec_sha256
        assert save_spec(db, catalogue, row, edited(row.spec), user(db, "instr_a"))
        assert not save_spec(db, catalogue, row, edited(row.spec), user(db, "instr_a"))
        assert active_override(db, row) is not None and row.max_score == 110
        entry = db.scalar(select(AuditEntry).where(AuditEntry.action == "assignment.spec"))
        assert entry.detail["changed"] == ["constraints", "rubric"] and entry.actor == "instr_a"
        assert course_assignment(catalogue, row).spec.constraints.d_safe_m == 0.6
        sub = create_submission(db, row, user(db, "stu_a2"), SOLUTION)
        runs = {r.scenario: r.id for r in sub.runs}
        edited_sha = row.spec_sha256
        assert edited_sha != folder_sha
    assert claim(sessions, "tests", runs["calm"]) == runs["calm"]
    execute(sessions, catalogue, data_dir, runs["calm"])
    with transaction(sessions) as db:
        run = db.get(Run, runs["calm"])
        assert run.status.value == "done", run.failure_reason
        assert run.report["params"]["d_safe_m"] == 0.6 and run.max_score == 110
        row = db.get(Assignment, aid)
        assert reset_spec(db, catalogue, row, user(db, "instr_a"))
        assert (row.spec_sha256, row.max_score, active_override(db, row)) == (
            folder_sha, 100, None)
        queued = edited_assignment(db, catalogue, aid, QUICK, edited_sha)
        assert queued.spec.constraints.d_safe_m == 0.6   # the slow-link run still queued
        assert edited_assignment(db, catalogue, aid, QUICK, folder_sha) is None


def test_an_assignment_regrade_reloads_the_folder_but_keeps_the_edit(course) -> None:
    sessions, catalogue, aid, _ = course
    with transaction(sessions) as db:
        row = db.get(Assignment, aid)
        save_spec(db, catalogue, row, edited(row.spec), user(db, "instr_a"))
        edited_sha = row.spec_sha256
        assert not reload_spec(db, catalogue, REPO_ASSIGNMENTS, row)
        assert row.spec_sha256 == edited_sha and row.spec["constraints"]["d_safe_m"] == 0.6
        folder = load_assignment(REPO_ASSIGNMENTS / QUICK)
        assert folder.spec.constraints.d_safe_m == 1.0   # the YAML itself is untouched


def test_the_api_reads_edits_and_resets_the_spec(tmp_path: Path) -> None:
    from fastapi.testclient import TestClient

    from server.api import create_app
    from tests.server.conftest import fast_settings
    from tests.server.seed import PASSWORD

    url = f"sqlite:///{tmp_path / 'data' / 'showlab.db'}"
    aid = seed_world(url).assignments["course-a", QUICK]
    app = create_app(fast_settings(tmp_path / "data", url))

    def client(name: str) -> TestClient:
        c = TestClient(app, raise_server_exceptions=False)
        login = c.post("/api/v1/auth/login", json={"username": name, "password": PASSWORD})
        assert login.status_code == 200, login.text
        c.headers["X-CSRF-Token"] = login.json()["csrf_token"]
        return c

    path = f"/api/v1/assignments/{aid}/spec"
    instr, ta, student = client("instr_a"), client("ta_a"), client("stu_a")
    got = instr.get(path).json()
    assert (got["source"], got["graded_submissions"], got["saved_by"]) == ("folder", 1, None)
    assert ta.get(path).status_code == 200 and student.get(path).status_code == 404
    bad = instr.put(path, json={"spec": edited(got["spec"], d_safe_m=0.0)})
    assert bad.status_code == 422 and bad.json()["error"]["code"] == "invalid_input"
    assert bad.json()["error"]["detail"][0]["loc"] == ["constraints", "d_safe_m"]
    assert ta.put(path, json={"spec": edited(got["spec"])}).status_code == 403
    assert instr.get(path).json()["sha256"] == got["sha256"]   # nothing stored
    saved = instr.put(path, json={"spec": edited(got["spec"])}).json()
    assert (saved["source"], saved["saved_by"], saved["max_score"]) == ("course", "instr_a", 110)
    assert instr.get(f"/api/v1/assignments/{aid}").json()["constraints"]["d_safe_m"] == 0.6
    reset = instr.delete(path).json()
    assert (reset["source"], reset["sha256"]) == ("folder", got["sha256"])


def test_a_live_scenario_session_flies_and_scores_with_the_courses_edit(course) -> None:
    from client_api.protocol import OpenSession
    from server.sessions.shows import live_show

    sessions, catalogue, aid, _ = course
    with transaction(sessions) as db:
        row = db.get(Assignment, aid)
        doc = edited(row.spec)
        doc["constraints"]["time_limit_s"] = 45.0
        save_spec(db, catalogue, row, doc, user(db, "instr_a"))
        show = live_show(db, catalogue, user(db, "stu_a"),
                         OpenSession(assignment=aid, scenario="calm"), 600.0)
        assert show.config.time_limit_s == 45.0
        assert show.assignment.spec.constraints.d_safe_m == 0.6   # scored with the edit
