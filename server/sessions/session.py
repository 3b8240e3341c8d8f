"""One live session: a script's show stepped in a worker thread of its own.

The session owns a :class:`server.runner.host.ShowHost` (the grader's host: the same request
handling, the same engine calls in the same order, so the same recording for the same seed)
and a single-thread executor that every request runs in, so the simulator never steps on the
event loop and requests are served strictly in order. The engine paces show time to the wall
clock at the session's speed (``EngineConfig.realtime_factor``) and, at the record rate,
hands each sample to the session's :class:`~server.sessions.frames.FrameHub`.

Ending a session (:meth:`LiveSession.end`) sets a flag the next frame sees: a request still
stepping stops there (:class:`SessionCancelled`), the executor's thread exits and the engine
is released. Only a session that finished with ``keep`` writes files: an assignment
scenario's becomes a run of the owner's (:mod:`server.sessions.keep`, under
``<data_dir>/runs/<id>/``), a free show's recording and report go to
``<data_dir>/sessions/<id>/``.
"""

from __future__ import annotations

import asyncio
import secrets
import shutil
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from enum import StrEnum
from pathlib import Path

from client_api.protocol import Hello, Reply, SessionInfo, ShowInfo
from planner.findings import Outcome, ScriptOutcome
from planner.report import build_report
from server.db.base import utcnow
from server.runner.host import ShowHost
from server.runner.outcome import Verdict, decide
from server.runner.sandbox import Limits
from server.sessions.frames import FrameHub
from server.sessions.people import Principal
from server.sessions.shows import LiveShow

