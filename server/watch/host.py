"""One registered show's 3D view: :class:`LiveHost`.

The view is a :class:`server.viewer.live.LiveView` with a viser server of its own on a free
loopback port (never exposed; the course server proxies to it). It exists only while someone
watches: the first watcher (:meth:`LiveHost.attach`) starts it and subscribes it to the show's
frames, and ``idle_stop_s`` after the last one left (:meth:`LiveHost.detach`) it is stopped and
unsubscribed, so a show nobody watches costs its simulator nothing (no listener, no thread, no
port). Whoever watches shares the one view: the simulation thread hands it at most
``update_hz`` frames per wall second (the view shows no more; a show flown faster than that
has the frames in between dropped before any copy) and copies each of them once
(``LiveView.on_frame``), whatever the number of watchers; viser fans the scene out to them.

When the show ends (:meth:`LiveHost.end`), the view switches to playing the recording back, as
``showlab run --view`` does; a watcher who arrives later gets that playback.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING

from server.watch.show import WatchedShow

if TYPE_CHECKING:
    from planner.recording import Recording
    from planner.report import Report
    from server.viewer.live import LiveView

log = logging.getLogger("showlab.watch")

#: Loopback address of every show's viser server.
LOOPBACK = "127.0.0.1"
#: How long a view stays up after its last watcher left, s (a page reload keeps its view).
DEFAULT_IDLE_STOP_S = 30.0


class ShowClosed(Exception):
    """The show was unregistered: there is nothing to watch any more."""


class LiveHost:
    """The view of one :class:`WatchedShow`; see the module docstring. Thread-safe."""

    def __init__(self, show: WatchedShow, *, idle_stop_s: float = DEFAULT_IDLE_STOP_S,
                 update_hz: float = 25.0) -> None:
        self.show = show
        self.idle_stop_s = idle_stop_s
        self.update_hz = update_hz
        self._lock = threading.Lock()
        self._view: LiveView | None = None
        self._watchers = 0
        self._ended: tuple[Recording, Report | None] | None = None
        self._idle_timer: threading.Timer | None = None
        self._closed = False
        self._frame_interval_s = 1.0 / update_hz
        self._next_frame_at = 0.0  # time.monotonic() from which the next frame is taken

    # ------------------------------------------------------------------ state
    @property
    def watchers(self) -> int:
        """Watchers attached now."""
        return self._watchers

    @property
    def view(self) -> LiveView | None:
        """The running view, or None while nobody watches."""
        return self._view

    @property
    def ended(self) -> bool:
        return self._ended is not None

    # -------------------------------------------------------------- watchers
    def attach(self) -> int:
        """A watcher arrives: start the view if it is not running; returns the loopback port
        of its viser server. Raises :class:`ShowClosed` after :meth:`close`."""
        with self._lock:
            if self._closed:
                raise ShowClosed(self.show.id)
            self._cancel_idle_timer()
            if self._view is None:
                self._view = self._start_view()
            self._watchers += 1
            return self._view.port

    def detach(self) -> None:
        """A watcher left (one call per :meth:`attach`); the last one arms the idle stop."""
        with self._lock:
            self._watchers = max(self._watchers - 1, 0)
            if self._watchers == 0 and self._view is not None and not self._closed:
                self._cancel_idle_timer()
                timer = threading.Timer(self.idle_stop_s, self._stop_if_idle)
                timer.name = f"showlab-watch-idle-{self.show.id}"
                timer.daemon = True
                self._idle_timer = timer
                timer.start()

    # ------------------------------------------------------------------- end
    def end(self, recording: Recording, report: Report | None = None) -> None:
        """The show is over: from now on its view plays ``recording`` back (scored by
        ``report`` when given), the window of a watcher included."""
        with self._lock:
            self._ended = (recording, report)
            if self._view is not None:
                self.show.unsubscribe(self._on_frame)
                self._view.switch_to_playback(recording, report)

    def close(self) -> None:
        """Stop the view and its server, free the port, leave no thread (idempotent)."""
        with self._lock:
            self._closed = True
            timer = self._cancel_idle_timer()
            self._stop_view()
        if timer is not None and timer is not threading.current_thread():
            timer.join()  # outside the lock: a timer that fired waits for it, then returns

    # -------------------------------------------------------------- internal
    def _on_frame(self, frame: object) -> None:
        """The show's frame listener (on the simulation thread): at most ``update_hz``
        frames per wall second reach the view; the others cost one clock read. A view that
        fails on a frame is logged, never raised into the simulation (the show goes on)."""
        now = time.monotonic()
        view = self._view
        if now < self._next_frame_at or view is None:
            return
        self._next_frame_at = now + self._frame_interval_s
        try:
            view.on_frame(frame)
        except Exception:
            log.exception("the view of session %s failed on a frame", self.show.id)

    def _start_view(self) -> LiveView:
        # Imported here: the course server loads viser (and the viewer) on the first watcher.
        from server.viewer.live import LiveView

        show = self.show
        view = LiveView(show.n_drones, host=LOOPBACK, port=0, params=show.params,
                        geofence=show.geofence, update_hz=self.update_hz,
                        obstacles=show.obstacles)
        if self._ended is not None:
            view.switch_to_playback(*self._ended)
        else:
            self._next_frame_at = 0.0
            show.subscribe(self._on_frame)
        return view

    def _stop_view(self) -> None:
        view, self._view = self._view, None
        if view is None:
            return
        if self._ended is None:
            self.show.unsubscribe(self._on_frame)
        view.close()

    def _stop_if_idle(self) -> None:
        with self._lock:
            if self._watchers == 0 and self._idle_timer is threading.current_thread():
                self._idle_timer = None
                self._stop_view()

    def _cancel_idle_timer(self) -> threading.Timer | None:
        """Disarm the idle stop (with the lock held); a timer that already fired finds it is
        no longer the armed one and does nothing. Returns the timer, for :meth:`close` to
        join."""
        timer, self._idle_timer = self._idle_timer, None
        if timer is not None:
            timer.cancel()
        return timer
