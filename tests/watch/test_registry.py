"""The registry and its hosts: nothing runs before a watcher, one view for all watchers,
stopped when they are gone or the show is unregistered (no thread, no port left), playback
after the end. The engine's frame listeners can be removed."""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Iterator

import pytest

from client_api.show import Show
from server.viewer.sources import LiveSource, RecordingSource
from server.watch.host import LiveHost, ShowClosed
from server.watch.registry import WatchRegistry
from server.watch.show import WatchedShow
from tests.viewer.browser_helpers import wait_for
from tests.viewer.shows import ring_show
from tests.watch.feeds import FrameFeed


def threads() -> set[threading.Thread]:
    return set(threading.enumerate())


def no_thread_left(before: set[threading.Thread]) -> bool:
    return not (threads() - before)


def port_free(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


@contextlib.contextmanager
def hosted(n_drones: int, **registry_args: float
           ) -> Iterator[tuple[FrameFeed, WatchRegistry, LiveHost]]:
    """A feed of ``n_drones``, a registry, and the feed's show ``s1`` registered there;
    the registry is closed on exit."""
    feed = FrameFeed(n_drones)
    registry = WatchRegistry(**registry_args)
    try:
        yield feed, registry, registry.register(feed.show())
    finally:
        registry.close()


def test_a_registered_show_costs_nothing_until_someone_watches():
    before = threads()
    with hosted(4) as (feed, _, host):
        feed.push(0.0)
        assert host.view is None and feed.listeners == [] and no_thread_left(before)


def test_watchers_share_one_view_that_stops_after_the_last_leaves():
    before = threads()
    with hosted(4, idle_stop_s=0.2) as (feed, _, host):
        port = host.attach()
        assert host.attach() == port and host.watchers == 2
        assert len(feed.listeners) == 1  # one copy per frame, whoever watches
        assert not port_free(port) and host.view is not None
        feed.push(0.5)
        assert host.view.session.source.current(0.0).t_s == 0.5
        host.detach()
        assert host.view is not None  # one watcher left
        host.detach()
        wait_for(lambda: host.view is None, timeout_s=10.0, what="the idle view to stop")
        assert feed.listeners == []
        wait_for(lambda: no_thread_left(before) and port_free(port), timeout_s=10.0,
                 what="the view's threads and port to go")


def test_the_view_takes_at_most_update_hz_frames_per_wall_second():
    with hosted(2, update_hz=4.0) as (feed, _, host):
        host.attach()
        source = host.view.session.source
        feed.push(0.1)
        feed.push(0.2)  # a fast simulation's next frame, within the same quarter second
        assert source.current(0.0).t_s == 0.1
        time.sleep(0.3)
        feed.push(0.3)
        assert source.current(0.0).t_s == 0.3


def test_a_view_failing_on_a_frame_does_not_stop_the_show(caplog):
    with hosted(2) as (feed, _, host):
        host.attach()
        bad_frame = FrameFeed(3).push(0.1)  # a frame of three drones for a view of two
        for listener in feed.listeners:
            listener(bad_frame)  # must not raise into the simulation
        assert "failed on a frame" in caplog.text


def test_a_watcher_returning_within_the_idle_time_keeps_the_view():
    with hosted(2, idle_stop_s=5.0) as (_, _, host):
        port = host.attach()
        host.detach()
        view = host.view
        assert host.attach() == port and host.view is view


def test_unregister_stops_a_watched_view_and_leaves_no_thread():
    before = threads()
    with hosted(3, idle_stop_s=0.1) as (feed, registry, host):
        port = host.attach()
        host.attach()
        host.detach()
        registry.unregister("s1")
        assert registry.get("s1") is None and feed.listeners == []
        with pytest.raises(ShowClosed):
            host.attach()
    wait_for(lambda: no_thread_left(before) and port_free(port), timeout_s=10.0,
             what="every thread and the port to go")


def test_the_end_switches_the_view_to_playback_and_late_watchers_get_it():
    feed = FrameFeed(12)
    registry = WatchRegistry()
    watched = registry.register(feed.show("live"))
    late = registry.register(FrameFeed(12).show("late"))
    recording = ring_show(n=12, samples=30)
    try:
        watched.attach()
        assert isinstance(watched.view.session.source, LiveSource)
        watched.end(recording)
        assert isinstance(watched.view.session.source, RecordingSource)
        assert feed.listeners == []  # the ended show sends no more frames
        late.end(recording)
        late.attach()
        source = late.view.session.source
        assert isinstance(source, RecordingSource) and source.recording is recording
    finally:
        registry.close()


def test_ids_are_unique_and_fit_in_an_address():
    registry = WatchRegistry()
    feed = FrameFeed(1)
    registry.register(feed.show("a-1_B"))
    with pytest.raises(ValueError, match="registered already"):
        registry.register(feed.show("a-1_B"))
    with pytest.raises(ValueError, match="letters, digits"):
        feed.show("../x")
    registry.close()


def test_an_engine_frame_listener_can_be_removed_by_the_same_bound_method():
    show = Show.local(n_drones=2, seed=1, fidelity="kinematic")
    engine = show.transport.engine
    watched = WatchedShow.of_engine("e", engine, owner_id=1)
    seen: list[float] = []

    class Viewer:
        def on_frame(self, frame) -> None:  # noqa: ANN001
            seen.append(frame.t_s)

    viewer = Viewer()
    watched.subscribe(viewer.on_frame)
    engine.advance(0.2)
    count = len(seen)
    assert count > 0
    watched.unsubscribe(viewer.on_frame)  # a new bound-method object, equal to the first
    engine.advance(0.2)
    assert len(seen) == count and watched.geofence == engine.config.geofence


def test_the_watch_view_draws_the_shows_obstacles():
    from planner.obstacles import Cylinder

    tower = Cylinder(name="tower", centre_m=(20.0, 0.0), radius_m=1.0, height_m=8.0)
    show = Show.local(n_drones=2, seed=1, fidelity="kinematic", obstacles=[tower])
    watched = WatchedShow.of_engine("o", show.transport.engine, owner_id=1)
    assert watched.obstacles == (tower,)
    registry = WatchRegistry()
    try:
        host = registry.register(watched)
        host.attach()
        assert [n.name for n in host.view.session.scene.obstacles.nodes] == ["/obstacles/0"]
        host.detach()
    finally:
        registry.close()
