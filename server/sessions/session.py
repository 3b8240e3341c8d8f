"""One live session: a script's show stepped in a worker process of its own.

The session's simulator (:class:`server.sessions.flight.Flight`: the grader's
:class:`~server.runner.host.ShowHost`, so the same recording for the same seed) runs in a
process of its own (:class:`server.sessions.process.ShowProcess`), so the simulator never
steps on the event loop nor holds the server's interpreter lock. Once the show is built, the
script's socket is handed to that process (:meth:`LiveSession.fly`), which serves the
requests strictly in order, one at a time, until the conversation ends. The engine paces show
time to the wall clock at the session's speed (``EngineConfig.realtime_factor``) and, at the
record rate while anyone watches (the hub's ``on_watching``), sends each sample back over the
pipe to the session's :class:`~server.sessions.frames.FrameHub`.

Ending a session (:meth:`LiveSession.end`) kills its process (a request still stepping stops
at once, :class:`SessionCancelled`) and reaps it. Only a session
that finished with ``keep`` keeps anything: an assignment scenario's flight becomes a run of
the owner's (:mod:`server.sessions.keep`, under ``<data_dir>/runs/<id>/``), a free show's
recording and report go to ``<data_dir>/sessions/<id>/``.
"""

from __future__ import annotations

import asyncio
import secrets
import shutil
from collections.abc import Callable
from datetime import datetime
from enum import StrEnum
from pathlib import Path

from client_api.protocol import SessionInfo, ShowInfo
from server.db.base import utcnow
from server.sessions.conversation import Rules
from server.sessions.flight import FlightPlan, Kept
from server.sessions.frames import FrameHub
from server.sessions.limits import MessageRate
from server.sessions.people import Principal
from server.sessions.process import ShowProcess, WorkerLost
from server.sessions.shows import LiveShow
from server.sessions.socket_handoff import HandedSocket


class SessionCancelled(Exception):
    """The session ended while its worker was stepping the show."""


class SessionStatus(StrEnum):
    STARTING = "starting"
    LIVE = "live"
    FINISHED = "finished"          # the script finished its show
    DISCONNECTED = "disconnected"  # the connection dropped before the script finished
    IDLE = "idle"                  # the script sent nothing for the idle timeout
    ENDED = "ended"                # ended through the API (DELETE) or by the server stopping
    FAILED = "failed"              # the server could not run it


