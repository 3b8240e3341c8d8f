"""uvicorn's WebSocket protocol, able to hand an open connection's socket to another process.

A live session's messages go between the script and the session's worker process. Relayed
through the server process, each one costs the server's event loop, uvicorn's framing and the
pipe twice a request: more CPU than the simulation itself on this machine (docs/live.md). So
once the server has authenticated the script and opened its session, it hands the socket
over: the worker speaks WebSocket on it directly, and the server steps back in only to end
the connection.

:class:`HandoffWebSocketProtocol` is uvicorn's own ``websockets`` sans-I/O protocol
(``ws=HandoffWebSocketProtocol``) with one ASGI extension in each WebSocket scope,
:data:`EXTENSION`: a :class:`SocketHandoff` whose :meth:`~SocketHandoff.take` stops uvicorn
reading and pinging the connection and gives its file descriptor, with the bytes uvicorn had
received but not yet parsed into a message. After that the app must not receive from the
connection; it may still send (the final reply, the close frame: sending a close resumes
uvicorn's reading for the peer's closing handshake). A server stopping calls the taker's
``on_shutdown`` instead of writing its own close frame over the new owner's messages.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from uvicorn.protocols.websockets.websockets_sansio_impl import WebSocketsSansIOProtocol

from server.sessions.conversation import DISCONNECTED, OUT_OF_TURN

#: The scope's ``extensions`` key of the :class:`SocketHandoff`.
EXTENSION = "showlab.socket_handoff"


class HandoffRefused(Exception):
    """The connection cannot be handed over: it is closing (``status`` "disconnected") or a
    message is waiting (the script spoke out of turn: "ended"); ``reason`` says which."""

    def __init__(self, status: str, reason: str) -> None:
        super().__init__(reason)
        self.status, self.reason = status, reason


@dataclass(frozen=True)
class HandedSocket:
    """A taken connection: its socket's file descriptor (still the server's: send a copy),
    the bytes received but not yet parsed, and uvicorn's settings for it: the largest message,
    bytes, and the keepalive ping's interval and timeout, s (None: none)."""

    fd: int
    unparsed: bytes
    max_size: int | None
    ping_interval_s: float | None
    ping_timeout_s: float | None


class SocketHandoff:
    """The :data:`EXTENSION` of one connection."""

    def __init__(self, protocol: HandoffWebSocketProtocol) -> None:
        self._protocol = protocol

    def plain(self) -> None:
        """Call before accepting the connection: it takes no extension. uvicorn agrees to
        permessage-deflate when a client offers it (browsers and ``websockets`` do), but the
        worker that takes the socket frames plain messages."""
        self._protocol.decline_extensions()

    def take(self, on_shutdown: Callable[[], None]) -> HandedSocket:
        """Stop reading and pinging the connection and give its socket; ``on_shutdown`` is
        called (on the loop) if the server stops while the socket is taken. HandoffRefused if
        the connection is closing or a whole message is waiting to be received (a peer
        speaking out of turn)."""
        return self._protocol.hand_off(on_shutdown)


class HandoffWebSocketProtocol(WebSocketsSansIOProtocol):
    """uvicorn's ``websockets-sansio`` protocol with :data:`EXTENSION` in every scope."""

    _on_shutdown: Callable[[], None] | None = None

    def handle_connect(self, event) -> None:
        super().handle_connect(event)
        scope = getattr(self, "scope", None)  # absent if the handshake was refused
        if scope is not None:
            scope["extensions"][EXTENSION] = SocketHandoff(self)

    def decline_extensions(self) -> None:
        """Before the handshake's response goes out: take back the extensions uvicorn agreed
        to when the request came (``handle_connect``), so the client uses none."""
        headers = self.response.headers
        if "Sec-WebSocket-Extensions" in headers:
            del headers["Sec-WebSocket-Extensions"]
        self.conn.extensions = []

    def hand_off(self, on_shutdown: Callable[[], None]) -> HandedSocket:
        if (not self.handshake_complete or self.close_sent or self.disconnected
                or self.transport.is_closing()):
            raise HandoffRefused("disconnected", DISCONNECTED)
        if not self.queue.empty() or self.frames:
            raise HandoffRefused("ended", OUT_OF_TURN)
        self.stop_keepalive()
        if not self.read_paused:
            self.read_paused = True
            self.transport.pause_reading()
        self._on_shutdown = on_shutdown
        unparsed = bytes(self.conn.reader.buffer)
        self.conn.reader.buffer.clear()
        config = self.config
        return HandedSocket(self.transport.get_extra_info("socket").fileno(), unparsed,
                            config.ws_max_size, config.ws_ping_interval, config.ws_ping_timeout)

    def shutdown(self) -> None:
        if self._on_shutdown is not None and not self.close_sent:
            on_shutdown, self._on_shutdown = self._on_shutdown, None
            on_shutdown()  # the taker ends the conversation, then closes through the app
            return
        super().shutdown()
