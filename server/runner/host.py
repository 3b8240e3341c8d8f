"""The trusted end of the grader's pipe: the engine, and the only things a script may ask of it.

:class:`ShowHost` owns the show's :class:`~client_api.transports.local.LocalTransport` (so the
engine is driven exactly as on the embedded simulator: same calls, same order, same
recording for the same seed) and answers one request frame at a time. A request is accepted
only if it parses as one of the :data:`client_api.protocol.Request` models (unknown types and
extra fields are refused); nothing else reaches the engine, so a script can change the show
only through its commands and the time it waits.
"""

from __future__ import annotations

from pydantic import TypeAdapter, ValidationError

from client_api.errors import DroneError
from client_api.protocol import (
    FinishRequest,
    Hello,
    PollRequest,
    Reply,
    ReplyError,
    Request,
    ScriptEnded,
    ShowInfo,
    SleepRequest,
    StatusRequest,
    SubmitRequest,
    TelemetryRequest,
    WaitFinishedRequest,
)
from client_api.transports.local import LocalTransport

_REQUEST = TypeAdapter(Request)


class ShowHost:
    """Serves one script's requests against one engine; finishes the show afterwards."""

    def __init__(self, engine_config) -> None:
        self.transport = LocalTransport(engine_config)
        self.engine = self.transport.engine
        #: The script's own account of how it ended (advisory: the sandbox is untrusted).
        self.ended: ScriptEnded | None = None
        #: The script asked to finish the show (a FinishRequest was served).
        self.finished = False
        #: Requests served, and how many of them the host could not accept.
        self.requests = 0
        self.refused = 0

    def handle(self, body: bytes) -> bytes:
        """One request frame's body in, its reply's JSON out."""
        self.requests += 1
        try:
            request = _REQUEST.validate_json(body)
        except ValidationError as exc:
            self.refused += 1
            first = exc.errors()[0]
            return self._reply(error=ReplyError(message=(
                f"the grader refused a message it does not understand ({first['msg']} at "
                f"{'.'.join(str(p) for p in first['loc']) or 'top level'}); only client_api's "
                "calls reach the simulator")))
        try:
            return self._reply(**self._serve(request))
        except DroneError as exc:
            return self._reply(error=ReplyError(code=exc.code, kind=type(exc).__name__,
                                                message=str(exc)))
        except (ValueError, KeyError) as exc:
            kind = "ValueError" if isinstance(exc, ValueError) else "KeyError"
            return self._reply(error=ReplyError(kind=kind, message=str(exc.args[0]) if exc.args
                                                else kind))

    def finish(self, land_reason: str | None = None):
        """Run the show to its end (every drone idle, or the time limit): the Recording.
        With ``land_reason`` (the script stopped early) every drone still flying lands first."""
        return self.transport.finish(land_reason)

    def _serve(self, request) -> dict:
        t = self.transport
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
                return {"show": ShowInfo(n_drones=t.n_drones,
                                         home_positions_m=t.home_positions.tolist())}
            case FinishRequest():
                t.finish()
                self.finished = True
                return {}
            case ScriptEnded():
                self.ended = request
                return {}
        raise AssertionError(f"unhandled request {request!r}")  # the union is exhaustive

    def _reply(self, **fields) -> bytes:
        return Reply(time_s=self.engine.time_s, **fields).model_dump_json().encode()
