"""A bare viser protocol client for tests: a WebSocket that viser counts as a connected browser.

It speaks only the handshake (the ``viser-v<version>`` subprotocol) and the first camera report,
after which viser counts a client as connected (and calls ``on_client_connect``); it never reads
the scene, so it is for tests of what happens when someone connects, without a real browser.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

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
def viser_client(port: int, registered: Callable[[], object] | None = None
                 ) -> Iterator[ClientConnection]:
    """Connect to the viser server on ``port`` (this machine) and send the first camera report;
    with ``registered``, wait until it holds. Disconnects on exit."""
    ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"],
                 max_size=None)
    try:
        ws.send(msgspec.msgpack.encode(CAMERA_REPORT))
        if registered is not None:
            wait_for(registered, timeout_s=10.0, what="viser to register the client")
        yield ws
    finally:
        ws.close()


@contextlib.contextmanager
def connected_to(server: viser.ViserServer) -> Iterator[ClientConnection]:
    """A client of an in-process ``server``, once the server lists it."""
    before = set(server.get_clients())
    with viser_client(server.get_port(), lambda: set(server.get_clients()) - before) as ws:
        yield ws
