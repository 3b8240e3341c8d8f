"""The server's limits on live sessions, per user and per server, each refusal naming the
limit, its value and its setting; the idle timeout ends a silent session."""

from __future__ import annotations

import sys
import time

import pytest

from client_api import SessionLimitError, Show, ShowTimeLimitError, TransportError
from tests.live.server import in_process_server

LIMITS = {"live_max_sessions_per_user": 1, "live_max_sessions": 2,
          "live_max_drones_per_user": 10, "live_max_drones": 12, "live_max_show_s": 60.0,
          "live_max_messages_per_s": 50.0, "live_idle_timeout_s": 30.0}
#: The idle timeout's test has a server of its own: a session's start (forking its worker
#: process) may take a good part of a second on a loaded machine, and the other tests here
#: hold a session open while they open the next.
IDLE_TIMEOUT_S = 1.0


@pytest.fixture(scope="module")
def tight(tmp_path_factory):
    with in_process_server(tmp_path_factory.mktemp("tight"), **LIMITS) as s:
        yield s


@pytest.fixture(scope="module")
def tokens(tight):
    return {name: tight.token(name)[0] for name in ("stu_a", "stu_a2", "stu_b")}


def fly(tight, tokens, who: str, **settings) -> Show:
    return Show.remote(tight.url, tokens[who], speed=0, **settings)


def test_sessions_per_user(tight, tokens):
    first = fly(tight, tokens, "stu_a", drones=1)
    try:
        with pytest.raises(SessionLimitError, match=r"you already have 1 live session\(s\), the "
                           r"limit per user is 1; end one first \(setting "
                           r"SHOWLAB_LIVE_MAX_SESSIONS_PER_USER\)"):
            fly(tight, tokens, "stu_a", drones=1)
    finally:
        first.finish()
    fly(tight, tokens, "stu_a", drones=1).finish()  # free again once the first has ended


def test_sessions_per_server(tight, tokens):
    a, b = fly(tight, tokens, "stu_a", drones=1), fly(tight, tokens, "stu_a2", drones=1)
    try:
        with pytest.raises(SessionLimitError, match="the server already runs 2 live sessions, "
                           "its limit is 2"):
            fly(tight, tokens, "stu_b", drones=1)
    finally:
        a.finish()
        b.finish()


def test_drones_per_user_and_per_server(tight, tokens):
    with pytest.raises(SessionLimitError, match="11 drones with the 0 in your live sessions "
                       "make more than the limit of 10 drones per user"):
        fly(tight, tokens, "stu_a", drones=11)
    a = fly(tight, tokens, "stu_a", drones=10)
    try:
        with pytest.raises(SessionLimitError, match=r"3 drones with the 10 in the server's live "
                           r"sessions make more than its limit of 12 drones.*"
                           "SHOWLAB_LIVE_MAX_DRONES"):
            fly(tight, tokens, "stu_b", drones=3)
    finally:
        a.finish()


def test_show_duration(tight, tokens):
    with pytest.raises(SessionLimitError, match="the show's time limit of 61 s is longer than "
                       "the server's limit of 60 s per live show"):
        fly(tight, tokens, "stu_a", drones=1, time_limit_s=61)
    with pytest.raises(SessionLimitError, match="time limit of 61 s"):
        Show.from_env({"SHOWLAB_SERVER": tight.url, "SHOWLAB_TOKEN": tokens["stu_a"],
                       "SHOWLAB_TIME_LIMIT": "61"})
    show = fly(tight, tokens, "stu_a", drones=1)  # none asked: the default, cut to the limit
    try:
        with pytest.raises(ShowTimeLimitError, match="time limit of 60 s"):
            show.sleep(61.0)
    finally:
        show.transport.close()


def test_message_rate(tight, tokens):
    show = fly(tight, tokens, "stu_a", drones=1, time_limit_s=30)
    d = show.connect(0)
    try:
        with pytest.raises(SessionLimitError, match="more than 50 messages per second over "
                           "your live sessions"):
            for _ in range(200):
                d.sense()  # each reading is one message (and no show time)
        time.sleep(0.2)  # the bucket refills: the session goes on
        d.takeoff(1.0)
    finally:
        show.finish()


def test_a_silent_script_is_ended_after_the_idle_timeout(tmp_path):
    with in_process_server(tmp_path, live_idle_timeout_s=IDLE_TIMEOUT_S) as silent:
        _ended_when_silent(silent)


def _ended_when_silent(tight) -> None:
    show = Show.remote(tight.url, tight.token("stu_b")[0], speed=0, drones=1, time_limit_s=30)
    time.sleep(IDLE_TIMEOUT_S + 0.6)
    with pytest.raises(TransportError, match=r"the script sent nothing for 1 s \(the server's "
                                             "idle timeout"):
        show.connect(0).takeoff(1.0)
    with tight.bearer("stu_b") as c:
        assert c.get(f"/sessions/{show.session.id}").json()["status"] == "idle"


def test_a_server_with_live_sessions_switches_threads_at_its_interval(tmp_path):
    from sqlalchemy.orm import sessionmaker

    from server.sessions.registry import SessionRegistry
    from tests.server.conftest import fast_settings

    before = sys.getswitchinterval()
    try:
        SessionRegistry(fast_settings(tmp_path, live_switch_interval_s=0.002), sessionmaker())
        assert sys.getswitchinterval() == pytest.approx(0.002)
    finally:
        sys.setswitchinterval(before)


def test_a_script_longer_than_the_submission_limit_is_refused(tight, tokens):
    from client_api.transports.remote import open_remote

    limit = 256 * 1024  # fast_settings keeps the default SHOWLAB_MAX_SCRIPT_BYTES
    with pytest.raises(SessionLimitError, match=f"the script has {limit + 1} bytes; a live "
                       f"session takes at most {limit}"):
        open_remote(tight.url, tokens["stu_a"], source="#" * (limit + 1))
