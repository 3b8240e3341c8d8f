"""What a watcher's WebSocket carries, read without a browser (tests and bench/watch.py).

:func:`watcher` connects like the viser client does (its ``viser-v<version>`` subprotocol and
the first camera report, after which viser counts it as a client); :func:`decode` reads one
of viser's binary frames (two little-endian u64 sizes, zstd-compressed msgpack with the
messages and the server's ``timestampSec`` — its ``time.perf_counter()`` at send — then raw
buffers).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import msgspec
import viser
import zstandard
from websockets.sync.client import ClientConnection, connect

from tests.viewer.viser_client import CAMERA_REPORT

SUBPROTOCOL = f"viser-v{viser.__version__}"


@contextlib.contextmanager
def watcher(url: str, headers: dict[str, str] | None = None) -> Iterator[ClientConnection]:
    """A viser client on the WebSocket ``url`` (``ws://...``), ``headers`` in its handshake
    (a cookie, a bearer token, an Origin); closed on exit."""
    ws = connect(url, subprotocols=[SUBPROTOCOL], additional_headers=headers or {},
                 max_size=None, open_timeout=30.0)
    try:
        ws.send(msgspec.msgpack.encode(CAMERA_REPORT))
        yield ws
    finally:
        ws.close()


def decode(frame: bytes) -> dict:
    """One viser frame: ``{"messages": [...], "timestampSec": float, ...}``."""
    size = int.from_bytes(frame[:8], "little")
    compressed = int.from_bytes(frame[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + compressed],
                                                    max_output_size=size)
    return msgspec.msgpack.decode(inner)


def message_types(frame: bytes) -> list[str]:
    return [m.get("type", "") for m in decode(frame)["messages"]]
