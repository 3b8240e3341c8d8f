"""HubFeed: a live session's frame hub read as WatchedShow frame listeners."""

from __future__ import annotations

import threading
import time

import numpy as np

from server.sessions.frames import FrameHub
from server.watch.feed import HubFeed
from server.watch.show import WatchedShow


def _publish(hub: FrameHub, t_s: float, n: int = 3) -> None:
    pos = np.full((n, 3), t_s, np.float32)
    hub.publish(t_s, pos, np.zeros((n, 3), np.float32), np.full((n, 3), 7, np.uint8),
                np.ones(n, np.uint8))


def _wait(predicate, timeout_s: float = 5.0) -> None:
    end = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.01)


def test_listeners_get_the_hubs_frames_and_no_thread_runs_without_them():
    hub, got = FrameHub(), []
    feed = HubFeed(hub)
    _publish(hub, 0.0)
    assert not feed.reading  # nobody listens: the hub is not read
    feed.subscribe(got.append)
    _wait(lambda: len(got) == 1)  # the latest frame at once
    _publish(hub, 0.04)
    _wait(lambda: len(got) == 2)
    frame = got[-1]
    assert frame.t_s == 0.04 and frame.pos.shape == (3, 3) and frame.pos[0, 0] == np.float32(0.04)
    assert frame.led.dtype == np.uint8 and frame.state.tolist() == [1, 1, 1]
    feed.unsubscribe(got.append)
    _wait(lambda: not feed.reading)
    assert hub.subscribers == 0
    feed.subscribe(got.append)  # a second watcher later starts a reader again
    _publish(hub, 0.08)
    _wait(lambda: got[-1].t_s == 0.08)
    hub.close()
    _wait(lambda: not feed.reading)
    assert not [t for t in threading.enumerate() if t.name == "showlab-watch-feed"]


def test_a_watched_show_of_a_hub_subscribes_through_the_feed():
    hub, got = FrameHub(), []
    show = WatchedShow.of_hub("abc_1", hub, n_drones=3, owner_id=1)
    show.subscribe(got.append)
    _publish(hub, 1.0)
    _wait(lambda: got and got[-1].t_s == 1.0)
    show.unsubscribe(got.append)
    hub.close()
