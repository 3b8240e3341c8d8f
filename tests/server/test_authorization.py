"""The authorization matrix, through a real server on each database: every role x every
route x own object / another user's / another course's / a guessed id (courses, formations,
tokens, assignments, submissions, runs).

Expected answers come from one rule per route (``expect``), so the table below is the spec:
an object the user may not see answers 404 exactly like one that does not exist; 403 only
where the user sees the course but their role may not do the action (members list).
"""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from tests.server.live import LiveServer, seeded_server
from tests.server.seed import PASSWORD, PEOPLE, QUICK, SUBMITTERS, UNPUBLISHED, World

GUESSED_ID = 987654
ANON = "anonymous"
USERS = [*PEOPLE, ANON]
Clients = dict[str, httpx.Client]


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def world(request, tmp_path_factory) -> Iterator[tuple[LiveServer, World, Clients]]:
    """A server with the seeded population, and a client per user (by API token)."""
    root = tmp_path_factory.mktemp(f"authz-{request.param}")
    with seeded_server(request.param, root) as (server, seeded):
        clients = {user: server.client() if user == ANON else
                   server.token_client(user, PASSWORD) for user in USERS}
        yield server, seeded, clients
        for c in clients.values():
            c.close()


def courses_of(user: str) -> set[str]:
    if user == ANON:
        return set()
    role, memberships = PEOPLE[user]
    return {"course-a", "course-b"} if role.value == "admin" else set(memberships)


def course_status(user: str, code: str | None, staff_only: bool = False) -> int:
    """GET /courses/{id}[/members]: 401 anonymous; 404 unknown id or not a member (admins see
    all); members list 403 for a member who is not staff."""
    if user == ANON:
        return 401
    if code is None or code not in courses_of(user):
        return 404
    role, memberships = PEOPLE[user]
    if staff_only and role.value != "admin" and memberships[code].value == "student":
        return 403
    return 200


def owned_status(user: str, owner: str | None) -> int:
    """An object owned by one user (formation, token): only its owner sees it."""
    if user == ANON:
        return 401
    return 200 if owner == user else 404


@pytest.mark.parametrize("user", USERS)
def test_me_and_course_list(world, user: str) -> None:
    c = world[2][user]
    me, courses = c.get("/me"), c.get("/courses")
    if user == ANON:
        assert (me.status_code, courses.status_code) == (401, 401)
        assert me.json()["error"]["code"] == "not_authenticated"
        return
    assert me.status_code == 200 and me.json()["username"] == user
    assert {m["code"] for m in me.json()["courses"]} == set(PEOPLE[user][1])
    assert courses.status_code == 200
    assert {c["code"] for c in courses.json()["items"]} == courses_of(user)


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("target", ["course-a", "course-b", None])
@pytest.mark.parametrize("members", [False, True])
def test_course_routes(world, user: str, target: str | None, members: bool) -> None:
    _, seeded, clients = world
    course_id = seeded.courses[target] if target else GUESSED_ID
    path = f"/courses/{course_id}" + ("/members" if members else "")
    answer = clients[user].get(path)
    expected = course_status(user, target, staff_only=members)
    assert answer.status_code == expected, (user, path, answer.text)
    if expected == 200 and members:
        listed = {m["username"] for m in answer.json()["items"]}
        assert listed == {n for n, (_, m) in PEOPLE.items() if target in m}
    if expected == 404:
        assert answer.json()["error"] == {"code": "not_found", "detail": None,
                                          "message": f"no course {course_id}"}


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("owner", ["stu_a", "stu_a2", "instr_a", "stu_b", None])
def test_formation_routes(world, user: str, owner: str | None) -> None:
    """Own formation / same course's other user / other course / guessed id, read and
    delete (a refused delete leaves the formation in place)."""
    _, seeded, clients = world
    c = clients[user]
    fid = seeded.formations[owner] if owner else GUESSED_ID
    expected = owned_status(user, owner)
    got = c.get(f"/formations/{fid}")
    assert got.status_code == expected, (user, owner, got.text)
    if expected != 200:
        assert c.delete(f"/formations/{fid}").status_code == expected
    if expected == 404:
        assert got.json()["error"]["message"] == f"no formation {fid}"
    if user != ANON:
        listed = c.get("/formations").json()["items"]
        assert [f["id"] for f in listed] == [seeded.formations[user]]
    if owner is not None and expected != 200:
        assert clients[owner].get(f"/formations/{fid}").status_code == 200   # still there


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("owner", ["stu_a", "stu_b", "admin", None])
def test_token_routes(world, user: str, owner: str | None) -> None:
    """Tokens: each user lists only theirs; revoking another's answers 404 and it keeps
    working (revoking one's own is in test_api_flows)."""
    clients = world[2]
    theirs = clients[owner].get("/tokens").json()["items"][0]["id"] if owner else GUESSED_ID
    expected = owned_status(user, owner)
    if expected == 200:
        return
    assert clients[user].delete(f"/tokens/{theirs}").status_code == expected
    if user != ANON:
        listed = clients[user].get("/tokens").json()
        assert [t["name"] for t in listed["items"]] == ["tests"] and listed["total"] == 1
    if owner is not None:
        assert clients[owner].get("/me").status_code == 200


