"""A live show watched in headless Chromium through the course server: a real Engine flies
in a thread, registered in the app's registry; the browser opens a watch link (one port, the
course server's), sees the drones while they fly, and the same page plays the show back after
its end. Marked ``browser`` and ``slow``."""

from __future__ import annotations

import re
import threading
from pathlib import Path

import httpx
import pytest

from client_api.show import Show
from planner.report import build_report
from server.watch.show import WatchedShow
from tests.viewer.browser_helpers import green, in_region, screenshot, wait_for

pytestmark = [pytest.mark.browser, pytest.mark.slow]

N_DRONES = 9
#: Longest hover, show seconds (the show runs at wall-clock speed): the drones land once the
#: test has seen them fly, or after this.
MAX_HOVER_S = 60.0


def fly(show: Show, go: threading.Event, seen: threading.Event, done: list) -> None:
    """The student's script: light up, wait for the watcher, take off, hover until seen,
    land."""
    drones = [show.connect(i) for i in range(show.n_drones)]
    for d in drones:
        d.set_led(0, 255, 0)
    go.wait(60.0)
    with show.parallel():
        for d in drones:
            d.takeoff(4.0)
    hovered = 0.0
    while not seen.is_set() and hovered < MAX_HOVER_S:
        show.sleep(0.5)
        hovered += 0.5
    with show.parallel():
        for d in drones:
            d.land()
    done.append(show.finish())


def panel_text(page) -> str:  # noqa: ANN001
    return page.inner_text("body")


def test_a_live_show_is_watched_through_the_course_server_then_played_back(
        browser_page, course, tmp_path: Path):
    page = browser_page
    show = Show.local(n_drones=N_DRONES, seed=1, fidelity="kinematic", realtime_factor=1.0)
    engine = show.transport.engine
    host = course.registry.register(WatchedShow.of_engine(
        "flight", engine, owner_id=course.user_ids["owner"], course_ids={course.course_id}))
    link = httpx.post(f"{course.url}/api/v1/sessions/flight/watch-links",
                      headers=course.bearer("owner")).json()["url"]
    go, seen, done = threading.Event(), threading.Event(), []
    pilot = threading.Thread(target=fly, args=(show, go, seen, done), name="test-pilot",
                             daemon=True)
    pilot.start()
    try:
        page.goto(link)
        assert page.url == f"{course.url}/sessions/flight/view" or \
            page.url.startswith(f"{course.url}/sessions/flight/view?")
        wait_for(lambda: host.view is not None and len(host.view.server.get_clients()) == 1,
                 page=page, what="the browser to connect through the proxy")
        go.set()
        wait_for(lambda: "(live)" in panel_text(page), page=page, what="the live panel")

        def lit_drones() -> bool:
            return int(in_region(green(screenshot(page))).sum()) > N_DRONES * 20

        flying = f"{N_DRONES} ({N_DRONES} in the air"
        wait_for(lambda: flying in panel_text(page) and lit_drones(), page=page,
                 timeout_s=60.0, what="the flying drones in the picture")
        page.screenshot(path=str(tmp_path / "live.png"))
        assert "(live)" in panel_text(page) and not done  # seen while it flew
        seen.set()
        pilot.join(60.0)
        assert done, "the show did not finish"
        recording = done[0]
        host.end(recording, build_report(recording))
        end = f"of {recording.t[-1]:.2f} s"
        wait_for(lambda: end in panel_text(page), page=page, what="the playback panel")
        assert re.search(r"longest flight:\s*\d", panel_text(page))  # the report's figures
        assert lit_drones()
        page.screenshot(path=str(tmp_path / "playback.png"))
    finally:
        go.set()
        seen.set()
        pilot.join(60.0)
