"""The viewer in headless Chromium (SwiftShader WebGL): pixels, the static replay, cameras.

Marked ``browser`` (needs /usr/bin/chromium) and ``slow`` (several seconds each).
"""

from __future__ import annotations

import contextlib
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from planner.limits import ScoringParams
from planner.recording import DroneState, Recording
from server.viewer import cameras
from server.viewer.export import export_show
from server.viewer.playback import open_playback
from server.viewer.session import ViewerSession
from tests.docs_images import images_folder
from tests.viewer.browser_helpers import (
    SCENE_REGION,
    connected_client,
    green,
    hotspot_red,
    in_region,
    lit,
    near,
    pause,
    project,
    screenshot,
    wait_for,
    wait_until_still,
)
from tests.viewer.shows import COOL_PALETTE, ring_show

pytestmark = [pytest.mark.browser, pytest.mark.slow]

PARAMS = ScoringParams()


def open_in_browser(page, session: ViewerSession, query: str = ""):  # noqa: ANN001, ANN201
    page.goto(f"http://127.0.0.1:{session.server.get_port()}/{query}")
    return connected_client(session.server)


CAMERA_LOG = re.compile(r"initialCameraPosition=([-\d.]+),([-\d.]+),([-\d.]+)")


def logged_camera(page) -> np.ndarray | None:  # noqa: ANN001
    """The camera position the browser last logged (pages opened with ``?logCamera``)."""
    for text in reversed(page.console_messages):
        m = CAMERA_LOG.search(text)
        if m:
            return np.array([float(v) for v in m.groups()])
    return None


def wait_for_camera(page, position, what: str) -> None:  # noqa: ANN001
    wait_for(lambda: (c := logged_camera(page)) is not None
             and bool(np.allclose(c, position, atol=0.05)), page=page,
             what=f"the browser to report the {what} camera")


def picture_from(page, session: ViewerSession, pose: cameras.CameraPose,  # noqa: ANN001
                 what: str) -> np.ndarray:
    """A screenshot once the browser reports the camera at ``pose`` and has drawn a second
    more, the "software WebGL" notice (which would cover the picture) closed."""
    session.set_camera(pose)
    wait_for_camera(page, pose.position, what)
    pause(page, 1.0)
    close = page.locator(".mantine-Notification-closeButton")
    if close.count():
        close.first.click()
        pause(page, 0.5)
    return screenshot(page)


@contextlib.contextmanager
def _ring_seen_from_overhead(page, rec: Recording | None = None):  # noqa: ANN001
    """A ring show (default: 12 green drones) held at frame 0, in the browser, from the
    overhead preset.

    Yields the session and the drones' projected pixel positions (N, 2)."""
    rec = rec if rec is not None else ring_show(n=12, samples=60)
    session = open_playback(rec, PARAMS, port=0)
    try:
        session.seek(rec.t[0])  # hold frame 0 (a caller's seek keeps the browser from playing)
        client = open_in_browser(page, session, "?logCamera")
        wait_for(lambda: int(in_region(lit(screenshot(page))).sum()) > 100,
                 page=page, what="the show to be drawn")
        session.camera_preset("Overhead")
        overhead = cameras.overhead(session.scene.bounds).position
        wait_for_camera(page, overhead, "overhead")
        # the picture drawn from there, and the server told of it (the projection reads the
        # server's copy of the camera, which lags the browser's)
        wait_until_still(page, "the overhead picture to settle")
        wait_for(lambda: bool(np.allclose(client.camera.position, overhead, atol=0.05)),
                 page=page, what="the server to hear of the overhead camera")
        yield session, project(client.camera, rec.pos[0])
    finally:
        session.close()


