"""The student pages' content: dashboard, assignment (README, constraints, scenarios, token,
submit form and its refusals), run (result, hotspots, plots, output, downloads, playback
scene), and what a hidden test scenario shows."""

from __future__ import annotations

import io
import re
import zipfile
from datetime import timedelta

from sqlalchemy import func, select

from server.db.base import utcnow
from server.db.models import Assignment, Run, Submission
from server.grading.downloads import SKYBRUSH_FILE
from server.viewer.export import SCENE_FILE
from tests.pages.site import MAX_SCRIPT_BYTES, Site, form_token

STARTER = "from client_api import Show\n\nwith Show.from_env() as show:\n    pass\n"


def count_submissions(site: Site) -> int:
    with site.app.state.showlab.sessions() as db:
        return db.scalar(select(func.count()).select_from(Submission)) or 0


def test_dashboard_lists_my_courses_assignments_and_runs(site: Site) -> None:
    page = site.logged_in("stu_a").get("/dashboard").text
    quick = site.world.assignments["course-a", "crossing_swap"]
    assert f'href="/assignments/{quick}"' in page
    assert "Crossing swap" in page and "no due date" in page
    assert f'href="/assignments/{site.world.assignments["course-a", "lit_shape"]}"' not in page
    for run_id in site.world.runs["stu_a"]:
        assert f'href="/runs/{run_id}"' in page
    assert "hidden test" in page and "status-done" in page
    empty = site.logged_in("loner").get("/dashboard").text
    assert "You are not in any course yet" in empty and "No runs yet" in empty


def test_assignment_page_shows_readme_constraints_and_visible_scenarios(site: Site) -> None:
    quick = site.world.assignments["course-a", "crossing_swap"]
    page = site.logged_in("stu_a2").get(f"/assignments/{quick}").text
    assert '<article class="prose"><h1>' in page  # the README, rendered
    assert "Safe distance d_safe" in page and "Collision risk bound" in page
    assert "<th scope=\"row\">calm</th>" in page
    assert "slow-link" not in page  # the hidden test scenario's name is not shown
    assert "1 hidden test scenario counts" in page
    assert f'href="/api/v1/assignments/{quick}/starter"' in page
    assert "pip install http://testserver/client/showlab_client-" in page
    assert "export SHOWLAB_SERVER=http://testserver" in page
    assert "showlab submit crossing_swap my_show.py" in page
    assert "You have not submitted yet" in page


def test_a_token_made_on_the_page_is_shown_once_and_works(site: Site) -> None:
    c = site.logged_in("stu_a2")
    quick = site.world.assignments["course-a", "crossing_swap"]
    page = c.get(f"/assignments/{quick}").text
    made = c.post(f"/assignments/{quick}/tokens", data={"csrf_token": form_token(page)})
    assert made.status_code == 200
    secret = re.search(r'<code class="copyable" id="token">([^<]+)</code>', made.text).group(1)
    assert f"export SHOWLAB_TOKEN={secret}" in made.text
    assert secret not in c.get(f"/assignments/{quick}").text
    me = site.client().get("/api/v1/me", headers={"Authorization": f"Bearer {secret}"})
    assert me.status_code == 200 and me.json()["username"] == "stu_a2"
    assert c.post(f"/assignments/{quick}/tokens", data={}).status_code == 403


def test_bad_submissions_are_refused_next_to_the_field_and_nothing_is_stored(site: Site) -> None:
    c = site.logged_in("stu_a2")
    quick = site.world.assignments["course-a", "crossing_swap"]
    token = form_token(c.get(f"/assignments/{quick}").text)
    before = count_submissions(site)
    cases = [
        ({}, None, 422, "choose your .py file, or paste the script below"),
        ({}, ("show.txt", b"print(1)\n"), 422, "is not a Python file"),
        ({}, ("show.py", b"x = 1\n" * MAX_SCRIPT_BYTES), 413, f"at most {MAX_SCRIPT_BYTES}"),
        ({}, ("show.py", "print('é')\n".encode("latin-1")), 422, "is not UTF-8 text"),
        ({"source": "def broken(:\n"}, None, 422, "is not valid Python: line 1"),
        ({"source": "   \n"}, None, 422, "choose your .py file"),
    ]
    for fields, upload, status, message in cases:
        files = {"script": upload} if upload else {"script": ("", b"")}
        answer = c.post(f"/assignments/{quick}/submissions",
                        data={"csrf_token": token, **fields}, files=files)
        assert answer.status_code == status, (fields, upload, answer.text[-500:])
        error = re.search(r'<p class="field-error" id="script-error">([^<]+)</p>', answer.text)
        assert error and message in error.group(1).replace("&#39;", "'"), message
        assert 'aria-invalid="true"' in answer.text
    kept = c.post(f"/assignments/{quick}/submissions",
                  data={"csrf_token": token, "source": "def broken(:\n"})
    assert "def broken(:" in kept.text  # the pasted text is kept for fixing
    no_csrf = c.post(f"/assignments/{quick}/submissions", data={"source": STARTER})
    assert no_csrf.status_code == 403
    assert count_submissions(site) == before


