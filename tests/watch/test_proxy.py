"""The proxy: the viser client page and what is beneath it, and the WebSocket, through the
course server's one port to the show's loopback viser server; clean closes both ways; many
watchers, one frame copy."""

from __future__ import annotations

import contextlib
import socket
import threading

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from server.watch.registry import WatchRegistry
from tests.viewer.browser_helpers import wait_for
from tests.watch.course import course_server
from tests.watch.feeds import FrameFeed
from tests.watch.wire import SUBPROTOCOL, decode, message_types, watcher


def view_url(course, session: str = "s1") -> str:  # noqa: ANN001
    return f"{course.ws_url}/sessions/{session}/view"


def test_the_page_is_the_viser_client_served_through_the_course_server(course, live):
    with course.client("owner") as c:
        page = c.get("/sessions/s1/view", headers={"accept-encoding": "gzip"})
        assert page.status_code == 200, page.text
        assert page.headers["content-type"].startswith("text/html")
        assert page.headers["content-encoding"] == "gzip"  # passed on as viser sent it
        assert "Viser" in page.text
        assert c.get("/sessions/s1/view/index.html").text == page.text
        assert c.get("/sessions/s1/view/no-such-file.js").status_code == 404
    assert live.view is not None  # the page started the view for the watcher to come


def test_a_websocket_through_the_proxy_receives_the_viewers_messages(course, live, feed):
    live.idle_stop_s = 60.0  # keep the view after the watcher leaves, to see viser let go too
    with watcher(view_url(course), course.cookie("owner")) as ws:
        wait_for(lambda: live.view is not None and len(live.view.server.get_clients()) == 1,
                 what="viser to count the proxied watcher")
        assert live.watchers == 1
        types = set()
        while "GuiMarkdownMessage" not in types:  # the panel's figures, among the scene
            types.update(message_types(ws.recv(timeout=10.0)))
        assert {"PointCloudMessage", "GuiFolderMessage"} <= types
        feed.push(1.0, z_m=7.5)  # the frame reaches the watcher: the drones' points move
        core = live.view.session.scene.core.name
        wait_for(lambda: any(m["type"] == "SceneNodeUpdateMessage" and m["name"] == core
                             and "points" in m["updates"]
                             for m in decode(ws.recv(timeout=10.0))["messages"]),
                 what="the pushed frame's positions through the proxy")
    wait_for(lambda: live.watchers == 0, what="the proxy to let the watcher go")
    # The browser's close reached viser: the proxy closed its side too.
    wait_for(lambda: not live.view.server.get_clients(), what="viser to drop the client")


def test_unregistering_the_show_closes_its_watchers(course, live):
    with watcher(view_url(course), course.cookie("owner")) as ws:
        ws.recv(timeout=10.0)
        course.registry.unregister("s1")
        with pytest.raises(ConnectionClosed):
            while True:
                ws.recv(timeout=10.0)
    with course.client("owner") as c:
        assert c.get("/sessions/s1/view").status_code == 404


def test_five_watchers_share_one_frame_copy(course, live, feed):
    with contextlib.ExitStack() as stack:
        opened = [stack.enter_context(watcher(view_url(course), course.cookie(name)))
                  for name in ("owner", "ta", "instructor", "admin", "owner")]
        wait_for(lambda: live.view is not None and len(live.view.server.get_clients()) == 5,
                 what="five viser clients")
        assert live.watchers == 5 and len(feed.listeners) == 1
        feed.push(2.0)
        for ws in opened:
            assert decode(ws.recv(timeout=10.0))["messages"]
    wait_for(lambda: live.watchers == 0, what="every watcher to go")


def test_an_unreachable_viewer_closes_the_browser_socket_with_1011(course, live, monkeypatch):
    monkeypatch.setattr(live, "attach", lambda: _closed_port())
    with connect(view_url(course), subprotocols=[SUBPROTOCOL],
                 additional_headers=course.cookie("owner")) as ws:
        assert ws.subprotocol == SUBPROTOCOL  # accepted, so the close can say why
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv(timeout=10.0)
    assert closed.value.rcvd is not None and closed.value.rcvd.code == 1011
    assert "not available" in closed.value.rcvd.reason


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # nothing listens there once closed


def test_http_clients_follow_the_page_the_same_way(course, live):
    with httpx.Client(base_url=course.url, headers=course.bearer("owner")) as c:
        assert c.get("/sessions/s1/view").status_code == 200


def test_the_servers_shutdown_stops_every_view(tmp_path):
    registry = WatchRegistry()
    with course_server(tmp_path / "data", registry) as course:
        host = registry.register(FrameFeed(2).show("s9", course.user_ids["owner"], None))
        host.attach()
        assert host.view is not None
    assert registry.ids() == [] and host.view is None
    assert not [t for t in threading.enumerate() if t.name == "showlab-viewer"]
