"""The remote transport's WebSocket: messages move in the script's own thread, and the
server's pings are answered while the script is away from the connection.

A small ``websockets`` server in a background thread stands in for the course server: it
answers the OpenSession with a one-drone show, then every request with a Reply at show time
1 s, and (when asked) pings the client on a short interval with a short timeout.
"""

from __future__ import annotations

import asyncio
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from websockets.asyncio.server import serve

from client_api.protocol import OpenSession, Reply, SessionInfo, ShowInfo
from client_api.transports import websocket as websocket_module
from client_api.transports.remote import RemoteTransport

OPENED = Reply(time_s=0.0, show=ShowInfo(n_drones=1, home_positions_m=[(0.0, 0.0, 0.0)]),
               session=SessionInfo(id="s1", speed=0.0, keep=False)).model_dump_json()
ANSWER = Reply(time_s=1.0).model_dump_json()


@contextmanager
def fake_server(ping_interval: float | None = None, close_after_s: float | None = None
                ) -> Iterator[int]:
    """Serve on a free loopback port until the block ends; yields the port. With
    ``close_after_s``, the server closes each connection that long after opening it."""
    ready, stop = threading.Event(), None
    port = 0

    async def session(connection) -> None:
        await connection.recv()  # the OpenSession
        await connection.send(OPENED)
        if close_after_s is not None:
            await asyncio.sleep(close_after_s)
            await connection.close(1008, "the script sent nothing for 0.1 s")
            return
        async for _ in connection:
            await connection.send(ANSWER)

    async def main() -> None:
        nonlocal stop, port
        stop = asyncio.get_running_loop().create_future()
        async with serve(session, "127.0.0.1", 0, ping_interval=ping_interval,
                         ping_timeout=ping_interval, close_timeout=0.5) as server:
            port = server.sockets[0].getsockname()[1]
            ready.set()
            await stop

    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_until_complete, args=(main(),), daemon=True)
    thread.start()
    assert ready.wait(10)
    try:
        yield port
    finally:
        loop.call_soon_threadsafe(stop.set_result, None)
        thread.join(10)
        loop.close()


def transport(port: int) -> RemoteTransport:
    return RemoteTransport(f"http://127.0.0.1:{port}", "slt_test", OpenSession())


def test_replies_are_read_by_the_calling_thread(monkeypatch):
    """No thread hop per message: the client's socket is read only by the thread that
    called (websockets' threaded client read every message in a thread of its own)."""
    readers: list[threading.Thread] = []
    port_holder: list[int] = []
    recv = socket.socket.recv

    def watched(sock, *args):
        if sock.getpeername()[1] in port_holder:  # the client's end of the connection
            readers.append(threading.current_thread())
        return recv(sock, *args)

    monkeypatch.setattr(socket.socket, "recv", watched)
    with fake_server() as port:
        port_holder.append(port)
        remote = transport(port)
        for _ in range(5):
            remote.sleep(1.0)
        assert remote.time_s == 1.0
        remote.close()
    assert readers and set(readers) == {threading.main_thread()}


def test_pings_are_answered_while_the_script_is_busy(monkeypatch):
    """A script away from the connection longer than the server's ping timeout keeps its
    session: the keepalive thread answers the pings."""
    monkeypatch.setattr(websocket_module, "KEEPALIVE_S", 0.05)
    with fake_server(ping_interval=0.2) as port:
        remote = transport(port)
        time.sleep(1.5)  # several ping intervals and timeouts with no call
        remote.sleep(1.0)
        assert remote.time_s == 1.0
        remote.close()


def test_a_closed_connection_is_a_transport_error():
    from client_api.errors import TransportError

    with fake_server() as port:
        remote = transport(port)
    with pytest.raises(TransportError, match="course server"):
        remote.sleep(1.0)


def test_a_close_read_while_the_script_was_away_gives_the_servers_reason(monkeypatch):
    """The keepalive thread read the server's close: the next call still says why."""
    from client_api.errors import TransportError

    monkeypatch.setattr(websocket_module, "KEEPALIVE_S", 0.05)
    with fake_server(close_after_s=0.1) as port:
        remote = transport(port)
        time.sleep(0.6)
        with pytest.raises(TransportError, match="the script sent nothing for 0.1 s"):
            remote.sleep(1.0)
