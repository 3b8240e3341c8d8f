"""Submitting and grading through a real server with grading workers, on each database: log
in, make a token, read the assignment, submit (multipart and JSON), watch the runs finish in
the sandbox, fetch the report and the recording; the late penalty, the submission limit and
hidden scores before and after publishing.

One server per database serves the whole module; each test seeds a population of its own
(tagged names, tests/server/seed.py) and makes its submissions through the API, so no test
sees another's users, courses, submissions or settings."""

from __future__ import annotations

import csv
import io
import itertools
import json
import zipfile
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta

import httpx
import pytest

from server.settings import REPO_ASSIGNMENTS
from tests.server.live import LiveServer, seeded_server, wait_for
from tests.server.seed import PASSWORD, QUICK, UNPUBLISHED, World, seed_world

SOLUTION = (REPO_ASSIGNMENTS / QUICK / "solution.py").read_text()
STARTER = (REPO_ASSIGNMENTS / QUICK / "starter.py").read_text()


def wait_done(c: httpx.Client, submission_id: int, timeout_s: float = 120.0) -> dict:
    return wait_for(c, f"/submissions/{submission_id}", lambda s: s["status"] == "done",
                    timeout_s)


#: Tags of the populations seeded into the module's servers, one per test.
_TAGS = itertools.count(1)


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def shared_server(request, tmp_path_factory) -> Iterator[LiveServer]:
    """A server with two grading workers on a fresh database of each kind (its own seeded
    population, without submissions, is left alone: the tests seed their own)."""
    root = tmp_path_factory.mktemp(f"grading-{request.param}")
    with seeded_server(request.param, root, submitters=(), SHOWLAB_WORKERS="2") as (live, _):
        yield live


@pytest.fixture
def server(shared_server: LiveServer) -> tuple[LiveServer, World]:
    """The module's server and a population of this test's own (no submissions yet)."""
    world = seed_world(shared_server.database_url, tag=f"-t{next(_TAGS)}", submitters=())
    return shared_server, world


def test_submit_grade_and_fetch(server) -> None:
    live, world = server
    aid = world.assignments["course-a", QUICK]
    with live.token_client(world.username("stu_a"), PASSWORD) as stu, \
            live.token_client(world.username("instr_a"), PASSWORD) as instr:
        starter_made = stu.post(f"/assignments/{aid}/submissions", json={"script": STARTER})
        assert starter_made.status_code == 201, starter_made.text  # version 1, on time
        listed = stu.get(f"/courses/{world.courses['course-a']}/assignments").json()
        assert [a["slug"] for a in listed["items"]] == [QUICK]  # the unpublished one hidden
        assert listed["available"] is None
        staff_list = instr.get(f"/courses/{world.courses['course-a']}/assignments").json()
        assert {a["slug"] for a in staff_list["items"]} == {QUICK, UNPUBLISHED}
        assert QUICK in staff_list["available"]
        seen = stu.get(f"/assignments/{aid}").json()
        assert "Crossing swap" in seen["readme"]
        assert [s["kind"] for s in seen["scenarios"]] == ["validation"]
        assert {s["kind"] for s in instr.get(f"/assignments/{aid}").json()["scenarios"]} == {
            "validation", "test"}
        starter = stu.get(f"/assignments/{aid}/starter")
        assert starter.status_code == 200 and starter.text == STARTER

        due = datetime.now(UTC) - timedelta(days=1, hours=1)  # 2 days late
        patched = instr.patch(f"/assignments/{aid}", json={
            "due_at": due.isoformat(), "late_penalty_per_day": 0.1, "late_penalty_cap": 0.15,
            "submission_limit": 2})
        assert patched.status_code == 200, patched.text

        made = stu.post(f"/assignments/{aid}/submissions",
                        files={"script": ("solution.py", SOLUTION.encode(), "text/x-python")})
        assert made.status_code == 201, made.text
        sub = made.json()
        assert (sub["version"], sub["late"], sub["late_days"]) == (2, True, 2)
        assert sub["kind"] == "graded"
        assert len(sub["runs"]) == 2 and sub["status"] == "queued"
        second = stu.post(f"/assignments/{aid}/submissions", json={"script": SOLUTION})
        assert second.status_code == 429, second.text  # the starter + this = the limit
        assert second.json()["error"]["code"] == "limit_reached"
        assert stu.get(f"/assignments/{aid}/submissions").json()["total"] == 2

        done = wait_done(stu, sub["id"])
        assert done["score"] is None  # the counted test scenario is hidden until published
        by_kind = {r["visibility"]: r for r in done["runs"]}
        assert by_kind["test"]["score"] is None
        assert by_kind["validation"]["score"] == by_kind["validation"]["max_score"]

        run = stu.get(f"/runs/{by_kind['validation']['id']}").json()
        assert run["status"] == "done" and run["attempts"] == 1 and not run["hidden"]
        assert all(c["passed"] for c in run["criteria"]) and run["failure_reason"] is None
        assert run["report"]["collisions"] == 0
        assert run["target"]["reached"] and run["target"]["after_start"]  # the solution's
        report = stu.get(f"/runs/{run['id']}/report")
        assert report.status_code == 200 and json.loads(report.content) == run["report"]
        recording = stu.get(f"/runs/{run['id']}/recording")
        assert recording.status_code == 200
        assert "pos.npy" in zipfile.ZipFile(io.BytesIO(recording.content)).namelist()

        hidden_id = by_kind["test"]["id"]
        hidden = stu.get(f"/runs/{hidden_id}").json()
        assert hidden["hidden"] and hidden["criteria"] is None and hidden["report"] is None
        assert hidden["target"] is None
        assert stu.get(f"/runs/{hidden_id}/recording").status_code == 403
        assert instr.get(f"/runs/{hidden_id}").json()["criteria"]  # staff see everything
        staff_view = instr.get(f"/submissions/{sub['id']}").json()
        assert staff_view["raw_score"] == pytest.approx(staff_view["max_score"])
        assert staff_view["score"] == pytest.approx(0.85 * staff_view["max_score"])  # capped

        assert instr.patch(f"/assignments/{aid}",
                           json={"scores_published": True}).status_code == 200
        published = stu.get(f"/submissions/{sub['id']}").json()
        assert published["score"] == pytest.approx(staff_view["score"])

        seeded = wait_done(instr, starter_made.json()["id"])  # the starter, on time
        course = world.courses["course-a"]
        me, other = world.username("stu_a"), world.username("stu_a2")
        assert stu.get(f"/courses/{course}/gradebook").status_code == 403
        for policy, counted in (("latest", staff_view), ("best", max(
                (seeded, staff_view), key=lambda s: s["score"]))):
            book = instr.get(f"/courses/{course}/gradebook", params={"policy": policy}).json()
            row = next(r for r in book["students"] if r["username"] == me)
            assert row["scores"][str(aid)]["score"] == pytest.approx(counted["score"])
            assert row["scores"][str(aid)]["submission_id"] == counted["id"]
            assert next(r for r in book["students"] if r["username"] == other)[
                "scores"][str(aid)] is None
        table = list(csv.reader(io.StringIO(instr.get(f"/courses/{course}/gradebook.csv").text)))
        column = f"{seen['title']} ({aid})"
        assert table[0][:5] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
        assert table[1][:5] == ["Points Possible", "", "", "", ""]
        at = table[0].index(column)
        assert float(table[1][at]) == seen["max_score"]
        cells = {r[3]: r[at] for r in table[2:]}
        assert float(cells[me]) == pytest.approx(counted["score"], abs=0.005)
        assert cells[other] == ""

