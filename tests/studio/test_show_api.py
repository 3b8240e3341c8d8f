"""The show builder's API against a real server: a show of saved formations is planned as a
background job (polled), its files download and agree (script, plan, Skybrush ZIP, report,
the 3D preview with its LED groups), an impossible show fails with the planner's message,
bad documents answer 422 naming the field, another student's show does not exist, and a
planned show is submitted to an assignment that accepts shows."""

from __future__ import annotations

import ast
import io
import json
import time
import zipfile

import numpy as np
import pytest
from sqlalchemy import create_engine, text

from planner.trajectories.plan import Plan
from tests.server.live import wait_for
from tests.server.seed import QUICK


def saved(client, kind: str, name: str, **params) -> int:
    shown = client.post("/formations/preview", json={"kind": kind, **params}).json()
    assert shown["ok"], shown
    made = client.post("/formations", json={"name": name, "points": shown["points"],
                                            "colors": shown["colors"]})
    assert made.status_code == 201, made.text
    return made.json()["id"]


def planned(client, show_id: int) -> dict:
    started = client.post(f"/shows/{show_id}/plan")
    assert started.status_code == 202, started.text
    assert started.json()["status"] == "queued"
    return wait_for(client, f"/shows/{show_id}/plan",
                    lambda got: got["status"] in ("done", "failed"), timeout_s=180)


@pytest.fixture(scope="module")
def two_step(alice) -> dict:
    """Eight drones: a ring, its left half turned red a second in; then the text "HI"."""
    ring = saved(alice, "ring", "ring", drones=8, spacing_m=2.4,
                 coloring={"mode": "solid", "color": [0, 0, 255]})
    hi = saved(alice, "text", "hi", drones=8, spacing_m=2.4, text="HI")
    doc = {"name": "ring then HI", "steps": [
        {"formation_id": ring, "hold_s": 3, "leds": [
            {"t_s": 1, "color": [255, 0, 0], "group": {"axis": "x", "parts": 2, "part": 0}}]},
        {"formation_id": hi, "hold_s": 2, "method": "auto"}]}
    made = alice.post("/shows", json=doc)
    assert made.status_code == 201, made.text
    return {"id": made.json()["id"], "ring": ring, "hi": hi, "doc": doc}


def test_a_show_is_planned_as_a_job_and_its_files_agree(alice, two_step) -> None:
    sid = two_step["id"]
    assert alice.get(f"/shows/{sid}/plan").status_code == 404          # not planned yet
    got = planned(alice, sid)
    assert got["status"] == "done", got
    report = got["report"]
    assert report["p_coll_ok"] and report["collisions"] == 0 and report["completed"]
    assert got["n_drones"] == 8 and len(got["formation_times_s"]) == 2
    assert [t["to"] for t in got["transitions"]] == ["ring", "hi", "home grid"]
    assert set(got["files"]) == {"show.py", "plan.json", "skybrush.zip", "report.json",
                                 "recording.npz", "preview.json"}

    script = alice.get(f"/shows/{sid}/files/show.py")
    assert script.status_code == 200 and "ring_then_HI_show.py" in \
        script.headers["content-disposition"]
    ast.parse(script.text)
    assert "connect(i) for i in range(8)" in script.text
    plan = Plan.from_json_dict(alice.get(f"/shows/{sid}/files/plan.json").json())
    assert plan.n_drones == 8 and abs(plan.duration_s - got["duration_s"]) < 1e-9
    with zipfile.ZipFile(io.BytesIO(alice.get(f"/shows/{sid}/files/skybrush.zip").content)) as z:
        assert len(z.namelist()) == 8
    assert alice.get(f"/shows/{sid}/files/report.json").json()["drones"] == 8
    assert alice.get(f"/shows/{sid}/files/secrets.txt").status_code == 422


