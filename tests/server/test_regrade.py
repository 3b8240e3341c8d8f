"""Manual adjustments, extensions and regrading through a real server with grading workers,
on each database: an adjustment lands in the score and the gradebook and shows to the
student with the score; an extension moves one student's late flag and penalty; a rubric
change in the assignment's folder and an assignment regrade re-grade the latest submissions
as a job with progress, the old runs kept as history."""

from __future__ import annotations

import shutil
from datetime import UTC, datetime, timedelta

import httpx
import pytest
from sqlalchemy import select

from server.db.engine import make_engine, make_session_factory, transaction
from server.db.models import AuditEntry
from server.settings import REPO_ASSIGNMENTS
from tests.server.live import seeded_server, wait_for
from tests.server.seed import PASSWORD, QUICK
from tests.server.test_grading_flow import SOLUTION, wait_done


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def server(request, tmp_path_factory):
    """A server grading from a copy of the assignment folders (the tests edit a rubric)."""
    root = tmp_path_factory.mktemp(f"regrade-{request.param}")
    folders = root / "assignments"
    shutil.copytree(REPO_ASSIGNMENTS, folders)
    with seeded_server(request.param, root, SHOWLAB_WORKERS="2",
                       SHOWLAB_ASSIGNMENTS_DIR=str(folders)) as (live, world):
        yield live, world, folders


def wait_job(c: httpx.Client, job_id: int) -> dict:
    def finished(job: dict) -> bool:
        assert job["done"] <= job["total"]
        return job["status"] == "done"
    return wait_for(c, f"/jobs/{job_id}", finished, timeout_s=180.0)


def test_adjustment_counts_and_shows_with_the_score(server) -> None:
    live, world, _ = server
    sid, aid = world.submissions["stu_b"], world.assignments["course-b", QUICK]
    with live.token_client("stu_b", PASSWORD) as stu, \
            live.token_client("instr_b", PASSWORD) as instr:
        before = wait_done(instr, sid)
        assert before["adjustments"] == []
        made = instr.post(f"/submissions/{sid}/adjustments",
                          json={"points": 2.5, "comment": "clear comments in the script"})
        assert made.status_code == 201, made.text
        assert (made.json()["author"], made.json()["points"]) == ("instr_b", 2.5)
        assert instr.post(f"/submissions/{sid}/adjustments",
                          json={"points": 1, "comment": "  "}).status_code == 422
        after = instr.get(f"/submissions/{sid}").json()
        assert after["score"] == pytest.approx(before["score"] + 2.5)
        assert [a["comment"] for a in after["adjustments"]] == ["clear comments in the script"]
        book = instr.get(f"/courses/{world.courses['course-b']}/gradebook").json()
        row = next(r for r in book["students"] if r["username"] == "stu_b")
        assert row["scores"][str(aid)]["score"] == pytest.approx(after["score"])

        hidden = stu.get(f"/submissions/{sid}").json()
        assert hidden["score"] is None and hidden["adjustments"] is None  # test score hidden
        assert instr.patch(f"/assignments/{aid}",
                           json={"scores_published": True}).status_code == 200
        shown = stu.get(f"/submissions/{sid}").json()
        assert shown["score"] == pytest.approx(after["score"])
        assert shown["adjustments"] == after["adjustments"]


def test_moving_the_due_date_recomputes_late_days_and_the_gradebook(server) -> None:
    live, world, _ = server
    sid, aid = world.submissions["stu_b"], world.assignments["course-b", QUICK]
    course = world.courses["course-b"]

    def book_score() -> float:
        book = instr.get(f"/courses/{course}/gradebook").json()
        return next(r for r in book["students"] if r["username"] == "stu_b")["scores"][
            str(aid)]["score"]

    with live.token_client("instr_b", PASSWORD) as instr:
        on_time = wait_done(instr, sid)
        assert (on_time["late"], on_time["late_days"]) == (False, 0)
        submitted = datetime.fromisoformat(on_time["submitted_at"])
        assert instr.patch(f"/assignments/{aid}", json={
            "due_at": (submitted - timedelta(days=1, hours=1)).isoformat(),
            "late_penalty_per_day": 0.25}).status_code == 200
        late = instr.get(f"/submissions/{sid}").json()
        assert (late["late"], late["late_days"]) == (True, 2)
        extra = sum(a["points"] for a in late["adjustments"])
        assert late["score"] == pytest.approx(0.5 * late["raw_score"] + extra)
        assert book_score() == pytest.approx(late["score"])
        assert instr.patch(f"/assignments/{aid}", json={"late_penalty_per_day": 0.1}
                           ).status_code == 200
        assert book_score() == pytest.approx(0.8 * late["raw_score"] + extra)
        assert instr.patch(f"/assignments/{aid}", json={"due_at": None}).status_code == 200
        again = instr.get(f"/submissions/{sid}").json()
        assert (again["late"], again["late_days"]) == (False, 0)
        assert book_score() == pytest.approx(on_time["score"])
    engine = make_engine(live.env["SHOWLAB_DATABASE_URL"])
    with transaction(make_session_factory(engine)) as db:
        moves = [e.detail for e in db.scalars(select(AuditEntry).where(
            AuditEntry.action == "assignment.update", AuditEntry.target_id == aid)
            .order_by(AuditEntry.id))]
    engine.dispose()
    # this test's three PATCHes: due date (1 submission moved), penalty only, due date cleared
    assert [m.get("late_days_changed") for m in moves[-3:]] == [1, None, 1]