def test_a_submission_goes_to_its_run_and_the_limit_is_a_form_message(site: Site) -> None:
    c = site.logged_in("stu_a2")
    quick = site.world.assignments["course-a", "crossing_swap"]
    with site.app.state.showlab.sessions() as db, db.begin():
        db.get(Assignment, quick).submission_limit = 1
    try:
        token = form_token(c.get(f"/assignments/{quick}").text)
        sent = c.post(f"/assignments/{quick}/submissions",
                      data={"csrf_token": token}, files={"script": ("show.py", STARTER.encode())})
        assert sent.status_code == 303 and sent.headers["location"].startswith("/runs/")
        run_page = c.get(sent.headers["location"])
        assert "Submitted version 1: 2 run(s) queued." in run_page.text
        assert 'data-poll="/runs/' in run_page.text and "updates by itself" in run_page.text
        assert "v1" in c.get(f"/assignments/{quick}").text
        before = count_submissions(site)
        over = c.post(f"/assignments/{quick}/submissions",
                      data={"csrf_token": token, "source": STARTER})
        assert over.status_code == 429
        assert "you have used all 1 submissions of this assignment" in over.text
        assert count_submissions(site) == before
    finally:
        with site.app.state.showlab.sessions() as db, db.begin():
            db.get(Assignment, quick).submission_limit = None


def test_a_finished_run_shows_its_result_plots_and_downloads(site: Site) -> None:
    c = site.logged_in("stu_a")
    run_id = site.world.runs["stu_a"][0]  # calm: validation
    page = c.get(f"/runs/{run_id}").text
    assert 'data-status="done"' in page and "data-poll=" not in page
    for text in ("Rubric", "no-collisions", "Max P(collision)", "Min separation", "Makespan",
                 "Mission time", "Completion", "Hotspots", "Script output"):
        assert text in page, text
    assert page.count('<tr data-t="') >= 1  # hotspot rows, each with its time
    with site.app.state.showlab.sessions() as db:
        target = db.get(Run, run_id).target  # the grader's check of the target formation
    assert target is not None and target["reached"]
    assert f"target formation reached at {target['first_s']:.1f} s" in page
    assert "no targets" not in page
    assert page.count('<figure class="chart"><svg') == 3
    assert "Minimum separation over time" in page and "d_safe 1 m" in page
    assert f'src="/viewer/client?playbackPath=/runs/{run_id}/show.viser&amp;darkMode"' in page
    fragment = c.get(f"/runs/{run_id}/fragment")
    assert fragment.text.lstrip().startswith('<section id="run-result"')
    assert fragment.headers["cache-control"] == "no-store"


def test_run_downloads_and_the_scene_made_on_first_request(site: Site) -> None:
    c = site.logged_in("stu_a")
    run_id = site.world.runs["stu_a"][0]
    folder = site.settings.data_dir / "runs" / str(run_id)
    assert (folder / SKYBRUSH_FILE).exists()  # written by the worker with the recording
    archive = zipfile.ZipFile(io.BytesIO(c.get(f"/runs/{run_id}/skybrush.zip").content))
    names = archive.namelist()
    assert len(names) == 8 and names[0] == "drone_0001.csv"  # crossing_swap flies 8 drones
    assert archive.read(names[0]).decode().startswith("Time [msec],x [m],y [m],z [m]")
    assert not (folder / SCENE_FILE).exists()
    scene = c.get(f"/runs/{run_id}/show.viser")
    assert scene.status_code == 200 and len(scene.content) > 1000
    assert (folder / SCENE_FILE).read_bytes() == scene.content  # kept for the next request
    client = c.get("/viewer/client")
    assert client.status_code == 200 and client.headers["content-type"].startswith("text/html")
    assert c.get(f"/api/v1/runs/{run_id}/report").json()["drones"] == 8


def test_a_hidden_test_run_shows_its_status_only(site: Site) -> None:
    c = site.logged_in("stu_a")
    hidden = site.world.runs["stu_a"][1]  # slow-link: test
    page = c.get(f"/runs/{hidden}").text
    assert "hidden test scenario" in page and 'data-status="done"' in page
    for secret in ("Rubric", "Hotspots", "Script output", "/show.viser", "Downloads"):
        assert secret not in page, secret
    assert c.get(f"/runs/{hidden}/show.viser").status_code == 403
    assert c.get(f"/runs/{hidden}/skybrush.zip").status_code == 403
    staff = site.logged_in("instr_a").get(f"/runs/{hidden}").text
    assert "Rubric" in staff and "Hotspots" in staff


def test_a_hidden_run_shows_its_score_once_published_after_the_due_date(site: Site) -> None:
    c = site.logged_in("stu_a")
    hidden = site.world.runs["stu_a"][1]
    quick = site.world.assignments["course-a", "crossing_swap"]
    assert "points</span>" not in c.get(f"/runs/{hidden}").text
    with site.app.state.showlab.sessions() as db, db.begin():
        row = db.get(Assignment, quick)
        row.scores_published, row.due_at = True, utcnow() - timedelta(days=1)
    try:
        page = c.get(f"/runs/{hidden}").text
        assert re.search(r'<span class="score"><strong>[\d.]+</strong> / 100 points</span>', page)
        assert "Rubric" not in page and "/show.viser" not in page
    finally:
        with site.app.state.showlab.sessions() as db, db.begin():
            row = db.get(Assignment, quick)
            row.scores_published, row.due_at = False, None
