"""The worker's end of a live session's WebSocket, once the server has handed it the socket.

The server authenticates the script, opens its session, answers its ``OpenSession`` and then
hands the connection's socket to the session's worker process
(:mod:`server.sessions.socket_handoff`), so each request goes from the script's process to the
worker and back, with no hop through the server. :func:`converse` answers requests until the
conversation ends and says how (:class:`End`): the server then ends the session, sends the
finishing request's reply once what the show kept is stored, and closes the connection with the
reason. What the server did for each message is done here: the idle timeout, keepalive pings,
the user's message rate (a token bucket shared by the user's workers), the message count, and
noticing the script going or speaking out of turn while a request steps the show
(:meth:`Conversation.check`, called at every recorded frame).

The socket stays non-blocking (its file description is shared with the server's copy): reads
and writes wait in ``poll``.
"""

from __future__ import annotations

import select
import socket
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from websockets.frames import Frame, Opcode
from websockets.protocol import Protocol, Side

from client_api.transports.framing import Framing
from server.sessions.limits import MessageRate, SessionLimitReached

#: Bytes read from the socket at a time.
READ_BYTES = 65536
_READABLE = select.POLLIN | select.POLLPRI | select.POLLHUP | select.POLLERR

DISCONNECTED = "the script's connection closed"
OUT_OF_TURN = "the script sent a request before the reply to its last one: one request at a time"
FINISHED = "the script finished its show"


@dataclass(frozen=True)
class Rules:
    """How the worker holds the conversation: the server's idle timeout, s, and uvicorn's
    settings for the connection (:class:`~server.sessions.socket_handoff.HandedSocket`)."""

    idle_timeout_s: float
    #: The largest message taken, bytes (None: any).
    max_size: int | None = None
    #: Ping the script after this long without hearing from it (None: never) and give up on
    #: it if its pong is this late, s (as uvicorn does for every other WebSocket).
    ping_interval_s: float | None = 20.0
    ping_timeout_s: float | None = 20.0


@dataclass(frozen=True)
class End:
    """How the conversation ended: ``status`` a :class:`~server.sessions.session.SessionStatus`
    value, the reason the script is told and, when the show finished, the finishing request's
    reply (the server sends it once what the show kept is stored) and what was kept."""

    status: str
    reason: str
    reply: bytes | None = None
    kept: object | None = None     # server.sessions.flight.Kept


class Over(Exception):
    """The conversation has ended (its :class:`End` is ``args[0]``)."""


