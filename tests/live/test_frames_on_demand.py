"""Frames cost nothing while nobody watches: a session's worker sends its recorded frames to
the server only while its hub has a subscription, yet the session's show time moves on, and a
watcher who comes mid-show sees the current state at once (the script idle between requests,
or its worker stepping a long request)."""

from __future__ import annotations

import signal

import numpy as np

from client_api import Show
from server.sessions.frames import FrameHub
from tests.live.test_lifecycle import _owner, flying_session, start_long_flight


def test_the_hub_says_when_its_first_watcher_comes_and_its_last_one_goes():
    said: list[bool] = []
    hub = FrameHub(on_watching=said.append)
    first, second = hub.subscribe(), hub.subscribe()
    assert said == [True] and hub.watching
    first.close()
    first.close()  # closing twice counts once
    assert said == [True]
    with second:
        pass
    assert said == [True, False] and not hub.watching
    with hub.subscribe():
        assert said == [True, False, True]
    assert said == [True, False, True, False]


def test_an_idle_script_s_session_sends_frames_only_to_a_watcher_and_at_once(server):
    token, _ = server.token("stu_a2")
    show = Show.remote(server.url, token, drones=3, speed=0)
    session = server.registry.find(show.session.id, _owner(server, "stu_a2"))
    d = show.connect(1)
    d.takeoff(2.0)
    assert session.time_s > 1.0      # the show time moves on unwatched...
    assert session.hub.latest is None  # ...and no frame came to the server
    with session.hub.subscribe() as frames:
        now = frames.get(timeout=30)  # the script is idle: the worker sends its latest frame
        assert now is not None and now.t_s == session.time_s
        assert now.pos[1, 2] > 1.5 and np.all(now.pos[[0, 2], 2] < 0.5)
        d.goto(2.0, 0.0, 2.0, speed=2.0)
        later = frames.get(timeout=30)
        assert later is not None and later.t_s > now.t_s
    seen = session.hub.latest.index
    d.land()
    assert session.time_s > later.t_s
    assert session.hub.latest.index == seen  # the watcher went: the frames stopped
    show.finish()


def test_a_watcher_who_comes_during_a_long_request_gets_frames_as_it_flies(server, tmp_path):
    proc = start_long_flight(server, tmp_path)  # one 40 s goto at show speed 1
    try:
        session = flying_session(server, "stu_a2")
        assert session.hub.latest is None
        with session.hub.subscribe() as frames:
            first = frames.get(timeout=5)
            second = frames.get(timeout=5)
        assert first is not None and second is not None
        assert 2.0 < first.t_s < second.t_s <= session.time_s
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
