"""The course server's watchable live shows, by session id: :class:`WatchRegistry`.

The live sessions register a show when it starts flying (``register(show) -> LiveHost``), call
``host.end(recording, report)`` when it is over, and ``unregister(id)`` when the session is
gone (its view, viser server, port and threads go with it). The routes of
:mod:`server.watch.routes` look shows up here. One registry per app (``app.state.watch``).
"""

from __future__ import annotations

import threading

from server.watch.host import DEFAULT_IDLE_STOP_S, LiveHost
from server.watch.show import WatchedShow


class WatchRegistry:
    """Thread-safe map of session id -> :class:`LiveHost`."""

    def __init__(self, *, idle_stop_s: float = DEFAULT_IDLE_STOP_S,
                 update_hz: float = 25.0) -> None:
        self.idle_stop_s = idle_stop_s
        self.update_hz = update_hz
        self._hosts: dict[str, LiveHost] = {}
        self._lock = threading.Lock()

    def register(self, show: WatchedShow) -> LiveHost:
        """Make ``show`` watchable at ``/sessions/{show.id}/view``. Nothing starts until its
        first watcher. ValueError if the id is registered already."""
        with self._lock:
            if show.id in self._hosts:
                raise ValueError(f"session {show.id!r} is registered already; unregister it "
                                 "first or use a new session id")
            host = LiveHost(show, idle_stop_s=self.idle_stop_s, update_hz=self.update_hz)
            self._hosts[show.id] = host
            return host

    def unregister(self, show_id: str) -> None:
        """Stop the show's view (watchers are disconnected) and forget it; nothing happens for
        an unknown id."""
        with self._lock:
            host = self._hosts.pop(show_id, None)
        if host is not None:
            host.close()

    def get(self, show_id: str) -> LiveHost | None:
        with self._lock:
            return self._hosts.get(show_id)

    def ids(self) -> list[str]:
        with self._lock:
            return list(self._hosts)

    def close(self) -> None:
        """Unregister every show (the app's shutdown)."""
        for show_id in self.ids():
            self.unregister(show_id)