#: Prefix of every session worker thread's name (a test counts them).
THREAD_PREFIX = "showlab-session"
#: How a kept live run was held (a graded run names its sandbox here).
ISOLATION = "a live session: the script ran on the student's machine, the show on the server"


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
                 store: Callable[..., tuple[int, Path]]) -> None:
        """``source``: the script's text (a kept scenario session's submission); ``store``:
        :func:`server.sessions.keep.keep_as_run` bound to the database and data folder."""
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
        self.messages = 0
        #: Kept results (a finished session with ``keep``): file paths, score.
        self.recording_path: Path | None = None
        self.report_path: Path | None = None
        self.score: float | None = None
        self.max_score: float | None = None
        #: The run a kept scenario session became (``GET /api/v1/runs/{id}``), else None.
        self.run_id: int | None = None
        self.script_name, self.source = script_name, source
        self._store = store
        #: How the script ended, judged as the grader judges (once it said so), else None.
        self.verdict: Verdict | None = None
        self.hub = FrameHub()
        self._folder = folder / self.id
        self._cancel = threading.Event()
        self._ended = asyncio.Event()
        self._worker = ThreadPoolExecutor(1, thread_name_prefix=f"{THREAD_PREFIX}-{self.id}")
        self._host: ShowHost | None = None
        self._show_time_s = 0.0

    @property
    def info(self) -> SessionInfo:
        return SessionInfo(id=self.id, speed=self.speed, keep=self.keep,
                           assignment=self.assignment_id, scenario=self.scenario)

    @property
    def live(self) -> bool:
        return self.status in (SessionStatus.STARTING, SessionStatus.LIVE)

    @property
    def time_s(self) -> float:
        """Show time of the last frame, s."""
        return self._show_time_s

    def visible_to(self, who: Principal) -> bool:
        """Its owner, admins and the staff of its courses see (and may end) it."""
        return who.user_id == self.owner_id or who.admin or bool(self.course_ids & who.staff_of)

    # ---------------------------------------------------------------- running
    async def start(self) -> ShowInfo:
        """Build the engine in the worker; the show's description."""
        show = await self._run(self._start)
        self.status = SessionStatus.LIVE
        return show

    async def handle(self, body: bytes) -> tuple[bytes, bool]:
        """Serve one request in the worker: its reply, and whether the show has finished
        (SessionCancelled if the session has ended)."""
        if self._cancel.is_set():
            raise SessionCancelled(self.reason)
        self.messages += 1
        return await self._run(self._handle, body)

    async def ended(self) -> None:
        """Return once the session has ended."""
        await self._ended.wait()

    async def end(self, status: SessionStatus, reason: str) -> None:
        """Stop the worker (a request still stepping stops at its next frame), release the
        engine, close the frames. Idempotent: the first status and reason stay."""
        if self.live:
            self.status, self.reason = status, reason
            self.ended_at = utcnow()
        self._cancel.set()
        self._ended.set()
        self.hub.close()
        await asyncio.to_thread(self._worker.shutdown, True, cancel_futures=True)
        self._host = None

    def delete_files(self) -> None:
        """Remove what the session kept (it left the list of recent sessions)."""
        shutil.rmtree(self._folder, ignore_errors=True)

    # ------------------------------------------------------- in the worker
    async def _run(self, fn, *args):
        return await asyncio.wrap_future(self._worker.submit(fn, *args))

    def _start(self) -> ShowInfo:
        host = ShowHost(self.show.config)
        engine = host.engine

        def on_frame(frame) -> None:
            if self._cancel.is_set():
                raise SessionCancelled(self.reason)
            self._show_time_s = frame.t_s
            self.hub.publish(frame.t_s, frame.pos, engine.fleet.vel, frame.led, frame.state)

        engine.add_frame_listener(on_frame)
        self._host = host
        show = Reply.model_validate_json(host.handle(Hello().model_dump_json().encode())).show
        assert show is not None
        return show

    def _handle(self, body: bytes) -> tuple[bytes, bool]:
        host = self._host
        if host is None or self._cancel.is_set():
            raise SessionCancelled(self.reason)
        reply = host.handle(body)
        if host.ended is not None and self.verdict is None:
            self._judge(host)
        if host.finished and self.keep:
            self._keep(host)
        return reply, host.finished

    def _judge(self, host: ShowHost) -> None:
        """The script said how it ended: judge it as the grader does and, if it did not end
        ok, land every drone still flying (the ``auto_land`` event) before the show ends."""
        engine = host.engine
        self.verdict = decide(limits=Limits(), timed_out=False, returncode=None,
                              ended=host.ended, violation=None,
                              time_limit_s=engine.config.time_limit_s,
                              time_limit_reached=engine.time_limit_reached)
        if self.verdict.outcome is not Outcome.OK:
            host.finish(land_reason=self.verdict.outcome.value)

    def _keep(self, host: ShowHost) -> None:
        """Keep the finished show: a scenario session as a run of the owner's (scored by the
        assignment's rubric, as the grader scores it: :mod:`server.sessions.keep`), a free
        show as a recording and report in the session's folder."""
        recording = host.finish()
        verdict = self.verdict or Verdict(Outcome.OK, "the script finished its show")
        ok = verdict.outcome is Outcome.OK
        recording.meta["script"] = ScriptOutcome(self.script_name, verdict.outcome,
                                                 None if ok else verdict.message).to_meta()
        if self.show.assignment is None:
            self._folder.mkdir(parents=True, exist_ok=True)
            recording.save(self._folder / "recording.npz")
            build_report(recording).write(self._folder / "report.json")
            folder = self._folder
        else:
            folder = self._keep_run(host, recording, verdict)
        self.recording_path = folder / "recording.npz"
        self.report_path = folder / "report.json"

    def _keep_run(self, host: ShowHost, recording, verdict: Verdict) -> Path:
        from server.grading.grade import ScenarioRun, score_flight

        run_s = (utcnow() - self.created_at).total_seconds()
        result, report = score_flight(self.show.assignment, self.show.scenario, recording,
                                      verdict.outcome, verdict.message, run_s)
        ended = host.ended
        flown = ScenarioRun(result, report, recording, ISOLATION, stdout="",
                            stderr=(ended.traceback_text or "") if ended else "")
        assert self.assignment_id is not None
        self.run_id, folder = self._store(session_id=self.id, owner_id=self.owner_id,
                                          assignment_id=self.assignment_id, script=self.source,
                                          started_at=self.created_at, flown=flown)
        self.score, self.max_score = result.points, result.max_points
        return folder
