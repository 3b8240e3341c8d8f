"""The course server: one WebSocket to ``WS /api/v1/sessions``, the show in a server session.

The script sends one :class:`~client_api.protocol.OpenSession` (protocol version, the show's
settings, the speed), then every call as a wire ``Request`` text message and blocks for its
``Reply``, exactly as over the grader's pipe: the script drives show time, the server paces it
to the wall clock at the session's speed. The connection is
:class:`~client_api.transports.websocket.WebSocket` (``websockets``' protocol driven in the
script's own thread: no event loop, no thread hop per message; pure Python, no server
dependencies).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit, urlunsplit

from websockets.exceptions import ConnectionClosed, InvalidStatus, WebSocketException

from client_api.errors import TransportError
from client_api.protocol import PROTOCOL_VERSION, OpenSession, SessionInfo
from client_api.transports.websocket import WebSocket
from client_api.transports.wire import RequestTransport

#: The server's session endpoint, below its URL.
SESSIONS_PATH = "/api/v1/sessions"
#: Largest message either side accepts, bytes (a hello reply for 100 000 drones is ~7 MB).
MAX_MESSAGE_BYTES = 16 * 1024 * 1024
#: How long connecting (TCP, TLS, the WebSocket handshake) may take, wall seconds.
CONNECT_TIMEOUT_S = 15.0


def sessions_url(server: str) -> str:
    """The WebSocket URL of ``server``'s sessions: ``http(s)://host[:port][/prefix]`` (or
    ``ws(s)://``) becomes ``ws(s)://host[:port][/prefix]/api/v1/sessions``."""
    parts = urlsplit(server.strip())
    scheme = {"http": "ws", "https": "wss", "ws": "ws", "wss": "wss"}.get(parts.scheme)
    if scheme is None or not parts.netloc:
        raise TransportError(
            f"SHOWLAB_SERVER must be the course server's address like https://showlab.example.org"
            f" or http://127.0.0.1:8000, got {server!r}")
    return urlunsplit((scheme, parts.netloc, parts.path.rstrip("/") + SESSIONS_PATH, "", ""))


class RemoteTransport(RequestTransport):
    """A live session on a course server, authenticated by an API token."""

    def __init__(self, server: str, token: str, opening: OpenSession) -> None:
        super().__init__()
        if not token:
            raise TransportError(
                "flying on a course server needs an API token: make one on the server "
                "(POST /api/v1/tokens, or your account page) and set SHOWLAB_TOKEN to it")
        self.url = sessions_url(server)
        try:
            self._ws = WebSocket(self.url, {"Authorization": f"Bearer {token}"},
                                 max_size=MAX_MESSAGE_BYTES, timeout_s=CONNECT_TIMEOUT_S)
        except InvalidStatus as exc:
            raise TransportError(_refusal(self.url, exc)) from None
        except (OSError, TimeoutError, WebSocketException) as exc:
            raise TransportError(f"could not reach the course server at {self.url}: "
                                 f"{exc or type(exc).__name__}") from None
        try:
            reply = self._call(opening)
        except BaseException:
            self._ws.close()
            raise
        if reply.show is not None and reply.show.version != PROTOCOL_VERSION:
            self._ws.close()
            raise TransportError(
                f"the course server speaks Showlab protocol version {reply.show.version}, this "
                f"client_api speaks version {PROTOCOL_VERSION}; install the client library "
                "version the course uses")
        self._describe(reply.show)
        if reply.session is None:
            raise TransportError("the course server did not name the session it opened")
        #: The server's session (its ``id`` names it in ``GET /api/v1/sessions/{id}``).
        self.session: SessionInfo = reply.session

    def finish(self, land_reason: str | None = None):
        """End the show on the server (kept there if the session was opened with ``keep``),
        then close the connection. Returns None: download the recording from the server."""
        try:
            return super().finish(land_reason)
        finally:
            self.close()

    def close(self) -> None:
        """Close the connection (the server then ends the session if it is still live)."""
        self._ws.close()

    def _exchange(self, body: bytes) -> bytes:
        try:
            return self._ws.exchange(body)
        except ConnectionClosed as exc:
            raise TransportError(_closed(exc)) from None
        except (OSError, WebSocketException) as exc:
            raise TransportError(f"the connection to the course server broke: {exc}") from None


def open_remote(server: str, token: str, **fields: Any) -> RemoteTransport:
    """A transport on a new session of ``server``; ``fields`` are OpenSession's (``source``
    defaults to the running script's text, so a kept scenario session stores it)."""
    fields.setdefault("source", main_source())
    return RemoteTransport(server, token, OpenSession(**fields))


def main_source() -> str:
    """The text of the script Python is running (``__main__``'s file); "" when there is none
    (an interactive session, ``python -c``) or it cannot be read."""
    path = getattr(sys.modules.get("__main__"), "__file__", None)
    if not path:
        return ""
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return ""


def _closed(exc: ConnectionClosed) -> str:
    """Why the server ended the session, in its own words when it gave them."""
    reason = exc.rcvd.reason if exc.rcvd is not None else ""
    if reason:
        return f"the course server ended the session: {reason}"
    return ("the connection to the course server was lost (the network dropped or the server "
            "stopped); the session has ended on the server")


def _refusal(url: str, exc: InvalidStatus) -> str:
    """The server's reason for refusing the connection: the message of its JSON error."""
    response = exc.response
    try:
        detail = json.loads(response.body or b"{}")["error"]["message"]
    except (ValueError, KeyError, TypeError):
        detail = (response.body or b"").decode(errors="replace")[:200] or "no reason given"
    return f"the course server at {url} refused the session ({response.status_code}): {detail}"