def test_drone_colours_appear_where_the_drones_are(browser_page):
    with _ring_seen_from_overhead(browser_page) as (_, uv):
        x0, y0, x1, y1 = SCENE_REGION
        inside = (uv[:, 0] > x0 + 5) & (uv[:, 0] < x1 - 5) & (uv[:, 1] > y0 + 5) & \
                 (uv[:, 1] < y1 - 5)
        assert inside.sum() >= 6

        def all_drones_lit() -> bool:
            return bool(near(in_region(green(screenshot(browser_page))), uv[inside]).all())

        wait_for(all_drones_lit, what="every drone's LED colour where the drone is",
                 page=browser_page)
        pause(browser_page, 0.5)  # let the camera settle, then look at the whole picture
        img = screenshot(browser_page)
        lit = in_region(green(img))
        assert near(lit, uv[inside]).all()
        # ... and nowhere else: every lit pixel is within a drone's glow of some drone.
        ys, xs = np.nonzero(lit)
        dist = np.min(np.hypot(xs[:, None] - uv[None, :, 0], ys[:, None] - uv[None, :, 1]),
                      axis=1)
        assert lit.sum() > 12 * 20 and np.all(dist < 25)


def _ring_distances(img_mask: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Pixel distances from ``centre`` (u, v) of the pixels set in ``img_mask``."""
    ys, xs = np.nonzero(img_mask)
    return np.hypot(xs - centre[0], ys - centre[1])


def test_white_drones_read_as_lit_and_crashed_drones_carry_a_cross(browser_page):
    rec = ring_show(n=12, samples=60)
    rec.led[:] = 255  # the default formation colour
    crashed = [3, 8]
    rec.state[:, crashed] = DroneState.CRASHED
    rec.pos[:, crashed, 2] = 0.0
    with _ring_seen_from_overhead(browser_page, rec) as (_, uv):
        pause(browser_page, 0.5)
        img = in_region(screenshot(browser_page))  # the panel and notices blacked out
        white = img.min(axis=2) > 235
        r, g, b = (img[..., c].astype(int) for c in range(3))
        mark = (img.max(axis=2) >= 160) & (img.max(axis=2) <= 225) & (np.abs(r - g) < 20) & \
            (np.abs(b - g) < 25)
        lit_ids = [k for k in range(rec.n_drones) if k not in crashed]
        core_r = []
        for k in lit_ids:  # a white core at every lit drone ...
            d = _ring_distances(white, uv[k])
            assert (d < 4).sum() >= 4, f"lit drone {k} has no white core"
            core_r.append(np.percentile(d[d < 15], 90))
        core_px = float(np.median(core_r))
        for k in crashed:  # ... none at a crashed one, which has arms reaching past a core
            assert (_ring_distances(white, uv[k]) < 6).sum() == 0, f"crashed drone {k} is lit"
            d = _ring_distances(mark, uv[k])
            assert ((d > 1.5 * core_px) & (d < 5 * core_px)).sum() >= 6, \
                f"crashed drone {k} has no cross mark"


def _hotspot_pixels(page, near_miss_m: float | None, save_to: Path | None = None) -> int:  # noqa: ANN001
    rec = ring_show(n=36, samples=100, radius_m=12.0, near_miss_m=near_miss_m,
                    palette=COOL_PALETTE)
    session = open_playback(rec, PARAMS, port=0)
    try:
        session.seek(rec.t[50])
        open_in_browser(page, session, "?logCamera")
        wait_for(lambda: int(in_region(lit(screenshot(page))).sum()) > 300, page=page,
                 what="the show to be drawn")
        pos = rec.pos[50]
        if session.figures.hotspots:
            session.step_hotspot(1)  # jumps to the near miss and frames the pair
            assert session.source.clock.frame == 50
            wait_for_camera(page, cameras.frame_pair(pos[0], pos[1]).position, "hotspot")
        mid = (pos[0] + pos[1]) / 2
        wide = cameras.CameraPose(tuple(mid + [6.0, -20.0, 7.0]), tuple(mid))
        img = picture_from(page, session, wide, "wide")
        if save_to is not None:
            save_to.parent.mkdir(parents=True, exist_ok=True)
            Image.fromarray(img).save(save_to)
        return int(in_region(hotspot_red(img)).sum())
    finally:
        session.close()


def test_a_near_miss_shows_the_hotspot_colour_and_a_safe_show_does_not(browser_page, tmp_path):
    shot = images_folder() / "hotspot.png"  # the README's screenshot (tests/docs_images.py)
    red_near = _hotspot_pixels(browser_page, 0.6, shot)
    assert shot.stat().st_size > 10_000
    red_safe = _hotspot_pixels(browser_page, None)
    assert red_near > 40, f"only {red_near} hotspot-coloured pixels for a 0.6 m near miss"
    assert red_safe < 5, f"{red_safe} hotspot-coloured pixels in a safe show"


def _serve(page, folder: Path) -> list[str]:  # noqa: ANN001
    """Serve ``folder`` at http://showlab.test/ (a plain static server, no Python viewer behind
    it); returns the list the requested file names are appended to."""
    requested: list[str] = []

    def serve(route):  # noqa: ANN001
        rel = route.request.url.split("showlab.test/", 1)[1].split("?", 1)[0] or "index.html"
        path = folder / rel
        requested.append(path.name)
        route.fulfill(path=str(path)) if path.is_file() else route.fulfill(status=404)

    page.route("http://showlab.test/**", serve)
    return requested


def _drawn_and_playing(page) -> None:  # noqa: ANN001
    def drawn() -> np.ndarray | None:
        img = screenshot(page)
        return img if in_region(green(img)).sum() > 100 else None

    first = wait_for(drawn, page=page, what="the drones drawn from the exported scene")
    pause(page, 1.5)
    later = screenshot(page)
    moved = np.abs(first.astype(int) - later.astype(int)).sum(axis=2) > 60
    assert in_region(moved).sum() > 50, "the replay does not play"


def test_static_export_index_plays_from_disk_and_from_a_web_server(browser_page, tmp_path: Path):
    rec = ring_show(n=12, samples=125)  # 5 s
    out = tmp_path / "export"
    export_show(rec, out, fps=10.0, params=PARAMS)
    browser_page.goto((out / "index.html").as_uri())  # opened from disk
    _drawn_and_playing(browser_page)
    _serve(browser_page, out)
    browser_page.goto("http://showlab.test/")
    _drawn_and_playing(browser_page)


def test_a_large_exports_index_plays_when_served_and_says_how_from_disk(browser_page,
                                                                        tmp_path: Path):
    rec = ring_show(n=12, samples=125)
    out = tmp_path / "export"
    export_show(rec, out, fps=10.0, params=PARAMS, embed=False)
    browser_page.goto((out / "index.html").as_uri())
    text = browser_page.locator("body").inner_text()
    assert "python3 -m http.server --directory" in text and "http://localhost:8000/" in text
    requested = _serve(browser_page, out)
    browser_page.goto("http://showlab.test/")
    wait_for(lambda: "show.viser" in requested, what="the player to fetch show.viser",
             page=browser_page)
    _drawn_and_playing(browser_page)


def test_camera_presets_move_the_camera(browser_page):
    rec = ring_show(n=12, samples=60)
    session = open_playback(rec, PARAMS, port=0)
    try:
        open_in_browser(browser_page, session, "?logCamera")
        bounds = session.scene.bounds
        for name, pose in (("Overhead", cameras.overhead(bounds)),
                           ("Audience", cameras.audience(bounds))):
            browser_page.get_by_role("button", name=name, exact=True).click()
            wait_for_camera(browser_page, pose.position, name)
        browser_page.get_by_role("button", name="Orbit", exact=True).click()
        radius = np.linalg.norm(np.subtract(cameras.orbit(bounds, 0.0).position, bounds.centre))
        seen = []
        for _ in range(2):
            pause(browser_page, 1.0)
            c = wait_for(lambda: logged_camera(browser_page), what="an orbit camera report",
                         page=browser_page)
            assert np.linalg.norm(c - bounds.centre) == pytest.approx(radius, rel=0.01)
            seen.append(c)
        assert np.linalg.norm(seen[0] - seen[1]) > 0.5, "the orbit camera does not move"
    finally:
        session.close()


def test_clicking_a_drone_opens_it_in_the_inspector(browser_page):
    with _ring_seen_from_overhead(browser_page) as (session, uv):
        k = int(np.argmin(uv[:, 0]))  # the leftmost drone, well clear of the panel
        browser_page.mouse.click(float(uv[k, 0]), float(uv[k, 1]))
        wait_for(lambda: session.selected == k, page=browser_page,
                 what=f"drone {k} to be picked")
        browser_page.get_by_text(f"drone {k} —", exact=False).first.wait_for(timeout=10_000)