@pytest.mark.parametrize("user", USERS)
def test_writes_need_a_login(world, user: str) -> None:
    c = world[2][user]
    made = c.post("/formations", json={"name": "x", "points": [[0, 0, 1]],
                                       "colors": [[1, 2, 3]]})
    assert made.status_code == (401 if user == ANON else 201)
    if made.status_code == 201:
        assert c.delete(f"/formations/{made.json()['id']}").status_code == 204
    assert c.get("/healthz").status_code == 200


def course_role_of(user: str, code: str) -> str | None:
    """``admin`` for the admin, the course role of a member, None otherwise."""
    role, memberships = PEOPLE[user]
    if role.value == "admin":
        return "admin"
    return memberships[code].value if code in memberships else None


def assignment_status(user: str, target: tuple[str, str] | None, edit: bool = False) -> int:
    """An assignment: 404 outside its course, and for students while it is unpublished;
    editing it is for instructors and admins (403 for TAs and students who see it)."""
    if user == ANON:
        return 401
    role = course_role_of(user, target[0]) if target else None
    if role is None or (role == "student" and target[1] == UNPUBLISHED):
        return 404
    return 403 if edit and role in ("student", "ta") else 200


ASSIGNMENTS = [("course-a", QUICK), ("course-a", UNPUBLISHED), ("course-b", QUICK), None]


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("target", ASSIGNMENTS)
def test_assignment_routes(world, user: str, target: tuple[str, str] | None) -> None:
    _, seeded, clients = world
    c = clients[user]
    aid = seeded.assignments[target] if target else GUESSED_ID
    expected = assignment_status(user, target)
    for path in (f"/assignments/{aid}", f"/assignments/{aid}/starter",
                 f"/assignments/{aid}/submissions"):
        answer = c.get(path)
        assert answer.status_code == expected, (user, path, answer.text)
        if expected == 404:
            assert answer.json()["error"]["message"] == f"no assignment {aid}"
    edit = c.patch(f"/assignments/{aid}", json={})
    assert edit.status_code == assignment_status(user, target, edit=True), (user, edit.text)
    submit = c.post(f"/assignments/{aid}/submissions", json={"script": "def broken(:"})
    assert submit.status_code == (422 if expected == 200 else expected), (user, submit.text)


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("code", ["course-a", "course-b"])
def test_course_assignment_routes(world, user: str, code: str) -> None:
    _, seeded, clients = world
    c = clients[user]
    cid = seeded.courses[code]
    listed = c.get(f"/courses/{cid}/assignments")
    assert listed.status_code == course_status(user, code)
    if listed.status_code == 200:
        slugs = {a["slug"] for a in listed.json()["items"]}
        role = course_role_of(user, code)
        assert slugs == ({QUICK} if role == "student" else {QUICK, UNPUBLISHED})
    made = c.post(f"/courses/{cid}/assignments", json={"slug": QUICK})
    role = course_role_of(user, code) if user != ANON else None
    expected = 401 if user == ANON else 404 if role is None else \
        403 if role in ("student", "ta") else 409  # editors: the course has it already
    assert made.status_code == expected, (user, made.text)


def submission_status(user: str, submitter: str | None) -> int:
    """A submission (and its runs): its author and the staff of its course."""
    if user == ANON:
        return 401
    if submitter is None:
        return 404
    if user == submitter:
        return 200
    role = course_role_of(user, next(iter(PEOPLE[submitter][1])))
    return 200 if role in ("admin", "instructor", "ta") else 404


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("submitter", [*SUBMITTERS, None])
def test_submission_and_run_routes(world, user: str, submitter: str | None) -> None:
    _, seeded, clients = world
    c = clients[user]
    expected = submission_status(user, submitter)
    sid = seeded.submissions[submitter] if submitter else GUESSED_ID
    got = c.get(f"/submissions/{sid}")
    assert got.status_code == expected, (user, submitter, got.text)
    run_ids = seeded.runs[submitter] if submitter else [GUESSED_ID]
    for run_id in run_ids:
        run = c.get(f"/runs/{run_id}")
        assert run.status_code == expected, (user, run_id, run.text)
        for artefact in ("recording", "report", "output"):
            answer = c.get(f"/runs/{run_id}/{artefact}")
            if expected != 200:
                assert answer.status_code == expected
                if expected == 404:
                    assert answer.json()["error"]["message"] == f"no run {run_id}"
            elif run.json()["hidden"]:
                assert answer.status_code == 403  # a student's hidden test run
            else:
                assert answer.status_code == 404  # queued: nothing recorded yet


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("target", ["course-a", "course-b", None])
def test_gradebook_routes(world, user: str, target: str | None) -> None:
    """The gradebook, JSON and CSV: staff only (403 for a student of the course)."""
    _, seeded, clients = world
    course_id = seeded.courses[target] if target else GUESSED_ID
    for path in (f"/courses/{course_id}/gradebook", f"/courses/{course_id}/gradebook.csv"):
        answer = clients[user].get(path)
        assert answer.status_code == course_status(user, target, staff_only=True), (user, path)


