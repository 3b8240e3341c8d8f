"""Frames of a show whose simulator is not in this thread, as :class:`WatchedShow` listeners.

A live session publishes its frames to a hub (``server.sessions.frames.FrameHub``: the latest
frame, read by subscriptions). :class:`HubFeed` turns that into the listener interface the
watch registry uses: while at least one listener is subscribed, one thread of its own reads the
hub (``subscription.get``) and calls each listener with a
:class:`server.sim.recorder.Frame`; with none, no thread runs and the hub is not read. Frames a
slow listener misses are skipped, never queued (the hub keeps only the latest).

The hub is duck-typed (``subscribe() -> subscription`` with ``get(timeout) -> frame | None``
and ``close()``; a frame has ``t_s``, ``pos``, ``led``, ``state``), so this package does not
import the sessions.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from server.sim.recorder import Frame

#: How long the reader waits for a frame before it looks again whether it should stop, s.
POLL_S = 0.5


class HubFeed:
    """``subscribe`` / ``unsubscribe`` of frame listeners, fed from ``hub``. Thread-safe."""

    def __init__(self, hub: Any) -> None:
        self._hub = hub
        self._listeners: tuple[Callable[[Frame], None], ...] = ()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    @property
    def reading(self) -> bool:
        """Whether the reader thread runs (only while someone listens)."""
        thread = self._thread
        return thread is not None and thread.is_alive()

    def subscribe(self, listener: Callable[[Frame], None]) -> None:
        with self._lock:
            self._listeners += (listener,)
            if self._thread is None:
                self._thread = threading.Thread(target=self._read, name="showlab-watch-feed",
                                                daemon=True)
                self._thread.start()

    def unsubscribe(self, listener: Callable[[Frame], None]) -> None:
        with self._lock:
            self._listeners = tuple(f for f in self._listeners if f != listener)

    def _more(self) -> bool:
        """Whether to read on; when not, the thread is forgotten under the lock, so the next
        ``subscribe`` starts a new one."""
        with self._lock:
            if self._listeners:
                return True
            self._thread = None
            return False

    def _read(self) -> None:
        subscription = self._hub.subscribe()
        try:
            while self._more():
                live = subscription.get(timeout=POLL_S)
                if live is None:
                    if getattr(self._hub, "closed", False):
                        with self._lock:
                            self._thread = None
                        return
                    continue
                frame = Frame(live.t_s, live.pos, live.led, live.state)
                for listener in self._listeners:
                    listener(frame)
        finally:
            subscription.close()
