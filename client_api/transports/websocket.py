"""A blocking WebSocket client whose messages move in the calling thread.

``websockets``' synchronous client reads the socket in a thread of its own and hands each
message to the caller through a condition variable: every reply then costs two thread
wake-ups and an interpreter-lock hand-over in the script's process (about 0.3 ms of CPU per
request, most of a live session's client cost). A live session is strictly one request, one
reply, so :class:`WebSocket` drives ``websockets``' sans-I/O :class:`ClientProtocol` itself:
:meth:`exchange` writes the request and reads until its reply, in the caller's thread. The
protocol does the handshake; after it, the requests and replies are framed by
:class:`~client_api.transports.framing.Framing` (the server sends no frame before the
script's first message, so the framing starts at a frame boundary) and the protocol sees only
the rest (pings, the closing handshake).

The course server pings every connection (uvicorn: every 20 s, closing it if no pong comes
within 20 s), and a script may compute for longer between two calls. The protocol answers a
ping whenever it reads, and a keepalive thread wakes every :data:`KEEPALIVE_S` to read what
arrived while no exchange is running (so pings are answered); it takes no part in an
exchange (both hold one lock).
"""

from __future__ import annotations

import select
import socket
import ssl
import threading
import time
from collections import deque

from websockets.client import ClientProtocol
from websockets.http11 import USER_AGENT, Response
from websockets.protocol import State
from websockets.uri import parse_uri

from client_api.transports.framing import Framing

#: How often the keepalive thread looks for pings while no exchange is running, s (well
#: inside the server's 20 s pong timeout).
KEEPALIVE_S = 5.0
#: Bytes read from the socket at a time.
READ_BYTES = 65536
#: How long closing waits for the server's closing handshake, s.
CLOSE_TIMEOUT_S = 2.0


class WebSocket:
    """One client connection: :meth:`exchange` a text message for the next one.

    Errors are ``websockets``' own: :class:`~websockets.exceptions.InvalidStatus` (the
    server refused the handshake, its response attached), ``ConnectionClosed`` (the close
    frame's code and reason in ``rcvd``), ``OSError`` / ``TimeoutError`` (the network)."""

    def __init__(self, url: str, headers: dict[str, str], max_size: int,
                 timeout_s: float) -> None:
        """Connect (TCP, TLS for ``wss://``, the handshake) within ``timeout_s``."""
        uri = parse_uri(url)
        sock = socket.create_connection((uri.host, uri.port), timeout=timeout_s)
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, True)
            if uri.secure:
                sock = ssl.create_default_context().wrap_socket(sock, server_hostname=uri.host)
            self._sock = sock
            self._protocol = ClientProtocol(uri, max_size=max_size)
            self._messages: deque[bytes] = deque()
            self._framing = Framing(self._protocol, max_size)
            self._handshake(headers, time.monotonic() + timeout_s)
            sock.settimeout(None)
        except BaseException:
            sock.close()
            raise
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._keepalive = threading.Thread(target=self._keep_alive, daemon=True,
                                           name="showlab-websocket-keepalive")
        self._keepalive.start()

    def exchange(self, text: bytes) -> bytes:
        """Send ``text`` (UTF-8) as a text message, return the next message from the server
        (its payload: a text message's UTF-8, a binary one's bytes). Once the server has
        closed the connection (the keepalive thread may have read its close frame), raises
        its ``ConnectionClosed``, with its code and reason."""
        with self._lock:
            if self._framing.can_send():
                self._sock.sendall(self._framing.encode_text(text))
            while not self._messages:
                self._read()
            return self._messages.popleft()

    def close(self) -> None:
        """Stop the keepalive thread, close the connection (the closing handshake, briefly)
        and the socket. Idempotent."""
        self._stop.set()
        if self._keepalive is not threading.current_thread():
            self._keepalive.join()
        with self._lock:
            try:
                if self._protocol.state is State.OPEN:
                    self._protocol.send_close()
                    self._flush()
                self._sock.settimeout(CLOSE_TIMEOUT_S)
                while self._protocol.state is not State.CLOSED:
                    self._read()
            except Exception:  # noqa: BLE001 - closing: the peer may be gone or slow
                pass
            finally:
                self._sock.close()

    # -------------------------------------------------------------------- the wire
    def _handshake(self, headers: dict[str, str], deadline: float) -> None:
        protocol = self._protocol
        request = protocol.connect()
        request.headers.update(headers)
        request.headers.setdefault("User-Agent", USER_AGENT)
        protocol.send_request(request)
        self._flush()
        while True:
            self._sock.settimeout(max(0.001, deadline - time.monotonic()))
            data = self._sock.recv(READ_BYTES)
            if data:
                protocol.receive_data(data)
            else:
                protocol.receive_eof()
            events = protocol.events_received()
            if protocol.handshake_exc is not None:
                raise protocol.handshake_exc
            if events:
                assert isinstance(events[0], Response)
                self._take(self._framing.messages(events[1:]))
                return
            if not data:
                raise ConnectionError("the server closed the connection during the handshake")

    def _read(self) -> None:
        """Read once (blocking), feed the protocol, send what it answers (pongs, the closing
        handshake); keep the messages. Raises the connection's close once it is closed."""
        protocol = self._protocol
        if protocol.state is State.CLOSED:
            raise protocol.close_exc
        data = self._sock.recv(READ_BYTES)
        self._take(self._framing.receive(data) if data else self._framing.receive_eof())
        self._flush()
        if not data and not self._messages:
            raise protocol.close_exc

    def _take(self, received: list) -> None:
        self._messages.extend(event for event in received if isinstance(event, bytes))

    def _flush(self) -> None:
        for data in self._protocol.data_to_send():
            if data:
                self._sock.sendall(data)
            else:  # the protocol half-closes the connection once it is done with it
                try:
                    self._sock.shutdown(socket.SHUT_WR)
                except OSError:
                    pass

    def _keep_alive(self) -> None:
        """Answer the server's pings while the script is away from the connection."""
        while not self._stop.wait(KEEPALIVE_S):
            if not self._lock.acquire(blocking=False):
                continue  # an exchange is reading: it answers them
            try:
                pending = isinstance(self._sock, ssl.SSLSocket) and self._sock.pending()
                while pending or select.select([self._sock], [], [], 0)[0]:
                    self._read()
                    pending = False
            except Exception:  # noqa: BLE001 - the next exchange reports the connection's end
                return
            finally:
                self._lock.release()