def test_extension_moves_one_students_late_days_and_penalty(server) -> None:
    live, world, _ = server
    aid = world.assignments["course-a", QUICK]
    now = datetime.now(UTC)
    with live.token_client("stu_a2", PASSWORD) as stu, \
            live.token_client("instr_a", PASSWORD) as instr:
        assert instr.patch(f"/assignments/{aid}", json={
            "due_at": (now - timedelta(days=1, hours=1)).isoformat(),
            "late_penalty_per_day": 0.1}).status_code == 200
        first = stu.post(f"/assignments/{aid}/submissions", json={"script": SOLUTION}).json()
        assert (first["late"], first["late_days"]) == (True, 2)

        own_due = (now + timedelta(days=3)).isoformat()
        granted = instr.post(f"/assignments/{aid}/extensions",
                             json={"user": "stu_a2", "due_at": own_due})
        assert granted.status_code == 201, granted.text
        assert [e["username"] for e in instr.get(f"/assignments/{aid}/extensions").json()] == [
            "stu_a2"]
        assert stu.get(f"/assignments/{aid}/extensions").status_code == 403
        mine = datetime.fromisoformat(stu.get(f"/assignments/{aid}").json()["due_at"])
        assert mine == datetime.fromisoformat(own_due)  # the student reads their own date
        with live.token_client("stu_a", PASSWORD) as other:
            theirs = datetime.fromisoformat(other.get(f"/assignments/{aid}").json()["due_at"])
            assert theirs < now
        on_time = wait_done(instr, first["id"])
        assert (on_time["late"], on_time["late_days"]) == (False, 0)
        assert on_time["score"] == pytest.approx(on_time["raw_score"])  # no penalty
        second = stu.post(f"/assignments/{aid}/submissions", json={"script": SOLUTION}).json()
        assert not second["late"]

        gone = instr.delete(f"/assignments/{aid}/extensions/{granted.json()['id']}")
        assert gone.status_code == 204
        late = instr.get(f"/submissions/{first['id']}").json()
        assert (late["late"], late["late_days"]) == (True, 2)
        assert late["score"] == pytest.approx(0.8 * late["raw_score"])
        assert instr.get(f"/submissions/{second['id']}").json()["late"]
        assert instr.patch(f"/assignments/{aid}", json={"due_at": None}).status_code == 200


def test_regrade_after_a_rubric_change(server) -> None:
    live, world, folders = server
    aid, sid = world.assignments["course-a", QUICK], world.submissions["stu_a"]
    with live.token_client("instr_a", PASSWORD) as instr:
        old = wait_done(instr, sid)
        old_max = instr.get(f"/assignments/{aid}").json()["max_score"]
        yaml_file = folders / QUICK / "assignment.yaml"
        text = yaml_file.read_text()
        changed = text.replace("  - name: script-ok\n    weight: 5\n",
                               "  - name: script-ok\n    weight: 25\n")
        assert changed != text
        yaml_file.write_text(changed)

        started = instr.post(f"/assignments/{aid}/regrade")
        assert started.status_code == 202, started.text
        job = started.json()
        assert job["total"] == len(job["runs"]) >= 2 and job["status"] == "running"
        job = wait_job(instr, job["id"])
        assert job["done"] == job["total"] > 0 and job["failed"] == 0
        new = instr.get(f"/submissions/{sid}").json()
        assert new["max_score"] == pytest.approx(old_max + 20)
        assert instr.get(f"/assignments/{aid}").json()["max_score"] == pytest.approx(
            old_max + 20)
        old_ids = {r["id"] for r in old["runs"]}
        assert {r["id"] for r in new["history"]} == old_ids
        assert not old_ids & {r["id"] for r in new["runs"]}
        assert set(job["runs"]) >= {r["id"] for r in new["runs"]}
        assert all(r["max_score"] == pytest.approx(old_max + 20) for r in new["runs"])
        assert all(instr.get(f"/runs/{i}").json()["max_score"] == pytest.approx(old_max)
                   for i in old_ids)  # the old runs stay, graded by the old rubric

        one = instr.post(f"/submissions/{sid}/regrade").json()
        assert one["submission_id"] == sid and one["total"] == 2
        assert wait_job(instr, one["id"])["done"] == 2
        again = instr.get(f"/submissions/{sid}").json()
        assert {r["id"] for r in again["runs"]} == set(one["runs"])
        assert len(again["history"]) == 4 and again["status"] == "done"

        yaml_file.write_text(changed.replace("weight: 25", "weight: many"))
        refused = instr.post(f"/assignments/{aid}/regrade")
        assert refused.status_code == 422
        assert "assignment.yaml" in str(refused.json()["error"]["detail"])
        assert instr.get(f"/submissions/{sid}").json()["runs"] == again["runs"]