def test_the_preview_shows_the_group_keyframe(alice, two_step) -> None:
    """A second after the ring is reached its western half is red, the rest still blue."""
    sid = two_step["id"]
    got = wait_for(alice, f"/shows/{sid}/plan", lambda g: g["status"] == "done", 180)
    doc = alice.get(f"/shows/{sid}/files/preview.json").json()
    t = np.array(doc["t"])
    pos = np.array(doc["pos"]).reshape(len(t), 8, 3)
    led = np.array(doc["led"]).reshape(len(t), 8, 3)
    k = int(np.searchsorted(t, got["formation_times_s"][0] + 1.5))
    west, east = pos[k, :, 0] < -0.5, pos[k, :, 0] > -1e-3     # the cut is at x = 0
    assert west.sum() == 3 and east.sum() == 5
    assert (led[k, west] == [255, 0, 0]).all() and (led[k, east] == [0, 0, 255]).all()
    before = int(np.searchsorted(t, got["formation_times_s"][0] + 0.5))
    assert (led[before] == [0, 0, 255]).all()


def test_an_impossible_show_fails_with_the_planners_message(alice) -> None:
    """Eight points 1 m apart: no method can keep the 1.64 m the scoring needs."""
    crowded = alice.post("/formations", json={
        "name": "crowded", "points": [[k * 1.0, 0, 20] for k in range(8)],
        "colors": [[255, 255, 255]] * 8}).json()["id"]
    sid = alice.post("/shows", json={"name": "too close", "steps": [
        {"formation_id": crowded}]}).json()["id"]
    got = planned(alice, sid)
    assert got["status"] == "failed" and got["files"] == []
    assert "keep" in got["error"] and "1.644" in got["error"], got["error"]
    assert alice.get(f"/shows/{sid}/files/show.py").status_code == 404


def test_a_formation_deleted_before_planning_is_named(alice) -> None:
    ring = saved(alice, "ring", "doomed", drones=6)
    sid = alice.post("/shows", json={"name": "lost", "steps": [
        {"formation_id": ring}]}).json()["id"]
    assert alice.delete(f"/formations/{ring}").status_code == 204
    got = planned(alice, sid)
    assert got["status"] == "failed"
    assert got["error"] == (f"step 1: formation {ring} no longer exists; pick another "
                            "formation for it")


@pytest.mark.parametrize(("change", "where"), [
    (lambda d, bob_f: d["steps"].__setitem__(0, {"formation_id": bob_f}),
     ["body", "steps", 0, "formation_id"]),
    (lambda d, _: d["steps"][0]["leds"][0].__setitem__("t_s", 9),
     ["body", "steps", 0, "leds"]),
    (lambda d, _: d["steps"][0]["leds"][0]["group"].__setitem__("part", 2),
     ["body", "steps", 0, "leds", 0, "group"]),
    (lambda d, _: d.__setitem__("method", "teleport"), ["body", "method"]),
    (lambda d, _: d.__setitem__("steps", []), ["body", "steps"]),
])
def test_bad_show_documents_name_the_field(alice, bob, two_step, change, where) -> None:
    doc = json.loads(json.dumps(two_step["doc"]))
    change(doc, saved(bob, "ring", "bob's", drones=8))
    answer = alice.post("/shows", json=doc)
    assert answer.status_code == 422, answer.text
    assert answer.json()["error"]["detail"][0]["loc"][:len(where)] == where


def test_groups_keyed_at_one_time_may_take_different_effects(alice, two_step) -> None:
    doc = json.loads(json.dumps(two_step["doc"]))
    doc["steps"][0]["leds"].append({"t_s": 1, "effect": "blink",
                                    "group": {"axis": "x", "parts": 2, "part": 1}})
    made = alice.post("/shows", json=doc)
    assert made.status_code == 201, made.text
    assert [k["effect"] for k in made.json()["spec"]["steps"][0]["leds"]] == ["solid", "blink"]
    assert alice.delete(f"/shows/{made.json()['id']}").status_code == 204


def test_a_later_formation_larger_than_the_first_is_refused(alice, two_step) -> None:
    big = saved(alice, "grid", "big", drones=12)
    answer = alice.post("/shows", json={"name": "grows", "steps": [
        {"formation_id": two_step["ring"]}, {"formation_id": big}]})
    assert answer.status_code == 422
    assert "has 12 points, more than the 8 drones" in answer.json()["error"]["message"]


