"""The API end to end through a real server on each database: login cookies and CSRF,
logout, API tokens, the login rate limit, formations (validation, size limits, pagination),
and the error shape on every kind of failure."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest

from tests.server.live import LiveServer, seeded_server
from tests.server.seed import PASSWORD

LIMITS = {"SHOWLAB_MAX_REQUEST_BYTES": "65536", "SHOWLAB_MAX_FORMATION_POINTS": "50",
          "SHOWLAB_PAGE_SIZE_MAX": "5", "SHOWLAB_PAGE_SIZE_DEFAULT": "2",
          "SHOWLAB_LOGIN_MAX_FAILURES_PER_ACCOUNT": "3",
          "SHOWLAB_LOGIN_MAX_FAILURES_PER_ADDRESS": "1000"}
CSRF = "X-CSRF-Token"


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def server(request, tmp_path_factory) -> Iterator[LiveServer]:
    root = tmp_path_factory.mktemp(f"flows-{request.param}")
    with seeded_server(request.param, root, **LIMITS) as (live, _):
        yield live


def login(c: httpx.Client, user: str, password: str = PASSWORD) -> httpx.Response:
    return c.post("/auth/login", json={"username": user, "password": password})


def error(answer: httpx.Response) -> dict:
    body = answer.json()
    assert set(body) == {"error"} and set(body["error"]) == {"code", "message", "detail"}
    return body["error"]


def test_login_sets_safe_cookies_and_csrf_guards_unsafe_requests(server: LiveServer) -> None:
    with server.client() as c:
        answer = login(c, "STU_A")
        assert answer.status_code == 200
        body = answer.json()
        assert body["user"]["username"] == "stu_a"
        cookies = {h.split("=", 1)[0]: h.lower() for h in answer.headers.get_list("set-cookie")}
        assert "httponly" in cookies["showlab_session"]
        assert "samesite=lax" in cookies["showlab_session"]
        assert "secure" not in cookies["showlab_session"]            # plain http
        assert "httponly" not in cookies["showlab_csrf"]             # the page reads it
        assert c.cookies["showlab_csrf"] == body["csrf_token"]
        assert c.get("/me").json()["username"] == "stu_a"
        doc = {"name": "pair", "points": [[0, 0, 5], [3, 0, 5]], "colors": [[9, 9, 9]] * 2}
        refused = c.post("/formations", json=doc)
        assert refused.status_code == 403 and error(refused)["code"] == "csrf_failed"
        wrong = c.post("/formations", json=doc, headers={CSRF: "0" * 64})
        assert wrong.status_code == 403
        made = c.post("/formations", json=doc, headers={CSRF: body["csrf_token"]})
        assert made.status_code == 201
        # logout needs the token too, then the session is over on the server
        old = c.cookies["showlab_session"]
        assert c.post("/auth/logout").status_code == 403
        assert c.post("/auth/logout", headers={CSRF: body["csrf_token"]}).status_code == 204
    with server.client(cookies={"showlab_session": old}) as c:
        ended = c.get("/me")
        assert ended.status_code == 401 and "log in again" in error(ended)["message"]


def test_wrong_logins_are_alike_and_rate_limited(server: LiveServer) -> None:
    with server.client() as c:
        wrong = login(c, "stu_b", "not-the-password")
        nobody = login(c, "no-such-user", "not-the-password")
        assert wrong.status_code == nobody.status_code == 401
        assert error(wrong) == error(nobody)
        for _ in range(2):
            assert login(c, "stu_b", "still-wrong").status_code == 401
        limited = login(c, "stu_b")                   # even the right password now
        assert limited.status_code == 429
        assert error(limited)["code"] == "rate_limited"
        assert 1 <= int(limited.headers["retry-after"]) <= 15 * 60 + 1
        assert login(c, "stu_a").status_code == 200   # other accounts are unaffected


def test_tokens_are_shown_once_listed_and_revocable(server: LiveServer) -> None:
    with server.client() as c:
        csrf = {CSRF: login(c, "instr_a").json()["csrf_token"]}
        made = c.post("/tokens", json={"name": "ci runner", "lifetime_days": 7}, headers=csrf)
        assert made.status_code == 201
        secret, token = made.json()["secret"], made.json()["token"]
        assert secret.startswith(token["prefix"]) and len(secret) > 40
        too_long = c.post("/tokens", json={"name": "x", "lifetime_days": 9999}, headers=csrf)
        assert too_long.status_code == 422 and "days" in error(too_long)["message"]
        with server.client(headers={"Authorization": f"Bearer {secret}"}) as bearer:
            assert bearer.get("/me").json()["username"] == "instr_a"
            # a bearer request needs no CSRF token
            assert bearer.post("/formations", json={"points": [[0, 0, 1]],
                                                    "colors": [[0, 0, 0]]}).status_code == 201
        listed = c.get("/tokens", params={"limit": 5}).json()["items"]
        mine = next(t for t in listed if t["id"] == token["id"])
        assert mine["last_used_at"] is not None and "secret" not in mine
        assert secret not in c.get("/tokens").text
        assert c.delete(f"/tokens/{token['id']}", headers=csrf).status_code == 204
        with server.client(headers={"Authorization": f"Bearer {secret}"}) as bearer:
            revoked = bearer.get("/me")
            assert revoked.status_code == 401 and "revoked" in error(revoked)["message"]
        with server.client(headers={"Authorization": "Basic abc"}) as basic:
            assert basic.get("/me").status_code == 401


def test_formations_are_validated_and_size_limited(server: LiveServer) -> None:
    with server.client() as c:
        csrf = {CSRF: login(c, "stu_a2").json()["csrf_token"]}

        def post(doc):
            return c.post("/formations", json=doc, headers=csrf)

        made = post({"format": "showlab-formation", "version": 1, "name": "line",
                     "points": [[0, 0, 10], [2, 0, 10]], "colors": [[255, 0, 0], [0, 0, 255]]})
        assert made.status_code == 201
        stored = c.get(f"/formations/{made.json()['id']}").json()
        assert stored["n_points"] == 2 and stored["data"]["points"][1] == [2.0, 0.0, 10.0]
        for doc, code, words in [
                ({"points": [[0, 0, 1]]}, "invalid_request", "body.colors: Field required"),
                ({"points": [[0, 0]], "colors": [[0, 0, 0]]}, "invalid_request", "points"),
                ({"points": [[0, 0, 1]], "colors": [[300, 0, 0]]}, "invalid_request", "255"),
                ({"points": [[0, 0, "x"]], "colors": [[0, 0, 0]]}, "invalid_request", "number"),
                ({"points": [], "colors": []}, "invalid_request", "at least 1"),
                ({"format": "showlab-plan", "points": [[0, 0, 1]], "colors": [[0, 0, 0]]},
                 "invalid_request", "format"),
                ({"points": [[0, 0, 1]], "colors": [[0, 0, 0]], "colour": 1}, "invalid_request",
                 "colour: Extra inputs are not permitted"),
                ({"name": " ", "points": [[0, 0, 1]], "colors": [[0, 0, 0]]}, "invalid_input",
                 "blank"),
                ({"points": [[0, 0, 1], [1, 0, 1]], "colors": [[0, 0, 0]]}, "invalid_input",
                 "colors must have shape (2, 3)")]:
            bad = post(doc)
            assert bad.status_code == 422, doc
            assert error(bad)["code"] == code and words in error(bad)["message"], error(bad)
        many = post({"points": [[i, 0, 1] for i in range(51)], "colors": [[0, 0, 0]] * 51})
        assert many.status_code == 413 and error(many)["detail"] == {"max_points": 50}
        huge = c.post("/formations", content=b"{" + b" " * 70000 + b"}", headers={
            **csrf, "content-type": "application/json"})
        assert huge.status_code == 413 and error(huge)["code"] == "too_large"
        not_json = c.post("/formations", content=b"[1, 2", headers={
            **csrf, "content-type": "application/json"})
        assert not_json.status_code == 422 and error(not_json)["code"] == "invalid_request"


def test_chunked_bodies_are_cut_off_at_the_limit(server: LiveServer) -> None:
    def chunks():
        for _ in range(20):
            yield b" " * 8192

    with server.client() as c:
        csrf = {CSRF: login(c, "stu_a2").json()["csrf_token"]}
        answer = c.post("/formations", content=chunks(),
                        headers={**csrf, "content-type": "application/json"})
    assert answer.status_code == 413 and error(answer)["code"] == "too_large"


def test_lists_are_paginated(server: LiveServer) -> None:
    with server.client() as c:
        csrf = {CSRF: login(c, "ta_a").json()["csrf_token"]}
        for i in range(3):
            assert c.post("/formations", json={"name": f"f{i}", "points": [[0, 0, 1]],
                                               "colors": [[0, 0, 0]]},
                          headers=csrf).status_code == 201
        first = c.get("/formations").json()                 # default page size 2
        assert (len(first["items"]), first["total"], first["limit"]) == (2, 4, 2)
        rest = c.get("/formations", params={"offset": 2, "limit": 5}).json()
        ids = [f["id"] for f in first["items"] + rest["items"]]
        assert len(ids) == 4 == len(set(ids)) and ids == sorted(ids, reverse=True)
        capped = c.get("/formations", params={"limit": 6}).json()    # the maximum is 5
        assert (capped["limit"], len(capped["items"])) == (5, 4)
        assert c.get("/formations", params={"offset": -1}).status_code == 422


def test_every_failure_has_the_error_shape(server: LiveServer) -> None:
    with server.client() as c:
        assert error(c.get("/no/such/route"))["code"] == "not_found"
        assert error(c.put("/healthz"))["code"] == "method_not_allowed"
        assert error(c.post("/auth/login", json={"username": ""}))["code"] == "invalid_request"
        assert error(c.get("/formations/abc"))["code"] in ("not_authenticated",
                                                          "invalid_request")
    assert httpx.get(f"{server.url}/docs").status_code == 200
    schema = httpx.get(f"{server.url}/api/v1/openapi.json").json()
    assert {"/api/v1/auth/login", "/api/v1/tokens/{token_id}", "/api/v1/formations/{formation_id}",
            "/api/v1/courses/{course_id}/members", "/api/v1/healthz"} <= set(schema["paths"])


def test_cookies_are_secure_behind_an_https_proxy(server: LiveServer) -> None:
    """cookie_secure=auto: a trusted local proxy's X-Forwarded-Proto: https makes the cookies
    Secure."""
    with server.client(headers={"X-Forwarded-Proto": "https"}) as c:
        answer = login(c, "stu_a")
    assert answer.status_code == 200
    assert all("secure" in h.lower() for h in answer.headers.get_list("set-cookie"))


def test_concurrent_writes_all_succeed(server: LiveServer) -> None:
    """Many clients writing at once: each request waits its turn for the database instead of
    failing (SQLite raises 'database is locked' on a deferred transaction's late write)."""
    from concurrent.futures import ThreadPoolExecutor

    with server.client() as c:
        csrf = {CSRF: login(c, "instr_b").json()["csrf_token"]}
        secret = c.post("/tokens", json={"name": "load"}, headers=csrf).json()["secret"]

    def work(i: int) -> list[int]:
        with server.client(headers={"Authorization": f"Bearer {secret}"}) as mine:
            codes = []
            for k in range(6):
                made = mine.post("/formations", json={"name": f"c{i}-{k}", "points": [[0, 0, 1]],
                                                      "colors": [[0, 0, 0]]})
                codes += [made.status_code, mine.get("/formations").status_code]
            return codes

    with ThreadPoolExecutor(8) as pool:
        codes = [code for result in pool.map(work, range(8)) for code in result]
    assert codes.count(201) == 48 and codes.count(200) == 48, sorted(set(codes))
