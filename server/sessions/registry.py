"""Every live session of the server, and the recently ended ones.

The in-process API the course server's routes use, and the one a live viewer builds on:

    registry = registry_of(app)                  # one per app
    session = registry.find(session_id, who)     # a session ``who`` may see, else NotFound
    with session.hub.subscribe() as frames:      # frames of the show as it flies
        frame = await frames.next()              # LiveFrame(index, t_s, pos, vel, led, state)

Listeners (``registry.listeners``, e.g. the live 3D view of :mod:`server.watch.sessions`)
hear of each session when it opens (``opened(session)``), once it has ended (``ended(session)``:
its kept files, if any, are written) and when it leaves the recent list (``forgotten(session)``).

Opening checks the limits (:mod:`server.sessions.limits`) under the registry's lock, so
concurrent opens cannot overshoot them. Ended sessions stay listed (newest first, up to
``live_recent_sessions``); a session dropping off that list has its kept files deleted.
"""

from __future__ import annotations

import asyncio
import sys
import threading
from collections import deque
from functools import partial
from pathlib import Path
from typing import Protocol

from sqlalchemy.orm import Session as DbSession
from sqlalchemy.orm import sessionmaker

from client_api.protocol import OpenSession
from server.errors import NotFound
from server.sessions.keep import keep_as_run
from server.sessions.limits import LiveLimits, MessageRate
from server.sessions.people import Principal
from server.sessions.process import worker_context
from server.sessions.session import LiveSession, SessionStatus
from server.sessions.shows import LiveShow

#: Where kept sessions' files go, below the data folder.
SESSIONS_DIR = "sessions"


class SessionListener(Protocol):
    """What a registry tells about its sessions: ``opened`` on the thread that opens the
    session (keep it short); ``ended`` and ``forgotten`` in a worker thread (they may block)."""

    def opened(self, session: LiveSession) -> None: ...

    def ended(self, session: LiveSession) -> None: ...

    def forgotten(self, session: LiveSession) -> None: ...


class SessionRegistry:
    def __init__(self, settings, sessions: sessionmaker[DbSession]) -> None:
        """The registry of a server with ``settings`` and the database ``sessions`` (where
        kept scenario sessions become runs, :mod:`server.sessions.keep`); sets the
        interpreter's thread switch interval to ``settings.live_switch_interval_s``
        (process-wide: the server's other threads and the event loop take turns at the
        interpreter lock that often)."""
        sys.setswitchinterval(settings.live_switch_interval_s)
        self.limits = LiveLimits.from_settings(settings)
        self.folder = Path(settings.data_dir) / SESSIONS_DIR
        self._store = partial(keep_as_run, sessions, Path(settings.data_dir))
        self._lock = threading.Lock()
        self._live: dict[str, LiveSession] = {}
        self._recent: deque[LiveSession] = deque()
        self._recent_max = settings.live_recent_sessions
        self._rates: dict[int, MessageRate] = {}
        #: Told of each session's opening, end and leaving (see the module docstring).
        self.listeners: list[SessionListener] = []

    def open(self, owner: Principal, show: LiveShow, opening: OpenSession) -> LiveSession:
        """A new session of ``owner`` (SessionLimitReached naming the limit if a limit is
        reached). It is live until :meth:`close`."""
        with self._lock:
            self.limits.check_open(self._live.values(), owner.user_id, show.config.n_drones,
                                   show.config.time_limit_s)
            rate = self._rates.get(owner.user_id)
            if rate is None:  # the user's first live session: a bucket for all of them
                rate = self._rates[owner.user_id] = MessageRate.shared(
                    self.limits.max_messages_per_s, worker_context())
            session = LiveSession(owner, show, opening.speed, opening.keep, opening.assignment,
                                  opening.script, opening.source, self.folder, self._store,
                                  rate)
            self._live[session.id] = session
        for listener in self.listeners:
            listener.opened(session)
        return session

    async def close(self, session: LiveSession, status: SessionStatus, reason: str) -> None:
        """End ``session`` (if live) and move it to the recent list. It leaves the live ones
        (and the limits) at once, before its worker process is reaped."""
        dropped = []
        with self._lock:
            if self._live.pop(session.id, None) is not None:
                self._recent.appendleft(session)
                while len(self._recent) > self._recent_max:
                    dropped.append(self._recent.pop())
            if not any(s.owner_id == session.owner_id for s in self._live.values()):
                self._rates.pop(session.owner_id, None)
        await session.end(status, reason)
        await asyncio.to_thread(self._after_end, session, dropped)

    def _after_end(self, session: LiveSession, dropped: list[LiveSession]) -> None:
        """Tell the listeners that ``session`` ended and that ``dropped`` left the recent list,
        and delete what those kept: in a worker thread, since that work blocks (loading a kept
        show for playback, stopping a view's server, removing folders)."""
        for listener in self.listeners:
            listener.ended(session)
        for old in dropped:
            old.delete_files()
            for listener in self.listeners:
                listener.forgotten(old)

    def find(self, session_id: str, who: Principal) -> LiveSession:
        """The session (live or recent) if ``who`` may see it; NotFound otherwise, exactly as
        for an id that does not exist."""
        with self._lock:
            session = self._live.get(session_id) or next(
                (s for s in self._recent if s.id == session_id), None)
        if session is None or not session.visible_to(who):
            raise NotFound(f"no session {session_id}")
        return session

    def visible(self, who: Principal) -> list[LiveSession]:
        """Live sessions then recent ones, newest first, that ``who`` may see."""
        with self._lock:
            live = sorted(self._live.values(), key=lambda s: s.created_at, reverse=True)
            everyone = live + list(self._recent)
        return [s for s in everyone if s.visible_to(who)]

    def live_sessions(self) -> list[LiveSession]:
        with self._lock:
            return list(self._live.values())


_create_lock = threading.Lock()


def registry_of(app) -> SessionRegistry:
    """The app's registry (made on first use from the app's settings)."""
    registry = getattr(app.state, "live_sessions", None)
    if registry is None:
        with _create_lock:
            registry = getattr(app.state, "live_sessions", None)
            if registry is None:
                state = app.state.showlab
                registry = app.state.live_sessions = SessionRegistry(state.settings,
                                                                     state.sessions)
    return registry
