"""The simulator side of a live session, run inside the session's worker process.

:class:`Flight` owns the :class:`server.runner.host.ShowHost` (the grader's host: the same
request handling, the same engine calls in the same order, so the same recording for the same
seed), judges the script's end as the grader does and, when the show finishes with ``keep``,
makes what is kept: a scenario's flight scored by the assignment's rubric (a
:class:`~server.grading.grade.ScenarioRun` the server process stores as a run), or a free
show's recording and report written to its folder. It knows nothing of processes: the
worker loop (:mod:`server.sessions.process`) calls it and sends the results back.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from client_api.protocol import Hello, Reply, ReplyError, ShowInfo
from planner.findings import Outcome, ScriptOutcome
from planner.report import build_report
from server.runner.host import ShowHost
from server.runner.outcome import Verdict, decide
from server.runner.sandbox import Limits

#: How a kept live run was held (a graded run names its sandbox here).
ISOLATION = "a live session: the script ran on the student's machine, the show on the server"


@dataclass(frozen=True)
class FlightPlan:
    """What to fly and how to keep it (picklable: it crosses into the worker process)."""

    config: object                 # server.sim.config.EngineConfig
    script_name: str
    keep: bool
    #: Where a free show's kept files go.
    folder: Path
    #: The loaded assignment and scenario of a scenario session, else None.
    assignment: object | None = None
    scenario: str | None = None


@dataclass(frozen=True)
class Kept:
    """What a finished, kept show left: a scored scenario flight to store as a run
    (``flown``), or the folder of a free show's recording.npz and report.json."""

    flown: object | None = None    # server.grading.grade.ScenarioRun
    folder: Path | None = None


#: A frame for the watchers: show time s, positions, velocities, LEDs, states.
FrameSink = Callable[..., None]


class Flight:
    def __init__(self, plan: FlightPlan, on_frame: FrameSink) -> None:
        """Build the engine; every recorded frame (25 Hz of show time) goes to ``on_frame``
        and becomes :attr:`latest`."""
        self.plan = plan
        leader = None if plan.assignment is None else plan.assignment.spec.leader
        self.host = ShowHost(plan.config, leader)  # an assignment's scripted leader flies too
        self.verdict: Verdict | None = None
        #: The last recorded frame's fields (t_s, pos, vel, led, state), None before the first.
        self.latest: tuple | None = None
        self._started = time.monotonic()
        engine = self.host.engine

        def frame(f) -> None:
            # the recorder's rows stay as recorded; the fleet's velocities change in place
            self.latest = (f.t_s, f.pos, engine.fleet.vel.copy(), f.led, f.state)
            on_frame(*self.latest)

        engine.add_frame_listener(frame)

    def show(self) -> ShowInfo:
        show = Reply.model_validate_json(self.host.handle(Hello().model_dump_json().encode()))
        assert show.show is not None
        return show.show

    def handle(self, body: bytes) -> tuple[bytes, bool, Kept | None]:
        """One request: its reply, whether the show has finished, and what was kept."""
        host = self.host
        reply = host.handle(body)
        if host.ended is not None and self.verdict is None:
            self._judge()
        kept = self._keep() if host.finished and self.plan.keep else None
        return reply, host.finished, kept

    def refusal(self, kind: str, message: str) -> bytes:
        """A reply refusing a request without serving it (``ReplyError(kind, message)``; the
        show time as it is)."""
        return self.host.reply(error=ReplyError(kind=kind, message=message))

    def _judge(self) -> None:
        """The script said how it ended: judge it as the grader does and, if it did not end
        ok, land every drone still flying (the ``auto_land`` event) before the show ends."""
        host, engine = self.host, self.host.engine
        self.verdict = decide(limits=Limits(), timed_out=False, returncode=None,
                              ended=host.ended, violation=None,
                              time_limit_s=engine.config.time_limit_s,
                              time_limit_reached=engine.time_limit_reached)
        if self.verdict.outcome is not Outcome.OK:
            host.finish(land_reason=self.verdict.outcome.value)

    def _keep(self) -> Kept:
        recording = self.host.finish()
        verdict = self.verdict or Verdict(Outcome.OK, "the script finished its show")
        ok = verdict.outcome is Outcome.OK
        plan = self.plan
        recording.meta["script"] = ScriptOutcome(plan.script_name, verdict.outcome,
                                                 None if ok else verdict.message).to_meta()
        if plan.assignment is None:
            plan.folder.mkdir(parents=True, exist_ok=True)
            recording.save(plan.folder / "recording.npz")
            build_report(recording).write(plan.folder / "report.json")
            return Kept(folder=plan.folder)
        from server.grading.grade import ScenarioRun, score_flight

        result, report = score_flight(plan.assignment, plan.scenario, recording,
                                      verdict.outcome, verdict.message,
                                      time.monotonic() - self._started)
        ended = self.host.ended
        return Kept(flown=ScenarioRun(result, report, recording, ISOLATION, stdout="",
                                      stderr=(ended.traceback_text or "") if ended else ""))
