"""Who may open which page, login and logout through the forms, CSRF on form posts, and the
error pages (HTML off the API, JSON on it; never a 500 for bad input)."""

from __future__ import annotations

from sqlalchemy import func, select

from server.db.models import Session as SessionRow
from tests.pages.site import MAX_FAILURES, Site, form_token, log_in, login_token
from tests.server.seed import PASSWORD


def test_a_guest_is_sent_to_the_login_page_and_back(site: Site) -> None:
    c = site.client()
    assert c.get("/").headers["location"] == "/login"
    to_login = c.get("/dashboard")
    assert to_login.status_code == 303 and to_login.headers["location"] == "/login?next=/dashboard"
    assert c.get("/login").status_code == 200
    answer = log_in(c, "stu_a", next_path="/dashboard")
    assert answer.status_code == 303 and answer.headers["location"] == "/dashboard"
    assert c.get("/").headers["location"] == "/dashboard"
    dashboard = c.get("/dashboard")
    assert "stu_a" in dashboard.text
    assert "default-src 'self'" in dashboard.headers["content-security-policy"]


def test_login_returns_only_to_this_site(site: Site) -> None:
    for target in ("//evil.example/x", "/\\evil.example", "https://evil.example/"):
        c = site.client()
        assert log_in(c, "stu_a", next_path=target).headers["location"] == "/dashboard"


def test_login_form_errors_are_next_to_the_fields(site: Site) -> None:
    c = site.client()
    empty = c.post("/login", data={"username": "", "password": "", "login_token": login_token(c)})
    assert empty.status_code == 422
    assert 'id="username-error">enter your username' in empty.text
    assert 'aria-invalid="true"' in empty.text
    wrong = log_in(c, "stu_a2", "not the password")
    assert wrong.status_code == 401 and "wrong username or password" in wrong.text
    assert 'value="stu_a2"' in wrong.text  # what was typed stays


def test_login_without_its_form_token_is_refused(site: Site) -> None:
    c = site.client()
    c.get("/login")
    forged = c.post("/login", data={"username": "stu_a", "password": PASSWORD,
                                    "login_token": "forged"})
    assert forged.status_code == 403 and "showlab_session" not in forged.cookies
    assert "the login form had expired" in forged.text


def test_login_is_rate_limited_like_the_api(site: Site) -> None:
    c = site.client()
    for _ in range(MAX_FAILURES):
        assert log_in(c, "ta_a", "wrong").status_code == 401
    limited = log_in(c, "ta_a", PASSWORD)
    assert limited.status_code == 429 and "too many failed logins" in limited.text


def test_logout_needs_the_form_token_and_ends_the_session(site: Site) -> None:
    c = site.logged_in("stu_b")
    page = c.get("/dashboard").text
    assert c.post("/logout", data={}).status_code == 403
    assert c.post("/logout", data={"csrf_token": "x" * 64}).status_code == 403
    with site.app.state.showlab.sessions() as db:
        before = db.scalar(select(func.count()).select_from(SessionRow))
    out = c.post("/logout", data={"csrf_token": form_token(page)})
    assert out.status_code == 303 and out.headers["location"] == "/login"
    with site.app.state.showlab.sessions() as db:
        assert db.scalar(select(func.count()).select_from(SessionRow)) == before - 1
    assert "You are logged out" in c.get("/login").text
    assert c.get("/dashboard").status_code == 303


def test_another_students_run_answers_404_like_a_missing_one(site: Site) -> None:
    own = site.world.runs["stu_a"][0]
    c = site.logged_in("stu_a2")
    for path in (f"/runs/{own}", f"/runs/{own}/fragment", f"/runs/{own}/show.viser",
                 f"/runs/{own}/skybrush.zip", "/runs/999999"):
        answer = c.get(path)
        assert answer.status_code == 404, path
        assert "Page not found" in answer.text and "<header" in answer.text
    other_course = site.world.assignments["course-b", "crossing_swap"]
    assert c.get(f"/assignments/{other_course}").status_code == 404
    unpublished = site.world.assignments["course-a", "lit_shape"]
    assert c.get(f"/assignments/{unpublished}").status_code == 404


def test_bad_addresses_are_pages_not_500s(site: Site) -> None:
    c = site.logged_in("stu_a")
    for path, status in (("/runs/abc", 422), ("/runs/0", 422), (f"/runs/{2**40}", 422),
                         ("/assignments/-1", 422), ("/no/such/page", 404),
                         ("/static/none.css", 404)):
        answer = c.get(path)
        assert answer.status_code == status, path
        assert answer.headers["content-type"].startswith("text/html"), path
        assert "Log out" in answer.text  # the layout, with the user's menu
    assert c.post("/dashboard").status_code == 405


def test_the_api_keeps_its_json_errors(site: Site) -> None:
    c = site.client()
    answer = c.get("/api/v1/nothing")
    assert answer.status_code == 404 and answer.json()["error"]["code"] == "not_found"
    assert c.get("/api/v1/me").json()["error"]["code"] == "not_authenticated"
    user = site.logged_in("stu_a")
    assert user.get("/api/v1/runs/abc").json()["error"]["code"] == "invalid_request"
    assert user.get("/api/v1/runs/999999").json()["error"]["code"] == "not_found"


def test_an_unexpected_error_is_a_500_page_without_details(site: Site) -> None:
    def boom() -> None:
        raise RuntimeError("secret internals")

    site.app.add_api_route("/test-boom", boom, include_in_schema=False)
    answer = site.client().get("/test-boom")
    assert answer.status_code == 500 and "Something went wrong" in answer.text
    assert "secret internals" not in answer.text and "Traceback" not in answer.text