class LiveSession:
    """A show, its owner, its worker and its frames."""

    def __init__(self, owner: Principal, show: LiveShow, speed: float, keep: bool,
                 assignment_id: int | None, script_name: str, source: str, folder: Path,
                 store: Callable[..., tuple[int, Path]], rate: MessageRate) -> None:
        """``source``: the script's text (a kept scenario session's submission); ``store``:
        :func:`server.sessions.keep.keep_as_run` bound to the database and data folder;
        ``rate``: the owner's message bucket, shared by their sessions' processes."""
        self.id = secrets.token_urlsafe(9)
        self.owner_id = owner.user_id
        self.owner_name = owner.username
        #: The courses whose staff see the session.
        self.course_ids = (frozenset({show.course_id}) if show.course_id is not None
                           else owner.member_of)
        self.show = show
        self.n_drones = show.config.n_drones
        self.speed, self.keep = speed, keep
        self.assignment_id, self.scenario = assignment_id, show.scenario
        self.created_at: datetime = utcnow()
        self.ended_at: datetime | None = None
        self.status = SessionStatus.STARTING
        self.reason = ""
        self._messages = 0
        self._rate = rate
        #: Kept results (a finished session with ``keep``): file paths, score.
        self.recording_path: Path | None = None
        self.report_path: Path | None = None
        self.score: float | None = None
        self.max_score: float | None = None
        #: The run a kept scenario session became (``GET /api/v1/runs/{id}``), else None.
        self.run_id: int | None = None
        self.script_name, self.source = script_name, source
        self._store = store
        self.hub = FrameHub(on_watching=self._watching)
        self._folder = folder / self.id
        self._ended = asyncio.Event()
        #: The worker process (None before start and once ended and reaped).
        self.process: ShowProcess | None = None
        self._process_to_reap: ShowProcess | None = None
        self._show_time_s = 0.0

    @property
    def info(self) -> SessionInfo:
        return SessionInfo(id=self.id, speed=self.speed, keep=self.keep,
                           assignment=self.assignment_id, scenario=self.scenario)

    @property
    def live(self) -> bool:
        return self.status in (SessionStatus.STARTING, SessionStatus.LIVE)

    @property
    def messages(self) -> int:
        """Messages the script has sent since its OpenSession (kept once ended)."""
        process = self.process
        return self._messages if process is None else process.messages

    @property
    def time_s(self) -> float:
        """Show time of the last recorded frame, s (watched or not; kept once ended)."""
        process = self.process
        return self._show_time_s if process is None else process.time_s

    def visible_to(self, who: Principal) -> bool:
        """Its owner, admins and the staff of its courses see (and may end) it."""
        return who.user_id == self.owner_id or who.admin or bool(self.course_ids & who.staff_of)

    # ---------------------------------------------------------------- running
    async def start(self) -> ShowInfo:
        """Start the worker process and build the engine there; the show's description."""
        show = self.show
        plan = FlightPlan(show.config, self.script_name, self.keep, self._folder,
                          show.assignment, show.scenario)
        # starting a process waits for the forkserver to fork it (and, the first time, to
        # preload the simulator: seconds): off the event loop, which serves every session
        process = await asyncio.to_thread(ShowProcess, self.id, plan, self._on_frame,
                                          self._rate)
        if self._ended.is_set():  # ended while its process started
            await asyncio.to_thread(process.close)
            raise SessionCancelled(self.reason)
        self.process = self._process_to_reap = process
        if self.hub.watching:  # a watcher came while the process started
            process.watch(True)
        try:
            info = await process.attach()
        except WorkerLost:
            if self._ended.is_set():  # ended while its engine was built
                raise SessionCancelled(self.reason) from None
            raise
        self.status = SessionStatus.LIVE
        return info

    async def fly(self, handed: HandedSocket, idle_timeout_s: float
                  ) -> tuple[SessionStatus, str, bytes | None]:
        """Hand the script's socket to the worker, which serves its requests until the
        conversation ends; how it ended, and the finishing request's reply (None unless the
        show finished), once what the show kept is stored. SessionCancelled if the session was
        ended meanwhile (its worker killed), WorkerLost if its process died."""
        process = self.process
        if process is None or self._ended.is_set():
            raise SessionCancelled(self.reason)
        rules = Rules(idle_timeout_s, handed.max_size, handed.ping_interval_s,
                      handed.ping_timeout_s)
        try:
            end = await process.converse(handed.fd, handed.unparsed, rules)
        except WorkerLost:
            if self._ended.is_set():
                raise SessionCancelled(self.reason) from None
            raise
        if end.kept is not None:
            await asyncio.to_thread(self._keep, end.kept)
        return SessionStatus(end.status), end.reason, end.reply

    async def end(self, status: SessionStatus, reason: str) -> None:
        """Stop the worker process (a request still stepping stops at once) and reap it,
        close the frames. Idempotent: the first status and reason stay."""
        if self.live:
            self.status, self.reason = status, reason
            self.ended_at = utcnow()
        self._ended.set()
        self.hub.close()
        process, self._process_to_reap = self._process_to_reap, None
        if process is not None:
            process.detach()
            await asyncio.to_thread(process.close)
            self._show_time_s, self._messages = process.time_s, process.messages
            self.process = None

    def delete_files(self) -> None:
        """Remove what the session kept in its own folder (it left the list of recent
        sessions; a kept run stays)."""
        shutil.rmtree(self._folder, ignore_errors=True)

    # ------------------------------------------------------------ the worker's
    def _on_frame(self, t_s: float, pos, vel, led, state) -> None:
        """A frame from the worker (on the event loop; only while someone watches)."""
        self.hub.publish(t_s, pos, vel, led, state)

    def _watching(self, watched: bool) -> None:
        """The hub's first watcher came (True) or its last one went (False)."""
        process = self.process
        if process is not None:
            process.watch(watched)

    def _keep(self, kept: Kept) -> None:
        """Store what the finished show kept: a scenario's scored flight as a run of the
        owner's, or the free show's folder."""
        if kept.flown is not None:
            assert self.assignment_id is not None
            self.run_id, folder = self._store(session_id=self.id, owner_id=self.owner_id,
                                              assignment_id=self.assignment_id,
                                              script=self.source, started_at=self.created_at,
                                              flown=kept.flown)
            self.score = kept.flown.result.points
            self.max_score = kept.flown.result.max_points
        else:
            assert kept.folder is not None
            folder = kept.folder
        self.recording_path = folder / "recording.npz"
        self.report_path = folder / "report.json"
