"""The student pages in a real browser against the real server (``showlab serve`` on
loopback, its demo data, one grading worker): log in with a demo login, submit the starter
and then the solution of crossing_swap, watch each run finish without a reload, click a
hotspot and see the 3D playback jump there; another student's run is a 404 page; axe-core
finds no serious or critical violation on the main pages; screenshots go to
docs/images/pages/ when SHOWLAB_UPDATE_DOCS_IMAGES=1 (tests/docs_images.py).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.docs_images import images_folder
from tests.server.live import LiveServer

pytestmark = [pytest.mark.browser, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]
AXE = Path(__file__).parent / "vendor" / "axe-core-4.14.1" / "axe.min.js"
SHOTS = images_folder("pages")  # docs/images/pages with SHOWLAB_UPDATE_DOCS_IMAGES=1
SLUG = "crossing_swap"
LAPTOP = {"width": 1280, "height": 860}
RUN_TIMEOUT_MS = 180_000


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> Iterator[tuple[LiveServer, dict[str, str]]]:
    """A started server with its first-start demo data; the logins it printed."""
    root = tmp_path_factory.mktemp("demo")
    server = LiveServer(root / "data", SHOWLAB_DEMO="1", SHOWLAB_WORKERS="1").start()
    try:
        logins = dict(re.findall(r"^\s+\w+\s+(\w+)\s+(\S+)$", server.output, re.MULTILINE))
        assert {"alice", "bob", "instructor"} <= set(logins), server.output
        yield server, logins
    finally:
        server.stop()


def log_in(page, server: LiveServer, username: str, password: str) -> None:  # noqa: ANN001
    page.goto(f"{server.url}/")
    page.wait_for_url("**/login")
    page.fill("#username", username)
    page.fill("#password", password)
    page.keyboard.press("Enter")  # the form submits from the keyboard
    page.wait_for_url("**/dashboard")


def no_serious_violations(page) -> None:  # noqa: ANN001
    """axe-core on the page (the viser client's own frame left out: not ours to fix)."""
    if not page.evaluate("typeof axe !== 'undefined'"):
        page.evaluate(AXE.read_text(encoding="utf-8") + ";0")  # through CDP: not under the CSP
    found = page.evaluate("""async () => {
        const r = await axe.run({ exclude: [["#playback"]] }, { resultTypes: ["violations"] });
        const bad = r.violations.filter(v => ["serious", "critical"].includes(v.impact));
        return bad.map(v => `${v.id}: ${v.help} (${v.nodes.map(n => n.target).join(", ")})`);
    }""")
    assert not found, f"{page.url}:\n" + "\n".join(found)


def shot(page, name: str) -> None:  # noqa: ANN001
    page.screenshot(path=str(SHOTS / f"{name}.png"), full_page=True)


def submit_and_watch(page, script: Path) -> str:  # noqa: ANN001
    """Upload ``script`` on the open assignment page; wait on the run page, with no reload,
    until the run is finished; return the run page's URL."""
    page.set_input_files("#script", str(script))
    page.click("button.primary")
    page.wait_for_url(re.compile(r".*/runs/\d+$"))
    page.evaluate("window.__notReloaded = true")
    page.wait_for_selector("#run-result[data-status='done']", timeout=RUN_TIMEOUT_MS)
    assert page.evaluate("window.__notReloaded === true"), "the run page reloaded"
    return page.url


def seek_field(page):  # noqa: ANN001
    field = page.frame_locator("#playback").locator(".mantine-NumberInput-input")
    field.wait_for(timeout=60_000)
    return field


def test_a_student_submits_watches_the_run_and_jumps_to_a_hotspot(demo, browser_page) -> None:
    server, logins = demo
    page = browser_page
    page.set_viewport_size(LAPTOP)
    page.goto(f"{server.url}/login")
    no_serious_violations(page)
    shot(page, "login")
    log_in(page, server, "alice", logins["alice"])
    no_serious_violations(page)
    page.click("text=Crossing swap")
    page.wait_for_url(re.compile(r".*/assignments/\d+$"))
    assignment_url = page.url
    page.wait_for_selector(".CodeMirror")  # the paste box became a Python editor
    no_serious_violations(page)
    shot(page, "assignment")

    run_url = submit_and_watch(page, ROOT / "assignments" / SLUG / "starter.py")
    assert "Submitted version 1" in page.inner_text("main")
    rows = page.locator("table.hotspots tbody tr")
    assert rows.count() > 0, "the starter of crossing_swap flies close pairs"
    seek_field(page)
    no_serious_violations(page)
    row = rows.nth(0)
    t_s = float(row.get_attribute("data-t"))
    row.click()
    field = seek_field(page)
    page.wait_for_function(
        f"() => Math.abs(parseFloat(document.getElementById('playback').contentDocument"
        f".querySelector('.mantine-NumberInput-input').value) - {t_s}) < 0.11", timeout=10_000)
    page.wait_for_timeout(800)  # paused there: the time stays
    assert abs(float(field.input_value()) - t_s) < 0.11
    assert "active" in row.get_attribute("class")
    shot(page, "run")

    page.goto(assignment_url)
    submit_and_watch(page, ROOT / "assignments" / SLUG / "solution.py")
    figures = page.inner_text(".figures")
    assert "pass" in figures
    page.goto(f"{server.url}/dashboard")
    shot(page, "dashboard")

    page.context.clear_cookies()
    log_in(page, server, "bob", logins["bob"])
    answer = page.goto(run_url)
    assert answer.status == 404
    assert "Page not found" in page.inner_text("main")
    no_serious_violations(page)
    refused = [m for m in page.console_messages if "Content Security Policy" in m]
    assert not refused, refused  # every script and style of the pages is allowed by their CSP


def test_the_accessibility_check_finds_what_it_looks_for(browser_page) -> None:
    """The axe check above can fail: an image without alt text and an unlabelled field."""
    page = browser_page
    page.set_content('<html lang="en"><head><title>t</title></head><body><main>'
                     '<img src="data:,"><input type="text"></main></body></html>')
    with pytest.raises(AssertionError, match="image-alt"):
        no_serious_violations(page)
