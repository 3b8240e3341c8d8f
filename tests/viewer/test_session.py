"""The viewer session without a browser: what it pushes to viser for a given playback state."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np
import pytest

from planner.limits import ScoringParams
from planner.recording import DroneState, Recording
from planner.report import build_report
from server.viewer import cameras
from server.viewer.cameras import ShowBounds
from server.viewer.figures import ShowFigures, figures_from_report, score
from server.viewer.live import LIVE_MIN_HALF_M, LiveView
from server.viewer.playback import open_playback
from server.viewer.scene_state import (
    CRASHED_RGB,
    CROSS_SEGMENTS,
    SEVERITY_RGB,
    SKY_RGB,
    Severity,
)
from server.viewer.session import ViewerSession
from tests.viewer.browser_helpers import wait_for
from tests.viewer.shows import ring_show
from tests.viewer.viser_client import connected_to

PARAMS = ScoringParams()


@contextlib.contextmanager
def playing(rec: Recording, figures: ShowFigures | None = None) -> Iterator[ViewerSession]:
    """A playback session of ``rec`` on a free port, closed on exit."""
    session = open_playback(rec, PARAMS, figures, port=0)
    try:
        yield session
    finally:
        session.close()


@pytest.fixture
def near_miss() -> Iterator[ViewerSession]:
    rec = ring_show(n=10, samples=100, near_miss_m=0.6)
    session = open_playback(rec, PARAMS, port=0)  # paused at t = 0: no browser connects
    yield session
    session.close()


def test_figures_come_from_the_report():
    rec = ring_show(n=10, samples=100, near_miss_m=0.6)
    figs = score(rec, PARAMS)
    report = build_report(rec, PARAMS)
    assert [h.pair for h in figs.hotspots] == [h.pair for h in report.hotspots]
    assert figs.hotspots[0].distance_m == pytest.approx(0.6, abs=0.01)
    assert figs.max_p_coll == report.max_p_coll and figs.makespan_m == report.makespan_m
    assert figs.candidate_pairs.tolist() == [[0, 1]]


def test_next_hotspot_follows_the_reports_order_not_time():
    rec = ring_show(n=10, samples=100, near_miss_m=0.6)
    report = build_report(rec, PARAMS)
    h = report.hotspots[0]
    later_pass = h.model_copy(update={"pair": (4, 5), "t_s": 0.4, "distance_m": 1.85})
    worst = h.model_copy(update={"t_s": 3.2})
    ranked = report.model_copy(update={"hotspots": [worst, later_pass], "hotspots_total": 2})
    figs = figures_from_report(rec, ranked, PARAMS)
    assert [x.pair for x in figs.hotspots] == [(0, 1), (4, 5)]  # as the report ranks them
    with playing(rec, figs) as session:
        visited = []
        for _ in range(3):
            session.step_hotspot(1)
            visited.append((session.source.clock.t_s, session.selected))
        assert visited[0][0] == pytest.approx(rec.t[80]) and visited[0][1] == 0  # worst first
        assert visited[1][0] == pytest.approx(0.4) and visited[1][1] == 4
        assert visited[2] == visited[0]  # and round again


def test_hotspot_line_appears_only_near_the_closest_approach(near_miss: ViewerSession):
    rec = near_miss.source.recording
    near_miss.seek(rec.t[50])
    near_miss.render_now()
    node = near_miss.scene.proximity
    assert node.visible and node.points.shape == (1, 2, 3)
    assert (node.colors[0] == SEVERITY_RGB[Severity.DANGER]).all()
    np.testing.assert_allclose(node.points[0], rec.pos[50][[0, 1]], atol=1e-5)
    near_miss.seek(rec.t[0])
    near_miss.render_now()
    assert not node.visible


def test_next_hotspot_jumps_there_pauses_and_labels_it(near_miss: ViewerSession):
    near_miss.seek(0.0)
    near_miss.step_hotspot(1)
    h = near_miss.figures.hotspots[0]
    assert near_miss.source.clock.t_s == pytest.approx(h.t_s)
    assert not near_miss.source.clock.playing
    assert near_miss.scene.hotspot_label.visible
    assert "drones 0 and 1" in near_miss.scene.hotspot_label.text
    assert near_miss.selected == 0


def test_positions_are_sent_as_float32_in_one_node(near_miss: ViewerSession):
    near_miss.seek(1.0)
    near_miss.render_now()
    core = near_miss.scene.core
    assert core.points.dtype == np.float32 and core.points.shape == (10, 3)
    assert core.precision == "float32"
    k = near_miss.source.clock.frame
    np.testing.assert_array_equal(core.points, near_miss.source.recording.pos[k])


def test_drone_inspector_shows_state_speed_led_and_link(near_miss: ViewerSession):
    near_miss.select_drone(3)
    near_miss.render_now()
    text = near_miss.panel.drone_text.content
    for part in ("drone 3", "flying", "position", "m/s", "LED (0, 255, 0)", "sent 13",
                 "latency_mean_s 0.025"):
        assert part in text
    with pytest.raises(ValueError, match="drones 0 to 9"):
        near_miss.select_drone(10)


def test_playback_waits_at_the_start_until_the_first_client_connects():
    rec = ring_show(n=4, samples=100)  # 4 s
    with playing(rec) as session:
        time.sleep(0.5)  # the update loop runs; nobody looks
        clock = session.source.clock
        assert not clock.playing and clock.t_s == rec.t[0]
        assert "Play" == session.panel.play.label
        with connected_to(session.server):
            wait_for(lambda: clock.playing and clock.t_s > rec.t[0], what="the clock to run")
            with connected_to(session.server):  # a second client changes nothing
                pass
        session.toggle_play()
        assert not clock.playing


def test_a_caller_that_drives_the_clock_keeps_it_when_a_client_connects():
    rec = ring_show(n=4, samples=100)
    with playing(rec) as session:
        session.seek(rec.t[40])
        with connected_to(session.server):
            time.sleep(0.3)
        assert not session.source.clock.playing and session.source.clock.frame == 40


def test_a_live_run_waits_for_the_first_client_and_plays_back_from_where_it_was_watched():
    rec = ring_show(n=3, samples=40)
    live = LiveView(3, port=0)
    try:
        assert not live.wait_for_client(timeout_s=0.3)
        with connected_to(live.server):
            assert live.wait_for_client(timeout_s=5.0)
            live.on_frame(SimpleNamespace(t_s=rec.t[0], pos=rec.pos[0], led=rec.led[0],
                                          state=rec.state[0]))
            live.switch_to_playback(rec, build_report(rec, PARAMS))
            live.session.render_now()
            clock = live.session.source.clock
            assert not clock.playing and clock.frame == rec.n_samples - 1  # watched: the end
    finally:
        live.close()


def test_the_default_camera_frames_the_show_and_follows_a_live_show_as_it_spreads():
    rec = ring_show(n=8, samples=40)
    with playing(rec) as session:
        pose = cameras.show_view(session.scene.bounds)
        assert tuple(session.server.initial_camera.position) == pytest.approx(pose.position)
    live = LiveView(8, port=0)
    try:
        seen = []
        for scale in (0.25, 1.0):  # the drones spread out from the middle
            live.on_frame(SimpleNamespace(t_s=scale, pos=rec.pos[0] * scale, led=rec.led[0],
                                          state=rec.state[0]))
            live.session.render_now()
            seen.append(np.array(live.server.initial_camera.position))
        everywhere = np.concatenate([rec.pos[0] * 0.25, rec.pos[0]])  # all it has seen
        want = cameras.show_view(ShowBounds.of(everywhere, LIVE_MIN_HALF_M)).position
        np.testing.assert_allclose(seen[1], want, atol=1e-6)
        assert np.linalg.norm(seen[1] - rec.pos[0].mean(axis=0)) > \
            np.linalg.norm(seen[0] - rec.pos[0].mean(axis=0) * 0.25)  # it backed off
        live.session.camera_preset("Free")  # the user's own camera is left alone
        live.on_frame(SimpleNamespace(t_s=2.0, pos=rec.pos[0] * 3.0, led=rec.led[0],
                                      state=rec.state[0]))
        live.session.render_now()
        np.testing.assert_allclose(live.server.initial_camera.position, seen[1])
    finally:
        live.close()


def test_live_view_shows_frames_then_plays_back_the_recording():
    rec = ring_show(n=6, samples=40, near_miss_m=0.25)
    live = LiveView(6, port=0)
    try:
        for k in (0, 20):
            live.on_frame(SimpleNamespace(t_s=rec.t[k], pos=rec.pos[k], led=rec.led[k],
                                          state=rec.state[k]))
        live.session.render_now()
        np.testing.assert_array_equal(live.session.scene.core.points, rec.pos[20])
        node = live.session.scene.proximity
        assert node.visible and (node.colors[0] == SEVERITY_RGB[Severity.COLLISION]).all()
        assert "(live)" in live.session.panel.figures.content
        live.switch_to_playback(rec, build_report(rec, PARAMS))
        live.session.render_now()
        assert not live.session.panel.time.disabled
        # Nobody watched it live: the playback waits at the start for the first browser.
        np.testing.assert_array_equal(live.session.scene.core.points, rec.pos[0])
        assert not live.session.source.clock.playing
        assert "max P_coll:** 1" in live.session.panel.figures.content
    finally:
        live.close()


def test_a_crashed_drone_has_a_cross_and_no_glow_and_a_white_drone_glows():
    rec = ring_show(n=4, samples=20)
    rec.led[:] = 255  # the default formation colour
    rec.state[10:, 2] = DroneState.CRASHED
    rec.pos[10:, 2, 2] = 0.0
    with playing(rec) as session:
        session.seek(rec.t[15])
        session.render_now()
        scene = session.scene
        assert scene.core.colors[2].tolist() == CRASHED_RGB.tolist()
        assert scene.core.colors[1].tolist() == [255, 255, 255]
        for halo in scene.halos:  # the lit drones glow, the crashed one does not
            assert halo.colors[2].tolist() == SKY_RGB.tolist()
            assert np.all(halo.colors[[0, 1, 3]] > SKY_RGB + 20)
        marks = scene.crash_marks
        assert marks.visible and marks.points.shape == (CROSS_SEGMENTS, 2, 3)
        np.testing.assert_allclose(marks.points.mean(axis=(0, 1))[:2], rec.pos[15, 2, :2],
                                   atol=1e-5)
        assert "1 crashed" in session.panel.figures.content
        session.seek(rec.t[5])  # before the crash: no cross
        session.render_now()
        assert not marks.visible


def test_plot_marks_the_current_time_with_a_vertical_line(near_miss: ViewerSession):
    rec = near_miss.source.recording
    near_miss.seek(rec.t[30])
    near_miss.render_now()
    x, sep, d_safe, warning, now = near_miss.panel.plot.data
    at = np.flatnonzero(~np.isnan(now))  # the marker: two samples at the current time
    assert at.size == 2 and (x[at] == rec.t[30]).all() and np.isnan(sep[at]).all()
    assert now[at[0]] == 0.0 and now[at[1]] > PARAMS.warning_distance_m
    assert np.all(np.diff(x) >= 0)
    assert np.nanmin(sep) == pytest.approx(0.6, abs=0.05)  # the dip survives downsampling
    assert (d_safe == PARAMS.d_safe_m).all() and (warning == PARAMS.warning_distance_m).all()


def test_downsampling_keeps_each_blocks_minimum():
    from server.viewer.panel import downsample_min

    t = np.arange(1000.0)
    y = np.ones(1000)
    y[537] = 0.1
    ts, ys = downsample_min(t, y, 100)
    assert ts.size == 100 and ys.min() == 0.1
