"""Assignments in the server, in-process: the folders loaded at start (a bad one logged with
its line and skipped, the server up all the same), the demo course's five assignments,
instructors creating and editing them through the API (audit-logged), and the policy
arithmetic (late days, the capped penalty, release and score visibility)."""

from __future__ import annotations

import logging
import shutil
from datetime import UTC, datetime, timedelta

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from server.accounts.assignments import (
    create_assignment,
    is_released,
    late_days,
    late_factor,
    released,
    scores_visible,
)
from server.accounts.courses import create_course
from server.api import create_app
from server.api.state import open_state
from server.db.engine import transaction
from server.db.models import Assignment, AuditEntry
from server.grading.loader import load_assignment
from server.settings import REPO_ASSIGNMENTS
from tests.server.conftest import fast_settings
from tests.server.seed import PASSWORD, QUICK, seed_world


def test_a_bad_assignment_is_logged_and_skipped(tmp_path, caplog) -> None:
    root = tmp_path / "assignments"
    shutil.copytree(REPO_ASSIGNMENTS / QUICK, root / QUICK)
    shutil.copytree(REPO_ASSIGNMENTS / QUICK, root / "broken")
    yaml = root / "broken" / "assignment.yaml"
    yaml.write_text(yaml.read_text().replace("drones: 8", "drones: eight"))
    settings = fast_settings(tmp_path / "data", assignments_dir=root)
    with caplog.at_level(logging.ERROR, logger="showlab.server"):
        state, logins = open_state(settings)
    assert list(state.catalogue.assignments) == [QUICK]
    assert "broken/assignment.yaml:" in caplog.text and "drones" in caplog.text
    with transaction(state.sessions) as db:  # the demo course got the good one
        assert [a.slug for a in db.scalars(select(Assignment))] == [QUICK]
    assert logins
    assert TestClient(create_app(settings, state)).get("/api/v1/healthz").status_code == 200


def test_demo_course_has_the_five_assignments(tmp_path) -> None:
    settings = fast_settings(tmp_path / "data")
    state, logins = open_state(settings)
    client = TestClient(create_app(settings, state))
    alice = next(x for x in logins if x.username == "alice")
    client.post("/api/v1/auth/login", json={"username": "alice", "password": alice.password})
    course = client.get("/api/v1/courses").json()["items"][0]["id"]
    listed = client.get(f"/api/v1/courses/{course}/assignments").json()
    assert {a["slug"] for a in listed["items"]} == {
        "lit_shape", "grid_to_ring", "crossing_swap", "link_dropouts", "follower_law"}


def _login(client: TestClient, name: str) -> dict[str, str]:
    answer = client.post("/api/v1/auth/login", json={"username": name, "password": PASSWORD})
    return {"X-CSRF-Token": answer.json()["csrf_token"]}


def test_instructors_create_and_edit_assignments(tmp_path, database_url) -> None:
    settings = fast_settings(tmp_path / "data", database_url=database_url, demo=False)
    world = seed_world(settings.database)
    state, _ = open_state(settings)
    client = TestClient(create_app(settings, state))
    csrf = _login(client, "instr_a")
    course = world.courses["course-a"]
    made = client.post(f"/api/v1/courses/{course}/assignments", headers=csrf, json={
        "slug": "grid_to_ring", "due_at": "2027-01-10T12:00:00Z", "submission_limit": 3})
    assert made.status_code == 201, made.text
    body = made.json()
    assert (body["published"], body["submission_limit"]) == (False, 3)
    assert "ring" in body["readme"].lower() and body["drones"] == 16
    unknown = client.post(f"/api/v1/courses/{course}/assignments", headers=csrf,
                          json={"slug": "nope"})
    assert unknown.status_code == 422 and "loaded:" in unknown.json()["error"]["message"]
    bad = client.patch(f"/api/v1/assignments/{body['id']}", headers=csrf,
                       json={"release_at": "2027-02-01T00:00:00Z"})
    assert bad.status_code == 422 and "due_at" in bad.json()["error"]["message"]
    edited = client.patch(f"/api/v1/assignments/{body['id']}", headers=csrf,
                          json={"published": True, "submission_limit": None})
    assert edited.status_code == 200
    assert (edited.json()["published"], edited.json()["submission_limit"]) == (True, None)
    with transaction(state.sessions) as db:
        entries = [(e.action, e.detail) for e in db.scalars(
            select(AuditEntry).where(AuditEntry.action.like("assignment.%"))
            .order_by(AuditEntry.id))]
    assert entries == [("assignment.create", {"slug": "grid_to_ring"}),
                       ("assignment.update", {"changed": {"published": [False, True],
                                                          "submission_limit": [3, None]}})]


def test_policy_arithmetic() -> None:
    now = datetime.now(UTC)
    row = Assignment(due_at=now, late_penalty_per_day=0.1, late_penalty_cap=0.25,
                     published=True, release_at=None, scores_published=True)
    assert late_days(row.due_at, now) == 0
    assert late_days(row.due_at, now + timedelta(seconds=1)) == 1
    assert late_days(row.due_at, now + timedelta(days=2, seconds=1)) == 3
    assert [late_factor(row, d) for d in (0, 1, 2, 5)] == pytest.approx([1, 0.9, 0.8, 0.75])
    assert scores_visible(row, now) and not scores_visible(row, now - timedelta(seconds=1))


def test_released_is_one_rule_for_one_assignment_and_for_lists(db_factory) -> None:
    now = datetime.now(UTC)
    with transaction(db_factory) as db:
        course = create_course(db, "rel", "Rel")
        row = create_assignment(db, course, load_assignment(REPO_ASSIGNMENTS / QUICK))
        for published, release_at, expected in (
                (False, None, False), (True, None, True),
                (True, now + timedelta(hours=1), False), (True, now, True),
                (False, now - timedelta(hours=1), False)):
            row.published, row.release_at = published, release_at
            listed = db.scalars(select(Assignment.id).where(released(now))).all()
            assert is_released(row, now) is expected
            assert listed == ([row.id] if expected else [])
