"""The trusted end of the grader's pipe: the engine, and the only things a script may ask of it.

:class:`ShowHost` owns the show's :class:`~client_api.transports.local.LocalTransport` (so the
engine is driven exactly as on the embedded simulator: same calls, same order, same
recording for the same seed) and answers one request frame at a time. A request is accepted
only if it parses as one of the :data:`client_api.protocol.Request` models (unknown types and
extra fields are refused); nothing else reaches the engine, so a script can change the show
only through its commands, its setpoints and the time it waits.

On-board controllers run in the script's process, so a blocking request must stop at each
on-board tick and ask the script: while a controller is registered, requests are served on a
worker thread, and a tick is answered by a Reply carrying ``onboard`` (an OnboardTick); the
script's next request must be its :class:`~client_api.protocol.OnboardSetpoints`, which the
worker takes to resume the request. The exchange stays strictly one reply per request, in
order, and :meth:`ShowHost.handle` stays bytes in, bytes out (the grader's pump and the course
server's sessions drive it unchanged).
"""

from __future__ import annotations

import queue
import threading

from pydantic import TypeAdapter, ValidationError

from client_api.errors import DroneError, TransportError
from client_api.protocol import (
    FinishRequest,
    Hello,
    OnboardRequest,
    OnboardSetpoints,
    OnboardTick,
    PollRequest,
    Reply,
    ReplyError,
    Request,
    ScriptEnded,
    SenseRequest,
    SetVelocityRequest,
    ShowInfo,
    SleepRequest,
    StatusRequest,
    SubmitRequest,
    TelemetryRequest,
    WaitFinishedRequest,
)
from client_api.transports.local import LocalTransport
from server.runner.leader import LeaderPath, LeaderPilot

_REQUEST = TypeAdapter(Request)


class _ScriptGone(Exception):
    """The script ended (or the host finished) while a request waited at an on-board tick."""


