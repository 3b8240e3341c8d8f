"""The script's socket handed to the session's worker: requests bypass the server's event
loop; a request out of turn, the server stopping, and a server that cannot hand sockets over
each end the session with a reason the script is told."""

from __future__ import annotations

import threading
import time

import pytest
from websockets.exceptions import ConnectionClosed

from client_api import Show, TransportError
from client_api.protocol import PROTOCOL_VERSION, OpenSession, Reply, SleepRequest, TelemetryRequest
from client_api.transports.remote import MAX_MESSAGE_BYTES, sessions_url
from client_api.transports.websocket import WebSocket
from server.sessions.conversation import DISCONNECTED, OUT_OF_TURN
from tests.live.server import in_process_server
from tests.live.test_lifecycle import process_alive, wait_until
from tests.server.live import LiveServer
from tests.server.seed import PASSWORD, seed_world


def open_raw(server, username: str, **opening) -> tuple[WebSocket, Reply]:
    """A bare WebSocket on a new session (OpenSession sent, its reply read)."""
    ws = WebSocket(sessions_url(server.url),
                   {"Authorization": f"Bearer {server.token(username)[0]}"},
                   max_size=MAX_MESSAGE_BYTES, timeout_s=30.0)
    first = OpenSession(version=PROTOCOL_VERSION, speed=1.0, **opening)
    return ws, Reply.model_validate_json(ws.exchange(first.model_dump_json().encode()))


def send_raw(ws: WebSocket, text: str) -> None:
    """Send a message without reading the reply."""
    with ws._lock:
        ws._protocol.send_text(text.encode())
        ws._flush()


def close_reason(ws: WebSocket) -> str:
    """The reason of the server's close frame (reading past any replies before it)."""
    with pytest.raises(ConnectionClosed) as closed:
        while True:
            ws._read()
    return closed.value.rcvd.reason


def test_every_message_on_the_handed_socket_is_counted(server):
    show = Show.remote(server.url, server.token("stu_a2")[0], drones=2, speed=0)
    session = live_session(server, show.session.id)
    sent = []
    exchange = show.transport._exchange
    show.transport._exchange = lambda body: (sent.append(body), exchange(body))[1]
    drones = [show.connect(i) for i in range(2)]
    for d in drones:
        d.takeoff(1.0)
    for _ in range(5):
        drones[0].get_position()
    assert len(sent) > 5 and session.messages == len(sent)  # counted in the worker process
    show.finish()
    wait_until(lambda: not session.live, what="the session to end")
    assert session.status == "finished" and session.messages == len(sent)


def test_a_request_sent_while_the_last_one_steps_ends_the_session_at_once(server):
    ws, reply = open_raw(server, "stu_a2", settings={"n_drones": 1})
    assert reply.session is not None
    session = live_session(server, reply.session.id)
    started = time.monotonic()
    send_raw(ws, SleepRequest(seconds=30.0).model_dump_json())  # 30 s at show speed
    time.sleep(0.5)
    send_raw(ws, TelemetryRequest(drone=0).model_dump_json())
    assert close_reason(ws) == OUT_OF_TURN[:123]
    assert time.monotonic() - started < 10.0  # noticed mid-request, not after it
    wait_until(lambda: session.process is None, what="the worker process to be reaped")
    assert session.status == "ended" and session.reason == OUT_OF_TURN
    ws._sock.close()


def test_a_request_sent_before_the_session_s_first_reply_ends_it(server):
    ws = WebSocket(sessions_url(server.url),
                   {"Authorization": f"Bearer {server.token('stu_a2')[0]}"},
                   max_size=MAX_MESSAGE_BYTES, timeout_s=30.0)
    opening = OpenSession(version=PROTOCOL_VERSION, speed=0.0, settings={"n_drones": 1})
    send_raw(ws, opening.model_dump_json())
    send_raw(ws, TelemetryRequest(drone=0).model_dump_json())  # while the show starts
    assert close_reason(ws) == OUT_OF_TURN[:123]
    ws._sock.close()


