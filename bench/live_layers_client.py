"""The client side of ``bench/live_layers.py``: the bare wire both sides speak, the two client
transports, and the client process (``python bench/live_layers_client.py PORT MODE FLIGHT``).

Imports only the student library, so a client process loads no simulator.
"""

from __future__ import annotations

import json
import socket
import struct
import sys
import threading
import time
from collections import deque

from websockets.protocol import Protocol, Side

from client_api import use_show
from client_api.protocol import Hello, Reply
from client_api.show import Show
from client_api.transports.framing import Framing
from client_api.transports.websocket import WebSocket
from client_api.transports.wire import RequestTransport

#: The bare wire: each message's byte count, then its JSON.
LENGTH = struct.Struct("!I")
#: Largest WebSocket message, bytes (as the live client's).
MAX_SIZE = 2 ** 24


def _exactly(sock: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        part = sock.recv(n - len(data))
        if not part:
            raise EOFError
        data += part
    return data


def read_message(sock: socket.socket) -> bytes:
    """One message of the bare wire (EOFError once the peer has gone)."""
    return _exactly(sock, LENGTH.unpack(_exactly(sock, LENGTH.size))[0])


def write_message(sock: socket.socket, body: bytes) -> None:
    sock.sendall(LENGTH.pack(len(body)) + body)


class Bare(RequestTransport):
    """The bare wire: the host answers a ``Hello`` with the show."""

    def __init__(self, sock: socket.socket) -> None:
        super().__init__()
        self.sock, self.requests = sock, 0
        self._describe(self._call(Hello()).show)

    def _exchange(self, body: bytes) -> bytes:
        self.requests += 1
        write_message(self.sock, body)
        return read_message(self.sock)


class Socket(RequestTransport):
    """The live client's WebSocket on an open connection (its handshake left out): the worker
    speaks first, with the show."""

    def __init__(self, sock: socket.socket) -> None:
        super().__init__()
        self.requests = 0
        ws = self.ws = object.__new__(WebSocket)
        ws._sock, ws._protocol = sock, Protocol(Side.CLIENT, max_size=MAX_SIZE)
        ws._framing, ws._messages = Framing(ws._protocol, MAX_SIZE), deque()
        ws._lock = threading.Lock()
        while not ws._messages:
            ws._read()
        self._describe(Reply.model_validate_json(ws._messages.popleft()).show)

    def _exchange(self, body: bytes) -> bytes:
        self.requests += 1
        return self.ws.exchange(body)


def main(port: int, mode: str, flight: str) -> None:
    """Connect, say "ready", fly ``flight`` once told to go (a line on stdin), print its
    times, CPU seconds and requests as one JSON line."""
    sock = socket.create_connection(("127.0.0.1", port))
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, True)
    transport = (Socket if mode == "websocket" else Bare)(sock)
    show = Show(transport)
    use_show(show)
    print("ready", flush=True)
    sys.stdin.readline()
    start, cpu = time.time(), time.process_time()
    exec(compile(flight, "flight", "exec"), {"__name__": "__main__"})
    show.finish()
    print(json.dumps({"start": start, "end": time.time(), "cpu_s": time.process_time() - cpu,
                      "requests": transport.requests}))


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2], sys.argv[3])