class Conversation:
    """A server-side WebSocket over a handed socket: whole text messages in, replies out."""

    def __init__(self, sock: socket.socket, unparsed: bytes, rules: Rules, pipe_fd: int,
                 on_pipe: Callable[[], None]) -> None:
        """``unparsed``: bytes the server had received on the socket but not parsed;
        ``on_pipe()`` is called whenever ``pipe_fd`` (the server's pipe) is readable while
        :meth:`next_message` waits."""
        self._sock = sock
        self._protocol = Protocol(Side.SERVER, max_size=rules.max_size)
        self._framing = Framing(self._protocol, rules.max_size)
        self._rules = rules
        self._messages: deque[bytes] = deque()
        self._closed = False
        self._socket_poll = select.poll()
        self._socket_poll.register(sock.fileno(), _READABLE)
        #: The socket and the pipe (:meth:`next_message` waits on both).
        self._waiting = select.poll()
        self._waiting.register(sock.fileno(), _READABLE)
        self._waiting.register(pipe_fd, _READABLE)
        self._pipe_fd, self._on_pipe = pipe_fd, on_pipe
        self._ping_sent_at: float | None = None
        if unparsed:
            self._take(self._framing.receive(unparsed))

    def next_message(self) -> bytes:
        """Block for the script's next message (serving the pipe meanwhile); Over on its
        close, EOF, the idle timeout or a missed pong."""
        rules = self._rules
        idle_at = time.monotonic() + rules.idle_timeout_s
        last_heard = time.monotonic()
        while not self._messages:
            if self._closed:
                raise Over(End("disconnected", DISCONNECTED))
            now = time.monotonic()
            if now >= idle_at:
                raise Over(End("idle", f"the script sent nothing for {rules.idle_timeout_s:g} s "
                                       "(the server's idle timeout, SHOWLAB_LIVE_IDLE_TIMEOUT_S)"))
            wake_at = idle_at
            if rules.ping_interval_s is not None:
                if self._ping_sent_at is None:
                    if now - last_heard >= rules.ping_interval_s:
                        self._ping(now)
                    else:
                        wake_at = min(wake_at, last_heard + rules.ping_interval_s)
                if self._ping_sent_at is not None and rules.ping_timeout_s is not None:
                    late_at = self._ping_sent_at + rules.ping_timeout_s
                    if now >= late_at:
                        raise Over(End("disconnected", "the script's connection stopped "
                                       f"answering pings (none for {rules.ping_timeout_s:g} s)"))
                    wake_at = min(wake_at, late_at)
            for fd, _ in self._waiting.poll(max(0.0, wake_at - now) * 1e3):
                if fd == self._pipe_fd:
                    self._on_pipe()
                elif self._read():
                    last_heard = time.monotonic()
        return self._messages.popleft()

    def check(self) -> None:
        """While a request steps the show: read what the script sent meanwhile; Over if it
        went (or closed) or sent another request before this one's reply."""
        if self._socket_poll.poll(0):
            self._read()
        if self._messages:
            raise Over(End("ended", OUT_OF_TURN))
        if self._closed:
            raise Over(End("disconnected", DISCONNECTED))

    def send(self, text: bytes) -> None:
        """One text message to the script (Over if the connection has gone)."""
        if not self._framing.can_send():
            raise Over(End("disconnected", DISCONNECTED))
        self._write(self._framing.encode_text(text))

    # -------------------------------------------------------------------- the wire
    def _read(self) -> bool:
        """Read once (the socket is readable): feed the protocol, answer its control frames,
        keep whole messages. True if anything came."""
        try:
            data = self._sock.recv(READ_BYTES)
        except BlockingIOError:
            return False
        except OSError:
            data = b""
        if data:
            frames = self._framing.receive(data)
        else:
            frames = self._framing.receive_eof()
            self._closed = True
        self._take(frames)
        self._flush()
        return True

    def _take(self, received: list[bytes | Frame]) -> None:
        for event in received:
            if isinstance(event, bytes):
                self._messages.append(event)
            elif event.opcode is Opcode.CLOSE:
                self._closed = True
            elif event.opcode is Opcode.PONG:
                self._ping_sent_at = None
        if self._protocol.parser_exc is not None:  # a frame the protocol cannot take
            self._closed = True

    def _ping(self, now: float) -> None:
        self._protocol.send_ping(b"showlab")
        self._ping_sent_at = now
        self._flush()

    def _flush(self) -> None:
        for data in self._protocol.data_to_send():
            if data:
                self._write(data)

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        writable = None
        while view:
            try:
                view = view[self._sock.send(view):]
            except BlockingIOError:
                if writable is None:
                    writable = select.poll()
                    writable.register(self._sock.fileno(), select.POLLOUT)
                writable.poll(1000)
            except OSError:
                self._closed = True
                raise Over(End("disconnected", DISCONNECTED)) from None


def converse(conversation: Conversation, flight, rate: MessageRate, count: Callable[[], None]
             ) -> End:
    """Answer the script's requests with ``flight`` (a :class:`~server.sessions.flight.Flight`)
    until the conversation ends; how it ended. ``count()`` counts each message; one over the
    user's ``rate`` gets a refusal and the session goes on."""
    try:
        while True:
            body = conversation.next_message()
            count()
            try:
                rate.take()
            except SessionLimitReached as exc:
                conversation.send(flight.refusal("limit", str(exc)))
                continue
            reply, finished, kept = flight.handle(body)
            if finished:
                return End("finished", FINISHED, reply, kept)
            conversation.send(reply)
    except Over as over:
        return over.args[0]