def test_edit_list_and_delete(alice, two_step) -> None:
    doc = {**two_step["doc"], "name": "renamed", "method": "staged"}
    sid = alice.post("/shows", json=two_step["doc"]).json()["id"]
    put = alice.put(f"/shows/{sid}", json=doc)
    assert put.status_code == 200 and put.json()["spec"]["method"] == "staged"
    listed = alice.get("/shows").json()
    assert listed["items"][0] == {k: put.json()[k] for k in ("id", "name", "n_drones",
                                                              "created_at")}
    assert alice.delete(f"/shows/{sid}").status_code == 204
    assert alice.get(f"/shows/{sid}").status_code == 404


def test_another_students_show_does_not_exist_for_me(alice, bob, two_step) -> None:
    sid = two_step["id"]
    for answer in (bob.get(f"/shows/{sid}"), bob.put(f"/shows/{sid}", json=two_step["doc"]),
                   bob.post(f"/shows/{sid}/plan"), bob.get(f"/shows/{sid}/plan"),
                   bob.get(f"/shows/{sid}/files/show.py"),
                   bob.post(f"/shows/{sid}/submit", json={"assignment_id": 1}),
                   bob.delete(f"/shows/{sid}")):
        assert answer.status_code == 404, answer.text
        assert answer.json()["error"]["message"] == f"no show {sid}"
    assert sid not in [s["id"] for s in bob.get("/shows").json()["items"]]
    assert alice.get(f"/shows/{sid}").status_code == 200


def test_a_planned_show_is_submitted_where_shows_are_accepted(world, alice, two_step) -> None:
    server, seeded = world
    sid = two_step["id"]
    wait_for(alice, f"/shows/{sid}/plan", lambda g: g["status"] == "done", 180)
    aid = seeded.assignments[("course-a", QUICK)]
    refused = alice.post(f"/shows/{sid}/submit", json={"assignment_id": aid})
    assert refused.status_code == 422
    assert "takes scripts, not shows (accepts: script)" in refused.json()["error"]["message"]
    engine = create_engine(f"sqlite:///{server.data_dir / 'showlab.db'}")
    with engine.begin() as db:      # as if its assignment.yaml said accepts: [script, show]
        spec = json.loads(db.execute(text("SELECT spec FROM assignments WHERE id = :i"),
                                     {"i": aid}).scalar_one())
        db.execute(text("UPDATE assignments SET spec = :s WHERE id = :i"),
                   {"s": json.dumps({**spec, "accepts": ["script", "show"]}), "i": aid})
    engine.dispose()
    made = alice.post(f"/shows/{sid}/submit", json={"assignment_id": aid})
    assert made.status_code == 201, made.text
    sub = made.json()
    assert len(sub["runs"]) == 2 and all(r["status"] == "queued" for r in sub["runs"])
    assert sub["kind"] == "graded"  # a show is graded as its generated script
    assert alice.post(f"/shows/{sid}/submit", json={"assignment_id": 987654}).status_code == 404


def test_the_server_answers_while_a_show_is_planned(alice) -> None:
    """A slow plan (the genetic method, many generations) runs in the planner thread: the
    server keeps answering meanwhile, each request within a second."""
    ring = saved(alice, "ring", "g ring", drones=8, spacing_m=2.4)
    line = saved(alice, "line", "g line", drones=8, spacing_m=2.4)
    sid = alice.post("/shows", json={
        "name": "slow", "method": "genetic",
        "settings": {"generations": 200, "population": 150, "seed": 1},
        "steps": [{"formation_id": ring}, {"formation_id": line}]}).json()["id"]
    assert alice.post(f"/shows/{sid}/plan").status_code == 202
    waits, status = [], "queued"
    deadline = time.monotonic() + 180
    while status in ("queued", "running") and time.monotonic() < deadline:
        started = time.monotonic()
        assert alice.get("/healthz").status_code == 200
        status = alice.get(f"/shows/{sid}/plan").json()["status"]
        if status == "running":
            waits.append(time.monotonic() - started)
        time.sleep(0.2)
    assert status in ("done", "failed")
    assert len(waits) >= 3, f"the plan finished too soon to measure ({len(waits)} samples)"
    assert max(waits) < 1.0, waits
