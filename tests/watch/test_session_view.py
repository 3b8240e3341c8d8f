"""A real live session watched in headless Chromium: a script flies over the course server's
WebSocket (``Show.remote``: its simulator in the session's worker process), the owner makes a
watch link, the browser opens ``/sessions/{id}/view`` through the course server and sees the
drones while they fly; when the script ends, the kept show plays back in the same window.
Marked ``browser`` and ``slow``."""

from __future__ import annotations

import threading
from pathlib import Path

import httpx
import pytest

from client_api.show import Show
from tests.viewer.browser_helpers import green, in_region, screenshot, wait_for
from tests.watch.test_browser import N_DRONES, fly, panel_text

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def test_a_live_session_is_watched_while_it_flies_then_played_back(browser_page, course,
                                                                    tmp_path: Path):
    page, owner = browser_page, course.bearer("owner")
    show = Show.remote(course.url, course.tokens["owner"], drones=N_DRONES, seed=1,
                       fidelity="kinematic", speed=1.0, keep=True)
    live = httpx.get(f"{course.url}/api/v1/sessions", headers=owner).json()["items"]
    session_id = live[0]["id"]
    made = httpx.post(f"{course.url}/api/v1/sessions/{session_id}/watch-links", headers=owner)
    assert made.status_code == 201, made.text
    go, seen, done = threading.Event(), threading.Event(), []
    pilot = threading.Thread(target=fly, args=(show, go, seen, done), name="test-pilot",
                             daemon=True)
    pilot.start()
    try:
        page.goto(made.json()["url"])
        host = course.registry.get(session_id)
        wait_for(lambda: host.view is not None and len(host.view.server.get_clients()) == 1,
                 page=page, what="the browser to connect through the proxy")
        go.set()

        def lit_drones() -> bool:
            return int(in_region(green(screenshot(page))).sum()) > N_DRONES * 20

        flying = f"{N_DRONES} ({N_DRONES} in the air"
        wait_for(lambda: flying in panel_text(page) and lit_drones(), page=page,
                 timeout_s=60.0, what="the session's flying drones in the picture")
        page.screenshot(path=str(tmp_path / "session-live.png"))
        assert "(live)" in panel_text(page) and not done
        seen.set()
        pilot.join(60.0)
        assert done, "the script did not finish"  # (its recording stays on the server)
        wait_for(lambda: "(live)" not in panel_text(page) and " of " in panel_text(page),
                 page=page, timeout_s=60.0, what="the kept show's playback")
        page.screenshot(path=str(tmp_path / "session-playback.png"))
    finally:
        go.set()
        seen.set()
        pilot.join(60.0)
