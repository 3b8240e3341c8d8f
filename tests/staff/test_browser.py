"""The staff pages in a real browser against the real server (``showlab serve`` on
loopback, one grading worker): an instructor opens the course page and the gradebook,
filters and sorts it without a reload, exports the Canvas CSV and checks its rows, opens the
grading report and prints it to PDF, adds an adjustment on a run and regrades it, watching
the progress bar finish without a reload. axe-core finds no serious or critical violation on
these pages; screenshots go to docs/images/pages/ when
SHOWLAB_UPDATE_DOCS_IMAGES=1 (tests/docs_images.py).

The class: the seeded course-a (tests/server/seed.py) plus four students in two sections,
with a solution, a copy of it, the starter, a late solution and a script that crashes, all
graded for real before the server starts.
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest
from sqlalchemy import select

from server.accounts.courses import enrol
from server.accounts.submissions import create_submission
from server.accounts.users import create_user
from server.db.base import utcnow
from server.db.engine import transaction
from server.db.models import Assignment, Course, CourseRole, User
from server.grading.queue import claim, execute
from tests.docs_images import images_folder
from tests.pages.site import make_site
from tests.pages.test_browser import LAPTOP, ROOT, no_serious_violations, shot
from tests.server.live import LiveServer
from tests.server.seed import PASSWORD
from tests.staff.conftest import Staffed

pytestmark = [pytest.mark.browser, pytest.mark.slow]
SWAP = ROOT / "assignments" / "crossing_swap"
#: username -> (display name, section, script)
CLASS = {"stu_a2": ("Ada Lovelace", "Tuesday", "solution"),
         "bcopy": ("Ben Copy", "Tuesday", "copy"),
         "cstart": ("Cleo Start", "Thursday", "starter"),
         "dlate": ("Dan Late", "Thursday", "late"),
         "ecrash": ("Eve Crash", "Thursday", "crash")}


def script(kind: str) -> str:
    solution = (SWAP / "solution.py").read_text()
    return {"solution": solution, "late": solution,
            "copy": "# my own work\n" + solution.replace("target", "goal_points"),
            "starter": (SWAP / "starter.py").read_text(),
            "crash": "raise RuntimeError('the show crashed on purpose')\n"}[kind]


@pytest.fixture(scope="module")
def classroom(tmp_path_factory) -> Iterator[Staffed]:
    root = tmp_path_factory.mktemp("staff-browser")
    site = make_site(root)
    state = site.app.state.showlab
    with transaction(state.sessions) as db:
        course = db.get(Course, site.world.courses["course-a"])
        row = db.get(Assignment, site.world.assignments["course-a", "crossing_swap"])
        row.late_penalty_per_day, row.late_penalty_cap = 0.1, 0.5
        for name, (display, section, kind) in CLASS.items():
            user = db.scalar(select(User).where(User.username == name)) or create_user(
                db, state.hasher, name, password=PASSWORD, display_name=display)
            user.display_name = display
            enrol(db, course, user, CourseRole.STUDENT, section)
            row.due_at = utcnow() - timedelta(hours=47) if kind == "late" else None
            create_submission(db, row, user, script(kind))
        row.due_at = None
    while (run_id := claim(state.sessions, "tests")) is not None:
        execute(state.sessions, state.catalogue, site.settings.data_dir, run_id)
    state.engine.dispose()
    server = LiveServer(root / "data", site.settings.database_url, SHOWLAB_WORKERS="1").start()
    try:
        yield Staffed(server, site.world)
    finally:
        server.stop()


def log_in(page, url: str, username: str) -> None:  # noqa: ANN001
    page.goto(f"{url}/login")
    page.fill("#username", username)
    page.fill("#password", PASSWORD)
    page.keyboard.press("Enter")
    page.wait_for_url("**/dashboard")


def visible_students(page) -> list[str]:  # noqa: ANN001
    return page.eval_on_selector_all(
        "#gradebook tbody tr:not([hidden])", "rows => rows.map(r => r.dataset.student)")


def test_an_instructor_grades_in_the_browser(classroom: Staffed, browser_page, tmp_path) -> None:
    url, page = classroom.server.url, browser_page
    page.set_viewport_size(LAPTOP)
    refused = []
    page.on("console", lambda m: refused.append(m.text) if "Content Security Policy" in m.text
            else None)
    log_in(page, url, "instr_a")

    page.goto(f"{url}/courses/{classroom.course}")
    assert "tuesday: 2" in page.inner_text("#students").lower()
    no_serious_violations(page)
    shot(page, "staff-course")

    page.goto(f"{url}/courses/{classroom.course}/gradebook")
    page.evaluate("window.__notReloaded = true")
    assert len(visible_students(page)) == 6
    page.fill("#q", "thursday")
    assert sorted(visible_students(page)) == ["cstart", "dlate", "ecrash"]
    assert "3 of 6 students shown" in page.inner_text("#gradebook-count")
    page.fill("#q", "")
    page.click("#gradebook thead a.sort >> text=Total")
    page.click("#gradebook thead a.sort >> text=Total")  # again: the best first
    order = visible_students(page)
    assert order[0] in {"stu_a2", "bcopy"} and order[-1] in {"ecrash", "stu_a"}
    assert page.evaluate("window.__notReloaded === true"), "sorting reloaded the page"
    assert page.locator("#gradebook thead .arrow").count() == 1
    assert page.get_attribute("#gradebook thead th[aria-sort]", "aria-sort") == "descending"
    assert "late 2 d" in page.inner_text("tr[data-student=dlate]")
    no_serious_violations(page)
    shot(page, "staff-gradebook")

    with page.expect_download() as download:
        page.click("#export-canvas")
    rows = list(csv.reader(io.StringIO(Path(download.value.path()).read_text())))
    assert rows[0][:5] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
    assert rows[0][5] == f"Crossing swap ({classroom.assignment})"
    assert rows[1][0] == "Points Possible" and rows[1][5] == "100"
    by_login = {r[3]: r for r in rows[2:]}
    assert set(by_login) == {"stu_a", *CLASS}
    assert by_login["bcopy"][0] == "Copy, Ben" and by_login["bcopy"][4] == "Tuesday"
    assert float(by_login["stu_a2"][5]) == pytest.approx(100, abs=1)
    assert float(by_login["dlate"][5]) < float(by_login["stu_a2"][5])  # the late penalty

    page.goto(f"{url}/assignments/{classroom.assignment}/report")
    assert re.search(r"Submitted\s+6", page.inner_text(".report-figures"))
    assert page.locator("figure.chart svg").count() == 4
    assert "bcopy" in page.inner_text("section:has(#similar-h) table")
    no_serious_violations(page)
    shot(page, "staff-report")
    pdf = tmp_path / "report.pdf"
    page.emulate_media(media="print")
    page.pdf(path=str(pdf), format="A4", print_background=False)
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF") and len(data) > 20_000
    assert b"/Type /Page" in data
    page.screenshot(path=str(images_folder("pages") / "staff-report-print.png"),
                    full_page=True)
    page.emulate_media(media="screen")

    page.click("tr:has-text('Cleo Start') a[href$='/staff']")
    page.wait_for_url(re.compile(r".*/runs/\d+/staff$"))
    page.fill("#points", "7.5")
    page.fill("#comment", "Row B was reached after the deadline run; partial credit")
    page.click("form[action$='/adjustments'] button")
    page.wait_for_url(re.compile(r".*/runs/\d+/staff(#adjustments)?$"))
    assert "+7.5" in page.inner_text("#adjustments")
    assert "instr_a" in page.inner_text("#adjustments")
    no_serious_violations(page)
    shot(page, "staff-run")

    page.click("text=Regrade this submission")
    page.wait_for_url(re.compile(r".*/jobs/\d+$"))
    page.evaluate("window.__notReloaded = true")
    page.wait_for_selector("#job-progress[data-status='done']", timeout=180_000)
    assert page.evaluate("window.__notReloaded === true"), "the job page reloaded"
    assert "2 of 2 runs finished" in page.inner_text("#job-progress")
    no_serious_violations(page)
    shot(page, "staff-regrade")

    page.goto(f"{url}/assignments/{classroom.assignment}/edit")
    page.wait_for_selector(".preview-3d canvas[data-drones='16']", timeout=30_000)
    no_serious_violations(page)
    shot(page, "staff-settings")
    assert not refused, refused  # every script of these pages is allowed by their CSP
