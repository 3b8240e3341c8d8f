"""A bare viser protocol client for tests: a WebSocket that viser counts as a connected browser.

It speaks only the handshake (the ``viser-v<version>`` subprotocol) and the first camera report,
after which viser counts a client as connected (and calls ``on_client_connect``); it never reads
the scene, so it is for tests of what happens when someone connects, without a real browser.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import msgspec
import viser
from websockets.sync.client import ClientConnection, connect

from tests.viewer.browser_helpers import wait_for

#: A browser's first camera report (``ViewerCameraMessage``), which completes the connection.
CAMERA_REPORT = {"type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0),
                 "position": (0.0, -10.0, 2.0), "fov": 1.0, "near": 0.01, "far": 1000.0,
                 "image_height": 700, "image_width": 1000, "look_at": (0.0, 0.0, 2.0),
                 "up_direction": (0.0, 0.0, 1.0)}


@contextlib.contextmanager
def viser_client(server: viser.ViserServer) -> Iterator[ClientConnection]:
    """Connect to ``server`` and wait until it lists the client; disconnect on exit."""
    before = set(server.get_clients())
    ws = connect(f"ws://127.0.0.1:{server.get_port()}",
                 subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
    try:
        ws.send(msgspec.msgpack.encode(CAMERA_REPORT))
        wait_for(lambda: set(server.get_clients()) - before, timeout_s=10.0,
                 what="viser to register the client")
        yield ws
    finally:
        ws.close()
