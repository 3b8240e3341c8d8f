"""``GET /assignments/{id}/similarity`` through a real server on each database: a renamed
copy between two students is listed with its lines, each student's latest submission is what
counts, the threshold and pagination work, and only the course's staff see it (everyone else
404, as for a missing id)."""

from __future__ import annotations

import re
from collections.abc import Iterator

import httpx
import pytest

from server.grading.loader import load_assignment
from server.settings import REPO_ASSIGNMENTS
from tests.server.live import LiveServer, seeded_server
from tests.server.seed import PASSWORD, PEOPLE, QUICK, World

GUESSED_ID = 987654
SOLUTION = load_assignment(REPO_ASSIGNMENTS / QUICK).read("solution.py")
#: stu_a2's copy of the solution: names renamed, a comment added, a constant changed.
COPY = re.sub(r"\bfleet\b", "my_drones", SOLUTION).replace("6.0", "5.0").replace(
    "\nwith parallel():", "\n# go\nwith parallel():")
#: stu_a2's own later version: one loop header borrowed from the solution, the rest theirs.
OWN = '''from client_api import current_show, parallel

show = current_show()
fleet = []
for i in range(show.n_drones):
    drone = show.connect(i)
    if drone.battery() > 0.5:
        drone.takeoff(1.0 + i * 0.25)
        fleet.append(drone)

row_a = [(i, 0, 4) for i in range(8)]
legs = [(row_a, 6.0, (255, 80, 0)), (row_a, 4.0, (0, 120, 255))]
for slots, seconds, colour in legs:
    positions = [d.get_position() for d in fleet]
    with parallel():
        for d, p, k in zip(fleet, positions, range(8), strict=True):
            d.set_led(*colour)
'''


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def world(request, tmp_path_factory) -> Iterator[tuple[LiveServer, World]]:
    """The seeded server; stu_a (whose seeded v1 is the starter) then submits the solution
    and stu_a2 a disguised copy of it; the instructor and the TA submit the solution too
    (staff trying the assignment: never compared with the class)."""
    root = tmp_path_factory.mktemp(f"simil-{request.param}")
    with seeded_server(request.param, root) as (server, seeded):
        assignment = seeded.assignments["course-a", QUICK]
        for name, script in (("stu_a", SOLUTION), ("stu_a2", COPY), ("instr_a", SOLUTION),
                             ("ta_a", SOLUTION)):
            with server.token_client(name, PASSWORD) as c:
                made = c.post(f"/assignments/{assignment}/submissions", json={"script": script})
                assert made.status_code == 201, made.text
                seeded.submissions[name] = made.json()["id"]
        yield server, seeded


def similarity(server: LiveServer, user: str, assignment: int, **params) -> httpx.Response:
    with server.token_client(user, PASSWORD) as c:
        return c.get(f"/assignments/{assignment}/similarity", params=params)


def test_a_renamed_copy_is_listed_with_its_lines(world) -> None:
    server, seeded = world
    answer = similarity(server, "instr_a", seeded.assignments["course-a", QUICK])
    assert answer.status_code == 200, answer.text
    body = answer.json()
    assert body["total"] == 1 and body["offset"] == 0
    [pair] = body["items"]
    # the latest submission of each (stu_a's v2, not the seeded starter v1)
    sides = {pair["a"]["username"]: pair["a"], pair["b"]["username"]: pair["b"]}
    assert sides["stu_a"]["submission_id"] == seeded.submissions["stu_a"]
    assert sides["stu_a"]["version"] == 2
    assert sides["stu_a2"]["submission_id"] == seeded.submissions["stu_a2"]
    assert pair["a"]["submission_id"] < pair["b"]["submission_id"]
    assert pair["score"] > 0.9 and min(pair["a"]["coverage"], pair["b"]["coverage"]) > 0.9
    assert pair["matches"] and all(m["a_lines"][0] <= m["a_lines"][1] for m in pair["matches"])
    assert max(m["b_lines"][1] for m in pair["matches"]) <= COPY.count("\n")


def test_pagination_common_code_and_a_bad_threshold(world) -> None:
    server, seeded = world
    assignment = seeded.assignments["course-a", QUICK]
    first = similarity(server, "ta_a", assignment, threshold=0.0, limit=1).json()
    assert (first["total"], len(first["items"]), first["limit"]) == (1, 1, 1)
    rest = similarity(server, "ta_a", assignment, threshold=0.0, offset=1, limit=5).json()
    assert (rest["total"], rest["items"], rest["offset"]) == (1, [], 1)
    # in a class of two, code both hold is common once max_holders is 1
    assert similarity(server, "ta_a", assignment, max_holders=1).json()["total"] == 0
    bad = similarity(server, "ta_a", assignment, threshold=1.5)
    assert bad.status_code == 422 and bad.json()["error"]["message"]


@pytest.mark.parametrize("user", [*PEOPLE, "anonymous"])
def test_only_the_courses_staff_see_it(world, user: str) -> None:
    server, seeded = world
    path = f"/assignments/{seeded.assignments['course-a', QUICK]}/similarity"
    if user == "anonymous":
        with server.client() as c:
            assert c.get(path).status_code == 401
        return
    answer = similarity(server, user, seeded.assignments["course-a", QUICK])
    staff = user == "admin" or PEOPLE[user][1].get("course-a") in {"instructor", "ta"}
    assert answer.status_code == (200 if staff else 404), answer.text
    if not staff:
        assert answer.json()["error"]["code"] == "not_found"
    assert similarity(server, user, GUESSED_ID).status_code == 404


def test_the_latest_submission_counts_and_the_threshold_filters(world) -> None:
    """Runs last in the module: stu_a2 hands in their own version (one borrowed loop), and
    the pair drops below the default threshold; a lower threshold still lists it."""
    server, seeded = world
    assignment = seeded.assignments["course-a", QUICK]
    with server.token_client("stu_a2", PASSWORD) as c:
        assert c.post(f"/assignments/{assignment}/submissions",
                      json={"script": OWN}).status_code == 201
    assert similarity(server, "instr_a", assignment).json()["total"] == 0
    [pair] = similarity(server, "instr_a", assignment, threshold=0.2).json()["items"]
    assert 0.2 <= pair["score"] < 0.5
    assert {pair["a"]["version"], pair["b"]["version"]} == {2}