class ShowHost:
    """Serves one script's requests against one engine; finishes the show afterwards."""

    def __init__(self, engine_config, leader: LeaderPath | None = None) -> None:
        self.transport = LocalTransport(engine_config)
        self.engine = self.transport.engine
        #: The script's own account of how it ended (advisory: the sandbox is untrusted).
        self.ended: ScriptEnded | None = None
        #: The script asked to finish the show (a FinishRequest was served).
        self.finished = False
        #: Requests served, and how many of them the host could not accept.
        self.requests = 0
        self.refused = 0
        self.transport.onboard_handler = self._ask_script
        self.engine.track_status_changes()  # every reply carries the statuses that changed
        #: The assignment's scripted leader (None: every drone is the script's).
        self.pilot = None if leader is None else LeaderPilot(leader, self.engine)
        if self.pilot is not None:
            self.transport.onboard_handler = self.pilot.wrap(self._ask_script)
            self.pilot.start()
        # the worker serving a request that stopped at an on-board tick (None: none)
        self._worker: threading.Thread | None = None
        self._to_worker: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
        self._from_worker: queue.SimpleQueue[tuple[str, object]] = queue.SimpleQueue()

    def handle(self, body: bytes) -> bytes:
        """One request frame's body in, its reply's JSON out."""
        self.requests += 1
        if self._worker is not None:  # a request waits at an on-board tick: resume it
            self._to_worker.put(body)
            return self._worker_output()
        if self.engine.controllers.next_s == float("inf"):
            return self._handle_now(body)  # no on-board code: nothing can stop mid-request
        self._worker = threading.Thread(target=self._work, args=(body,), daemon=True,
                                        name="showlab-host-request")
        self._worker.start()
        return self._worker_output()

    def _work(self, body: bytes) -> None:
        try:
            self._from_worker.put(("reply", self._handle_now(body)))
        except _ScriptGone:
            self._from_worker.put(("reply", self.reply()))
        except BaseException as exc:  # noqa: BLE001 - re-raised in the serving thread
            self._from_worker.put(("raise", exc))

    def _worker_output(self) -> bytes:
        kind, value = self._from_worker.get()
        if kind == "tick":
            return value
        self._worker.join()
        self._worker = None
        if kind == "raise":
            raise value
        return value

    def _ask_script(self, tick: OnboardTick) -> list:
        """(On the worker) send ``tick`` as the reply and wait for the script's setpoints."""
        if threading.current_thread() is not self._worker:
            raise _ScriptGone  # no script to ask (the show is finishing)
        self._from_worker.put(("tick", self.reply(onboard=tick)))
        body = self._to_worker.get()
        if body is None:
            raise _ScriptGone
        try:
            answer = _REQUEST.validate_json(body)
        except ValidationError:
            answer = None
        if isinstance(answer, ScriptEnded):  # the script ended inside its on-board code
            self.ended = answer
            raise _ScriptGone
        if not isinstance(answer, OnboardSetpoints):
            self.refused += 1
            raise TransportError(
                "the grader expected the on-board controllers' setpoints (OnboardSetpoints) "
                "for the tick it sent; only client_api's calls reach the simulator")
        return answer.velocities_mps

    def _handle_now(self, body: bytes) -> bytes:
        try:
            request = _REQUEST.validate_json(body)
        except ValidationError as exc:
            self.refused += 1
            first = exc.errors()[0]
            return self.reply(error=ReplyError(message=(
                f"the grader refused a message it does not understand ({first['msg']} at "
                f"{'.'.join(str(p) for p in first['loc']) or 'top level'}); only client_api's "
                "calls reach the simulator")))
        try:
            return self.reply(**self._serve(request))
        except DroneError as exc:
            return self.reply(error=ReplyError(code=exc.code, kind=type(exc).__name__,
                                                message=str(exc)))
        except (ValueError, KeyError) as exc:
            kind = "ValueError" if isinstance(exc, ValueError) else "KeyError"
            return self.reply(error=ReplyError(kind=kind, message=str(exc.args[0]) if exc.args
                                                else kind))

    def finish(self, land_reason: str | None = None):
        """Run the show to its end (every drone idle, or the time limit): the Recording.
        With ``land_reason`` (the script stopped early) every drone still flying lands first.
        A request still waiting at an on-board tick (the script is gone) is ended first."""
        if self._worker is not None:
            self._to_worker.put(None)
            self._worker_output()
        if self.pilot is not None and land_reason is None:
            self.pilot.land()  # the script ended before the leader's path did
        return self.transport.finish(land_reason)

    def _serve(self, request) -> dict:
        t = self.transport
        if self.pilot is not None:
            self.pilot.refuse(request)
        match request:
            case SubmitRequest(command=command):
                return {"status": t.submit(command)}
            case StatusRequest(seq=seq):
                return {"status": t.status(seq)}
            case WaitFinishedRequest(seqs=seqs, timeout_s=timeout_s):
                return {"finished": t.wait_finished(seqs, timeout_s)}
            case SleepRequest(seconds=seconds):
                t.sleep(seconds)
                return {}
            case TelemetryRequest(drone=drone):
                return {"telemetry": t.telemetry(drone)}
            case PollRequest(seq=seq):
                return {"status": t.poll(seq)}
            case Hello():
                scripted = {} if self.pilot is None else {self.pilot.path.drone:
                                                          self.pilot.refusal()}
                return {"show": ShowInfo(n_drones=t.n_drones,
                                         home_positions_m=t.home_positions.tolist(),
                                         scripted_drones=scripted)}
            case FinishRequest():
                t.finish()
                self.finished = True
                return {}
            case ScriptEnded():
                self.ended = request
                return {}
            case SenseRequest(drone=drone, radius_m=radius_m):
                return {"reading": t.sense(drone, radius_m)}
            case SetVelocityRequest(drone=drone, velocity_mps=velocity, yaw_rate_radps=yaw):
                if yaw not in (None, 0.0):
                    raise ValueError("set_velocity: these vehicles hold a fixed heading; "
                                     "leave yaw_rate out (or 0)")
                t.set_velocity(drone, velocity)
                return {}
            case OnboardRequest(drone=drone, period_s=period_s):
                t.set_onboard(drone, period_s)
                return {}
            case OnboardSetpoints():
                raise ValueError("on-board setpoints came with no on-board tick to answer")
        raise AssertionError(f"unhandled request {request!r}")  # the union is exhaustive

    def reply(self, **fields) -> bytes:
        """A reply's JSON with ``fields`` at the show's current time, carrying the statuses of
        the script's commands that changed since the previous reply (not the leader's: the
        script did not send those)."""
        changed = self.engine.status_changes()
        if self.pilot is not None:
            changed = [s for s in changed if s.drone != self.pilot.path.drone]
        reply = Reply(time_s=self.engine.time_s, changed=changed, **fields)
        return reply.model_dump_json().encode()
