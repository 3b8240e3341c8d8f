"""The studio and the show builder in a real browser (Playwright driving Debian's Chromium,
flags as in tests/viewer) against the real server: a student makes a text formation and sees
it in 3D, sees the drones at fault of one that cannot keep its spacing, saves two formations,
builds a two-formation show, plans it and previews it. Screenshots go to docs/images/pages/ when
SHOWLAB_UPDATE_DOCS_IMAGES=1 (tests/docs_images.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.docs_images import images_folder
from tests.pages.test_browser import no_serious_violations
from tests.server.seed import PASSWORD
from tests.studio import files
from tests.viewer.browser_helpers import screenshot

pytestmark = [pytest.mark.browser, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]
SHOTS = images_folder("pages")  # docs/images/pages with SHOWLAB_UPDATE_DOCS_IMAGES=1
BACKGROUND = np.array([11, 16, 36])          # the 3D view's night sky (#0b1024)


@pytest.fixture
def page(browser_page, world):
    browser_page.set_viewport_size({"width": 1280, "height": 900})
    browser_page.goto(f"{world[0].url}/login")
    browser_page.fill("#username", "stu_b")
    browser_page.fill("#password", PASSWORD)
    browser_page.click("button[type=submit]")
    browser_page.wait_for_url("**/dashboard")
    return browser_page


def lit_pixels(page, selector: str) -> int:
    """Pixels of the element that are neither the night sky nor the ground grid's lines."""
    page.locator(selector).scroll_into_view_if_needed()
    box = page.locator(selector).bounding_box()
    img = screenshot(page)[int(box["y"]):int(box["y"] + box["height"]),
                           int(box["x"]):int(box["x"] + box["width"])]
    return int(np.count_nonzero(img.astype(int).max(axis=2) > 170))


def shoot(page, top: str, name: str) -> None:
    """A screenshot of the viewport scrolled so ``top`` is at its top."""
    page.evaluate("sel => document.querySelector(sel).scrollIntoView()", top)
    page.wait_for_timeout(300)
    page.screenshot(path=str(SHOTS / name))


def preview_shows(page, drones: int, faults: int = 0) -> None:
    canvas = "#scene canvas"
    page.wait_for_function(
        "([sel, n, f]) => { const c = document.querySelector(sel);"
        " return c && c.dataset.drones === String(n) && c.dataset.faults === String(f); }",
        arg=[canvas, drones, faults], timeout=30_000)
    page.wait_for_timeout(400)                       # a few frames drawn


def test_a_student_makes_formations_and_a_show(page, world) -> None:
    page.goto(f"{world[0].url}/studio")
    page.select_option("#kind", "text")
    page.fill("#text", "HI")
    page.fill("#drones", "60")
    page.check("input[name=coloring][value=gradient]")
    preview_shows(page, 60)
    assert "keeps 2 m" in page.inner_text("#preview-status")
    shoot(page, ".studio", "studio.png")
    assert lit_pixels(page, "#scene") > 200                      # the drones are drawn
    no_serious_violations(page)
    page.fill("#save-name", "HI")
    with page.expect_navigation(url="**/studio?saved=*"):  # this save's page, not the last's
        page.click("#save-button")
    assert page.locator("#my-formations input[value='HI']").count() == 1

    page.select_option("#kind", "ring")          # the page came back with its defaults
    page.fill("#drones", "60")
    page.fill("#size_m", "5")
    preview_shows(page, 60, faults=60)
    assert "closer than the minimum spacing" in page.inner_text("#problems")
    assert "60 drones too close" in page.inner_text("#preview-status")
    assert page.is_disabled("#save-button")
    shoot(page, ".studio", "studio-spacing.png")
    page.fill("#size_m", "")
    page.fill("#color", "#3fa9ff")
    preview_shows(page, 60)
    page.fill("#save-name", "ring")
    with page.expect_navigation(url="**/studio?saved=*"):  # this save's page, not the last's
        page.click("#save-button")

    page.fill("#drones", "0")
    page.wait_for_selector("#err-drones:not([hidden])")
    assert "greater than or equal to 1" in page.inner_text("#err-drones")

    page.select_option("#kind", "image")                 # a picture, in its own colours
    page.fill("#drones", "40")
    page.set_input_files("#file", files=[{"name": "logo.png", "mimeType": "image/png",
                                          "buffer": files.logo_png(96)}])
    page.wait_for_selector("#upload-status:has-text('PNG picture, 96 x 96 pixels')")
    preview_shows(page, 40)
    assert page.is_checked("input[name=coloring][value=source]")

    page.goto(f"{world[0].url}/shows/new")
    assert page.locator("li.step").count() == 2               # the two saved, oldest first
    page.fill("#show-name", "HI and a ring")
    first = page.locator("li.step").first
    first.locator("text=Add an LED keyframe").click()
    key = first.locator("tr.key")
    key.locator("[data-k=t_s]").fill("1")
    key.locator("[data-k=own]").uncheck()
    key.locator("[data-k=color]").fill("#ff2050")
    key.locator("[data-k=axis]").select_option("x")
    first.locator("text=Add an LED keyframe").focus()      # the east half blinks meanwhile
    page.keyboard.press("Enter")
    east = first.locator("tr.key").nth(1)
    east.locator("[data-k=t_s]").fill("1")
    east.locator("[data-k=effect]").select_option("blink")
    east.locator("[data-k=axis]").select_option("x")
    east.locator("[data-k=part]").fill("2")
    page.click("#plan-button")
    page.wait_for_selector("#plan-result:not([hidden])", timeout=180_000)
    assert "safe" in page.inner_text("#plan-status")
    preview_shows(page, 60)
    page.screenshot(path=str(SHOTS / "show-builder.png"), full_page=True)
    saved = page.evaluate("fetch(location.pathname.replace('/shows/', '/api/v1/shows/'))"
                          ".then(r => r.json())")
    assert saved["spec"]["steps"][0]["leds"] == [
        {"t_s": 1.0, "color": [255, 32, 80], "effect": "solid",
         "group": {"axis": "x", "parts": 2, "part": 0}},
        {"t_s": 1.0, "color": None, "effect": "blink",
         "group": {"axis": "x", "parts": 2, "part": 1}}]
    assert lit_pixels(page, "#scene") > 200
    assert page.locator("#downloads a").count() == 5
    no_serious_violations(page)
    page.screenshot(path=str(SHOTS / "show-builder.png"), full_page=True)
    page.goto(f"{world[0].url}/shows")
    assert "HI and a ring" in page.inner_text("main") and "done" in page.inner_text("main")
