"""Who may watch: the owner, the course's staff and admins (session cookie or API token);
anyone with a valid watch link; nobody else (404 for the page, its assets and the WebSocket,
exactly as for a session that does not exist)."""

from __future__ import annotations

import time

import httpx
import pytest
from websockets.exceptions import InvalidStatus

from server.watch.access import WATCH_COOKIE
from server.watch.tokens import token_expiry, watch_token
from tests.watch.feeds import FrameFeed
from tests.watch.wire import watcher

ALLOWED = ("owner", "ta", "instructor", "admin")
REFUSED = ("classmate", "outsider", None)


def view_ws(course, session: str = "s1", query: str = "") -> str:  # noqa: ANN001
    return f"{course.ws_url}/sessions/{session}/view{query}"


def secret(course) -> bytes:  # noqa: ANN001
    return course.app.state.showlab.settings.secret


def socket_status(url: str, headers: dict[str, str]) -> int:
    """101 when the WebSocket opens, else the HTTP status of the refusal."""
    try:
        with watcher(url, headers) as ws:
            ws.recv(timeout=10.0)
            return 101
    except InvalidStatus as refused:
        return refused.response.status_code


@pytest.mark.parametrize("name", ALLOWED)
def test_the_owner_and_the_courses_staff_may_watch(course, live, name):
    with course.client(name) as c:
        assert c.get("/sessions/s1/view").status_code == 200
        assert c.get("/sessions/s1/view/index.html").status_code == 200
    assert socket_status(view_ws(course), course.cookie(name)) == 101
    with httpx.Client(base_url=course.url, headers=course.bearer(name)) as c:
        assert c.get("/sessions/s1/view").status_code == 200


@pytest.mark.parametrize("name", REFUSED)
def test_anyone_else_finds_no_such_session(course, live, name):
    with course.client(name) as c:
        for path in ("/sessions/s1/view", "/sessions/s1/view/index.html",
                     "/sessions/nope/view"):
            answer = c.get(path)
            assert answer.status_code == 404, path
            assert "open a watch link" in answer.text  # the JSON error, or the error page
    headers = course.cookie(name) if name else {}
    assert socket_status(view_ws(course), headers) == 404
    assert live.view is None  # a refused request starts nothing


def test_a_session_in_no_course_is_the_owners_and_the_admins_only(course):
    feed = FrameFeed(2)
    course.registry.register(feed.show("solo", course.user_ids["owner"], None))
    for name, status in (("owner", 200), ("admin", 200), ("ta", 404), ("instructor", 404)):
        with course.client(name) as c:
            assert c.get("/sessions/solo/view").status_code == status, name


def test_a_watch_link_opens_the_view_for_anyone_who_has_it(course, live):
    made = httpx.post(f"{course.url}/api/v1/sessions/s1/watch-links",
                      json={"lifetime_s": 600}, headers=course.bearer("owner"))
    assert made.status_code == 201, made.text
    link = made.json()
    assert link["url"].startswith(f"{course.url}/sessions/s1/view?watch=")
    with httpx.Client(timeout=30.0) as anonymous:
        first = anonymous.get(link["url"])
        # The token moves into a cookie of this view only, and the address loses it.
        assert first.status_code == 303 and first.headers["location"] == "/sessions/s1/view"
        cookie = first.headers["set-cookie"]
        assert "Path=/sessions/s1/view" in cookie and "HttpOnly" in cookie
        token = anonymous.cookies[WATCH_COOKIE]
        assert token_expiry(secret(course), "s1", token) is not None
        assert anonymous.get(f"{course.url}/sessions/s1/view").status_code == 200
        assert anonymous.get(f"{course.url}/sessions/s1/view/index.html").status_code == 200
    assert socket_status(view_ws(course), {"Cookie": f"{WATCH_COOKIE}={token}"}) == 101
    assert socket_status(view_ws(course, query=f"?watch={token}"), {}) == 101


def test_staff_may_make_watch_links_and_other_students_may_not(course, live):
    url = f"{course.url}/api/v1/sessions/s1/watch-links"
    assert httpx.post(url, headers=course.bearer("ta")).status_code == 201
    assert httpx.post(url, headers=course.bearer("classmate")).status_code == 404
    assert httpx.post(url, headers=course.bearer("outsider")).status_code == 404
    assert httpx.post(f"{course.url}/api/v1/sessions/none/watch-links",
                      headers=course.bearer("owner")).status_code == 404
    assert httpx.post(url).status_code == 401
    # A browser session must send its CSRF token to make one.
    cookies = {"showlab_session": course.sessions["owner"]}
    assert httpx.post(url, cookies=cookies).status_code == 403
    assert httpx.post(url, cookies=cookies,
                      headers={"X-CSRF-Token": course.csrf["owner"]}).status_code == 201
    too_long = httpx.post(url, json={"lifetime_s": 8 * 24 * 3600},
                          headers=course.bearer("owner"))
    assert too_long.status_code == 422


@pytest.mark.parametrize("kind", ["expired", "forged", "other session", "garbage"])
def test_a_bad_watch_token_finds_no_such_session(course, live, kind):
    now = int(time.time())
    key = secret(course)
    token = {"expired": watch_token(key, "s1", now - 1),
             "forged": watch_token(b"not the server's key" * 2, "s1", now + 600),
             "other session": watch_token(key, "s2", now + 600),
             "garbage": "12345.abc"}[kind]
    with httpx.Client(base_url=course.url) as anonymous:
        assert anonymous.get(f"/sessions/s1/view?watch={token}").status_code == 404
        anonymous.cookies.set(WATCH_COOKIE, token)
        assert anonymous.get("/sessions/s1/view").status_code == 404
    assert socket_status(view_ws(course), {"Cookie": f"{WATCH_COOKIE}={token}"}) == 404
    assert socket_status(view_ws(course, query=f"?watch={token}"), {}) == 404


def test_a_page_of_another_site_may_not_open_the_socket(course, live):
    headers = {**course.cookie("owner"), "Origin": "http://evil.example"}
    assert socket_status(view_ws(course), headers) == 403
    same = {**course.cookie("owner"), "Origin": course.url}
    assert socket_status(view_ws(course), same) == 101
    proxied = {**course.cookie("owner"), "Origin": "https://shows.example.edu",
               "X-Forwarded-Host": "shows.example.edu"}  # behind a TLS reverse proxy
    assert socket_status(view_ws(course), proxied) == 101