STAFF = ("admin", "instructor", "ta")


def staff_action(user: str, code: str | None, seen: int, editors_only: bool = False) -> int:
    """An action on an object the user sees (``seen`` == 200): staff only (403 otherwise);
    ``editors_only``: TAs get 403 too. Unseen objects keep their 401/404."""
    if seen != 200:
        return seen
    role = course_role_of(user, code) if code else None
    allowed = ("admin", "instructor") if editors_only else STAFF
    return 200 if role in allowed else 403


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("submitter", [*SUBMITTERS, None])
def test_adjustment_and_submission_regrade_routes(world, user: str,
                                                  submitter: str | None) -> None:
    """Adjust and regrade a submission: staff of its course; its student 403; others 404."""
    _, seeded, clients = world
    c = clients[user]
    sid = seeded.submissions[submitter] if submitter else GUESSED_ID
    code = next(iter(PEOPLE[submitter][1])) if submitter else None
    expected = staff_action(user, code, submission_status(user, submitter))
    made = c.post(f"/submissions/{sid}/adjustments", json={"points": 0, "comment": "matrix"})
    assert made.status_code == (201 if expected == 200 else expected), (user, made.text)
    again = c.post(f"/submissions/{sid}/regrade")
    assert again.status_code == (202 if expected == 200 else expected), (user, again.text)
    if expected == 404:
        assert made.json()["error"]["message"] == f"no submission {sid}"
    if expected == 200:
        job = again.json()
        assert job["submission_id"] == sid and job["total"] == len(job["runs"]) > 0
        assert c.get(f"/jobs/{job['id']}").status_code == 200


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("target", ASSIGNMENTS)
def test_extension_and_assignment_regrade_routes(world, user: str,
                                                 target: tuple[str, str] | None) -> None:
    """Extensions: staff of the course (students who see the assignment 403); an assignment
    regrade: its editors (TAs 403 too); unseen: 404."""
    _, seeded, clients = world
    c = clients[user]
    aid = seeded.assignments[target] if target else GUESSED_ID
    seen = assignment_status(user, target)
    expected = staff_action(user, target[0] if target else None, seen)
    listed = c.get(f"/assignments/{aid}/extensions")
    assert listed.status_code == expected, (user, listed.text)
    made = c.post(f"/assignments/{aid}/extensions",
                  json={"user": "loner", "due_at": "2030-01-01T00:00:00Z"})
    assert made.status_code == (422 if expected == 200 else expected), (user, made.text)
    gone = c.delete(f"/assignments/{aid}/extensions/{GUESSED_ID}")
    assert gone.status_code == (404 if expected == 200 else expected), (user, gone.text)
    if expected == 404:
        assert listed.json()["error"]["message"] == f"no assignment {aid}"
    editor = staff_action(user, target[0] if target else None, seen, editors_only=True)
    again = c.post(f"/assignments/{aid}/regrade")
    assert again.status_code == (202 if editor == 200 else editor), (user, again.text)


@pytest.mark.parametrize("user", USERS)
@pytest.mark.parametrize("code", ["course-a", "course-b", None])
def test_job_routes(world, user: str, code: str | None) -> None:
    """A job: the staff of its course see it; to anyone else it does not exist."""
    _, seeded, clients = world
    if code is None:
        job_id = GUESSED_ID
    else:
        aid = seeded.assignments[code, UNPUBLISHED]
        made = clients["admin"].post(f"/assignments/{aid}/regrade")
        assert made.status_code == 202, made.text
        job_id = made.json()["id"]
        assert made.json()["status"] == "done" and made.json()["total"] == 0  # no submission
    expected = course_status(user, code)
    if expected == 200 and course_role_of(user, code) == "student":
        expected = 404
    got = clients[user].get(f"/jobs/{job_id}")
    assert got.status_code == expected, (user, got.text)
    if expected == 404:
        assert got.json()["error"]["message"] == f"no job {job_id}"
