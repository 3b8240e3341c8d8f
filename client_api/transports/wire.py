"""The transports that send every call as one wire ``Request`` and block for its ``Reply``.

The grader's pipe and the course server's WebSocket differ only in how a message's bytes
travel; :class:`RequestTransport` maps each :class:`~client_api.transports.base.Transport`
call to its request and each refusal in a reply back to the exception the embedded simulator
would have raised, so a script behaves the same on all of them.

Every reply carries the statuses that changed while the host served the request, so the
transport keeps the status of each command the script submitted and answers
:meth:`~RequestTransport.status` without a round trip: a polling loop's ``handle.done()``
costs the one request that lets show time run (its ``poll``), not two.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from types import MappingProxyType

import numpy as np

from client_api.errors import SessionLimitError, TransportError, error_from_wire
from client_api.protocol import (
    Command,
    CommandError,
    CommandStatus,
    FinishRequest,
    OnboardRequest,
    OnboardSetpoints,
    PollRequest,
    Reply,
    ReplyError,
    ScriptEnded,
    SenseRequest,
    SensorReading,
    SetVelocityRequest,
    ShowInfo,
    SleepRequest,
    StatusRequest,
    SubmitRequest,
    Telemetry,
    TelemetryRequest,
    WaitFinishedRequest,
)
from client_api.transports.base import Transport


class RequestTransport(Transport):
    """A transport whose show lives elsewhere: subclasses move one request's bytes and its
    reply's (:meth:`_exchange`); show time is the last reply's ``time_s``."""

    def __init__(self) -> None:
        self._time_s = 0.0
        self.n_drones = 0
        self._home = np.zeros((0, 3))
        # seq -> the command's status as of the last reply (every command this script sent)
        self._statuses: dict[int, CommandStatus] = {}

    def _describe(self, info: ShowInfo | None) -> None:
        """Take the show's size and home grid from the first reply."""
        if info is None:
            raise TransportError("the simulator did not describe the show in its first reply")
        self.n_drones = info.n_drones
        self._home = np.array(info.home_positions_m, dtype=np.float64).reshape(-1, 3)
        self.scripted_drones = MappingProxyType(dict(info.scripted_drones))

    @abstractmethod
    def _exchange(self, body: bytes) -> bytes:
        """Send one request's JSON, return its reply's JSON (TransportError if the link
        broke)."""

    # ------------------------------------------------------------ the interface
    @property
    def time_s(self) -> float:
        return self._time_s

    @property
    def home_positions(self) -> np.ndarray:
        return self._home.copy()

    def submit(self, command: Command) -> CommandStatus:
        status = self._call(SubmitRequest(command=command)).status
        self._statuses[status.seq] = status
        return status

    def status(self, seq: int) -> CommandStatus:
        """The status the last reply left (a command of this script's), else the host's."""
        known = self._statuses.get(seq)
        return known if known is not None else self._call(StatusRequest(seq=seq)).status

    def poll(self, seq: int) -> CommandStatus:
        return self._call(PollRequest(seq=seq)).status

    def wait_finished(self, seqs: Sequence[int], timeout_s: float | None) -> bool:
        return bool(self._call(WaitFinishedRequest(seqs=list(seqs), timeout_s=timeout_s)).finished)

    def sleep(self, seconds: float) -> None:
        self._call(SleepRequest(seconds=seconds))

    def telemetry(self, drone: int) -> Telemetry:
        return self._call(TelemetryRequest(drone=drone)).telemetry

    def sense(self, drone: int, radius_m: float | None) -> SensorReading:
        return self._call(SenseRequest(drone=drone, radius_m=radius_m)).reading

    def set_velocity(self, drone: int, velocity_mps: tuple[float, float, float]) -> None:
        self._call(SetVelocityRequest(drone=drone, velocity_mps=velocity_mps))

    def set_onboard(self, drone: int, period_s: float | None) -> None:
        self._call(OnboardRequest(drone=drone, period_s=period_s))

    def finish(self, land_reason: str | None = None):
        """End the show; the recording stays with the simulator's host, so this returns None.
        ``land_reason`` is not sent: the host lands the drones by the outcome it sees."""
        self._call(FinishRequest())
        return None

    def report_end(self, ended: ScriptEnded) -> None:
        """Tell the host how the script ended, in the script's own words (advisory: the host
        decides from what it sees; the grader's host may stop here)."""
        self._call(ended)

    # --------------------------------------------------------------- the wire
    def _call(self, request) -> Reply:
        """Send one request, block for its reply, raise the error it carries.

        While the host runs the request it may stop at on-board ticks: each such reply carries
        an ``onboard`` tick, answered with the script's :class:`OnboardSetpoints`, until the
        request's own reply comes."""
        reply = self._round_trip(request)
        while reply.onboard is not None:
            handler = self.onboard_handler
            velocities = ([None] * len(reply.onboard.states) if handler is None
                          else handler(reply.onboard))
            reply = self._round_trip(OnboardSetpoints(velocities_mps=velocities))
        if reply.error is not None:
            raise reply_exception(reply.error)
        return reply

    def _round_trip(self, request) -> Reply:
        reply = Reply.model_validate_json(self._exchange(request.model_dump_json().encode()))
        self._time_s = reply.time_s
        for status in reply.changed:
            self._statuses[status.seq] = status
        return reply


_KINDS: dict[str, type[Exception]] = {"ValueError": ValueError, "KeyError": KeyError,
                                      "limit": SessionLimitError}


def reply_exception(error: ReplyError) -> Exception:
    """The exception the embedded simulator would have raised for this refusal (a course
    server's limit: :class:`SessionLimitError`; anything else: :class:`TransportError`)."""
    if error.code is not None:
        return error_from_wire(CommandError(code=error.code, message=error.message))
    return _KINDS.get(error.kind, TransportError)(error.message)