def test_a_script_gone_before_the_session_s_first_reply_leaves_it_disconnected(server):
    with server.bearer("stu_a2") as api:
        before = {s["id"] for s in api.get("/sessions").json()["items"]}
        ws = WebSocket(sessions_url(server.url),
                       {"Authorization": api.headers["Authorization"]},
                       max_size=MAX_MESSAGE_BYTES, timeout_s=30.0)
        opening = OpenSession(version=PROTOCOL_VERSION, speed=0.0, settings={"n_drones": 1})
        send_raw(ws, opening.model_dump_json())
        ws._sock.close()  # gone while the show starts, before its socket is handed over

        def ended() -> list[dict]:
            found = [s for s in api.get("/sessions").json()["items"] if s["id"] not in before]
            return [s for s in found if s["ended_at"] is not None]

        wait_until(ended, what="the session to end")
        (session,) = ended()
    assert (session["status"], session["reason"]) == ("disconnected", DISCONNECTED)


def test_a_client_offering_compression_gets_a_plain_connection_its_worker_serves(server):
    from websockets.sync.client import connect  # offers permessage-deflate, as browsers do

    with server.bearer("stu_a2") as api, connect(
            sessions_url(server.url), compression="deflate",
            additional_headers={"Authorization": api.headers["Authorization"]}) as ws:
        assert ws.protocol.extensions == []  # declined: the worker frames plain messages
        ws.send(OpenSession(version=PROTOCOL_VERSION, speed=0.0,
                            settings={"n_drones": 1}).model_dump_json())
        assert Reply.model_validate_json(ws.recv(timeout=60)).show.n_drones == 1
        ws.send(TelemetryRequest(drone=0).model_dump_json())  # served by the worker
        assert Reply.model_validate_json(ws.recv(timeout=60)).telemetry.drone == 0


def test_a_stopping_server_ends_its_handed_sessions_and_tells_the_script(tmp_path):
    with in_process_server(tmp_path) as stopping:
        show = Show.remote(stopping.url, stopping.token("stu_a2")[0], drones=1, speed=1.0)
        session = live_session(stopping, show.session.id)
        pid = session.process.pid
        drone = show.connect(0)
        failure: list[BaseException] = []

        def fly() -> None:
            try:
                drone.takeoff(1.0)
                drone.goto(0.0, 30.0, 1.0, speed=1.0)  # 30 s at show speed
            except BaseException as exc:  # noqa: BLE001 - looked at below
                failure.append(exc)

        flying = threading.Thread(target=fly)
        flying.start()
        wait_until(lambda: session.time_s > 1.0, what="the show to fly")
        stopped_at = time.monotonic()
    assert time.monotonic() - stopped_at < 15.0  # uvicorn did not wait for the show's end
    flying.join(timeout=30)
    assert isinstance(failure[0], TransportError)
    assert "the course server is stopping" in str(failure[0])
    assert session.status == "ended" and not process_alive(pid)


def test_a_server_that_cannot_hand_sockets_over_refuses_live_sessions(tmp_path):
    with in_process_server(tmp_path, handoff=False) as plain:
        with pytest.raises(TransportError, match="this course server cannot host live sessions: "
                                                 "serve it with `showlab serve`"):
            Show.remote(plain.url, plain.token("stu_a2")[0], drones=1, speed=0)
        assert plain.registry.live_sessions() == []


def live_session(server, session_id: str):
    """The server's live session ``session_id``."""
    return next(s for s in server.registry.live_sessions() if s.id == session_id)


def test_showlab_serve_stopped_after_a_live_session_stops_cleanly(tmp_path):
    """uvicorn ends a server stopped by SIGTERM with the signal itself (no atexit): nothing the
    sessions shared with their workers may need cleaning then (a named semaphore did, and the
    resource tracker warned of it)."""
    url = f"sqlite:///{tmp_path / 'showlab.db'}"
    seed_world(url)
    served = LiveServer(tmp_path / "data", url).start(timeout_s=120.0)
    try:
        with served.token_client("stu_a2", PASSWORD) as c:
            token = c.headers["Authorization"].removeprefix("Bearer ")
        show = Show.remote(served.url, token, drones=2, speed=0)
        show.connect(0).takeoff(1.0)
        show.finish()
    finally:
        served.stop()
    assert "Finished server process" in served.output
    assert "leaked" not in served.output and "Traceback" not in served.output