def test_refused_uploads_leave_no_record(server) -> None:
    live, world = server
    aid = world.assignments["course-a", QUICK]
    with live.token_client(world.username("stu_a2"), PASSWORD) as stu:
        bad = {"syntax": stu.post(f"/assignments/{aid}/submissions",
                                  json={"script": "def broken(:\n"}),
               "bytes": stu.post(f"/assignments/{aid}/submissions",
                                 files={"script": ("x.py", b"\xff\xfe", "text/x-python")}),
               "big": stu.post(f"/assignments/{aid}/submissions",
                               json={"script": "#" * (256 * 1024 + 1)}),
               "unpublished": stu.post(
                   f"/assignments/{world.assignments['course-a', UNPUBLISHED]}/submissions",
                   json={"script": SOLUTION})}
        assert {k: r.status_code for k, r in bad.items()} == {
            "syntax": 422, "bytes": 422, "big": 413, "unpublished": 404}
        assert "line 1" in bad["syntax"].json()["error"]["message"]
        assert stu.get(f"/assignments/{aid}/submissions").json()["total"] == 0


def test_showlab_submit_waits_and_prints(server, tmp_path, monkeypatch, capsys) -> None:
    from server.cli import main

    live, world = server
    script = tmp_path / "mine.py"
    script.write_text(f'print("hello from mine")\n{SOLUTION}')
    monkeypatch.delenv("SHOWLAB_TOKEN", raising=False)
    assert main(["submit", QUICK, str(script)]) == 2
    assert "set SHOWLAB_SERVER" in capsys.readouterr().err
    with live.token_client(world.username("stu_a2"), PASSWORD) as c:
        token = c.headers["Authorization"].split()[1]
    monkeypatch.setenv("SHOWLAB_SERVER", live.url)
    monkeypatch.setenv("SHOWLAB_TOKEN", token)
    assert main(["submit", UNPUBLISHED, str(script)]) == 2
    assert f"no assignment '{UNPUBLISHED}' in your courses" in capsys.readouterr().err
    assert main(["submit", QUICK, str(script), "--timeout", "120"]) == 0
    out = capsys.readouterr().out
    assert "submitted mine.py as version 1" in out
    assert "calm" in out and "done" in out and "score: hidden" in out
    calm = out.split("calm")[1].split("/api/v1/runs/")[1].split(")")[0]
    with live.client(headers={"Authorization": f"Bearer {token}"}) as c:
        printed = c.get(f"/runs/{calm}/output")
    assert printed.status_code == 200 and "hello from mine" in printed.text


def test_a_failing_script_is_graded_with_a_reason(server) -> None:
    """A script that raises is still scored as flown (landed), and the validation run says
    why in words the student can act on."""
    live, world = server
    aid = world.assignments["course-b", QUICK]
    with live.token_client(world.username("stu_b"), PASSWORD) as stu:
        made = stu.post(f"/assignments/{aid}/submissions",
                        json={"script": 'raise RuntimeError("my own mistake")\n'})
        assert made.status_code == 201, made.text
        done = wait_done(stu, made.json()["id"])
        calm = next(r for r in done["runs"] if r["visibility"] == "validation")
        run = stu.get(f"/runs/{calm['id']}").json()
    assert run["status"] == "done" and run["score"] < run["max_score"]
    assert "my own mistake" in run["failure_reason"]
    assert any(not c["passed"] for c in run["criteria"])
