"""Starting and stopping viser servers without viser's console output.

viser 1.1.1 prints a boxed banner (its HTTP and WebSocket addresses) when a ``ViserServer`` starts
and "(viser) Server stopped" when it stops, whatever ``verbose`` says (``verbose=False`` only
quiets its per-client messages). Showlab prints its own line with the address to open, so both
are silenced here: rich's global console, which viser prints through, is muted for the duration
of the call. Other output (the student's prints, Python's own) is untouched.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import rich
import viser

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080


@contextlib.contextmanager
def _rich_muted() -> Iterator[None]:
    console = rich.get_console()
    was = console.quiet
    console.quiet = True
    try:
        yield
    finally:
        console.quiet = was


def start_server(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> viser.ViserServer:
    """A quiet viser server on ``host:port`` (port 0 picks a free one; see ``get_port()``)."""
    with _rich_muted():
        return viser.ViserServer(host=host, port=port, verbose=False)


def stop_server(server: viser.ViserServer) -> None:
    """Stop ``server`` without its "Server stopped" line."""
    with _rich_muted():
        server.stop()
