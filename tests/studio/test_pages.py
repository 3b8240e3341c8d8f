"""The studio's and show builder's pages through a real server with a browser session
(cookie + the form's CSRF field): who may open them, and the plain forms (rename, delete)
that work without JavaScript — a refused one says why next to the field and changes nothing."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator

import httpx
import pytest

from tests.server.seed import PASSWORD


def browser(world, username: str) -> tuple[httpx.Client, str]:
    c = httpx.Client(base_url=world[0].url, timeout=30.0, follow_redirects=False)
    login = c.post("/api/v1/auth/login", json={"username": username, "password": PASSWORD})
    assert login.status_code == 200, login.text
    return c, login.json()["csrf_token"]


@pytest.fixture(scope="module")
def carol(world) -> Iterator[tuple[httpx.Client, str]]:
    c, csrf = browser(world, "stu_b")
    yield c, csrf
    c.close()


@pytest.fixture(scope="module")
def dave(world) -> Iterator[tuple[httpx.Client, str]]:
    c, csrf = browser(world, "instr_b")
    yield c, csrf
    c.close()


def made(c: httpx.Client, csrf: str, name: str, n: int = 6) -> int:
    shown = c.post("/api/v1/formations/preview", json={"kind": "ring", "drones": n},
                   headers={"X-CSRF-Token": csrf}).json()
    answer = c.post("/api/v1/formations", headers={"X-CSRF-Token": csrf}, json={
        "name": name, "points": shown["points"], "colors": shown["colors"]})
    assert answer.status_code == 201, answer.text
    return answer.json()["id"]


def test_a_guest_is_sent_to_log_in(world) -> None:
    with httpx.Client(base_url=world[0].url) as guest:
        for path in ("/studio", "/shows", "/shows/new"):
            answer = guest.get(path)
            assert answer.status_code == 303 and answer.headers["location"] == \
                f"/login?next={path}"


def test_the_studio_lists_my_formations_and_every_generator(carol) -> None:
    c, csrf = carol
    fid = made(c, csrf, "listed ring")
    page = c.get("/studio")
    assert page.status_code == 200
    assert f'data-formation="{fid}"' in page.text and 'value="listed ring"' in page.text
    assert len(re.findall(r'<option value="(grid|grid3d|line|ring|polygon|star|heart|sphere|'
                          r'helix|text|image|mesh|csv)"', page.text)) == 13
    assert f'/api/v1/formations/{fid}/export.csv' in page.text
    assert "studio/scene.js" in page.text or "studio/studio.js" in page.text


def test_rename_by_form(carol) -> None:
    c, csrf = carol
    fid = made(c, csrf, "old name")
    done = c.post(f"/studio/formations/{fid}/rename", data={"csrf_token": csrf,
                                                            "name": "new name"})
    assert done.status_code == 303 and done.headers["location"] == "/studio#my-formations"
    assert c.get(f"/api/v1/formations/{fid}").json()["name"] == "new name"
    refused = c.post(f"/studio/formations/{fid}/rename", data={"csrf_token": csrf,
                                                               "name": "   "})
    assert refused.status_code == 422
    assert 'id="name-error"' in refused.text and "give the formation a name" in refused.text
    assert c.get(f"/api/v1/formations/{fid}").json()["name"] == "new name"
    forged = c.post(f"/studio/formations/{fid}/rename", data={"name": "forged"})
    assert forged.status_code == 403
    assert c.get(f"/api/v1/formations/{fid}").json()["name"] == "new name"


def test_delete_by_form(carol) -> None:
    c, csrf = carol
    fid = made(c, csrf, "short-lived")
    done = c.post(f"/studio/formations/{fid}/delete", data={"csrf_token": csrf})
    assert done.status_code == 303
    assert c.get(f"/api/v1/formations/{fid}").status_code == 404


def test_someone_elses_formation_and_show_pages_are_404(carol, dave) -> None:
    c, csrf = carol
    fid = made(c, csrf, "carol's")
    show = c.post("/api/v1/shows", headers={"X-CSRF-Token": csrf}, json={
        "name": "carol's show", "steps": [{"formation_id": fid}]}).json()["id"]
    other, other_csrf = dave
    for answer in (other.post(f"/studio/formations/{fid}/rename",
                              data={"csrf_token": other_csrf, "name": "mine now"}),
                   other.post(f"/studio/formations/{fid}/delete",
                              data={"csrf_token": other_csrf}),
                   other.get(f"/shows/{show}"),
                   other.post(f"/shows/{show}/delete", data={"csrf_token": other_csrf})):
        assert answer.status_code == 404
        assert "text/html" in answer.headers["content-type"]
    assert c.get(f"/api/v1/formations/{fid}").json()["name"] == "carol's"
    assert c.get(f"/api/v1/shows/{show}").status_code == 200


def boot_of(page: str) -> dict:
    found = re.search(r'<script type="application/json" id="boot">(.*?)</script>', page, re.S)
    assert found, "the builder's boot data is missing"
    return json.loads(found.group(1))


def test_the_builder_gets_my_formations_and_the_show(carol) -> None:
    c, csrf = carol
    fid = made(c, csrf, "for a show")
    fresh = boot_of(c.get("/shows/new").text)
    assert fresh["show_id"] is None and fresh["spec"] is None
    assert fid in [f["id"] for f in fresh["formations"]]
    assert fresh["methods"][0] == "auto" and "rainbow" in fresh["effects"]
    sid = c.post("/api/v1/shows", headers={"X-CSRF-Token": csrf}, json={
        "name": "</script><b>x</b>", "steps": [{"formation_id": fid, "hold_s": 4}]}).json()["id"]
    page = c.get(f"/shows/{sid}").text
    assert "<b>x</b>" not in page                                 # escaped, in HTML and JSON
    assert boot_of(page)["spec"]["steps"][0]["hold_s"] == 4
    listed = c.get("/shows").text
    assert f'href="/shows/{sid}"' in listed and "not planned" in listed
    gone = c.post(f"/shows/{sid}/delete", data={"csrf_token": csrf})
    assert gone.status_code == 303 and c.get(f"/api/v1/shows/{sid}").status_code == 404


def test_a_student_without_formations_is_sent_to_the_studio(world) -> None:
    c, csrf = browser(world, "loner")
    try:
        mine = c.get("/api/v1/formations").json()["items"]
        for f in mine:
            c.delete(f"/api/v1/formations/{f['id']}", headers={"X-CSRF-Token": csrf})
        page = c.get("/shows/new").text
        assert "you have none yet" in page and 'href="/studio"' in page
        assert 'id="boot"' not in page
    finally:
        c.close()
