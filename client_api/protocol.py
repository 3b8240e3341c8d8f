"""The wire: versioned pydantic messages between a student script and a simulator.

Shared by every transport (local, pipe, websocket) and implemented by ``server.sim``.
A command carries the drone id and a per-show sequence number ``seq`` assigned by the
ground station; outcomes come back as :class:`CommandStatus`.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

PROTOCOL_VERSION = 1


class _Message(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Takeoff(_Message):
    type: Literal["takeoff"] = "takeoff"
    drone: int
    altitude_m: float


class Goto(_Message):
    type: Literal["goto"] = "goto"
    drone: int
    x_m: float
    y_m: float
    z_m: float
    speed_mps: float


class Land(_Message):
    type: Literal["land"] = "land"
    drone: int


class SetLed(_Message):
    type: Literal["set_led"] = "set_led"
    drone: int
    r: int
    g: int
    b: int
    effect: str = "solid"
    period_s: float = 1.0


Command = Annotated[Takeoff | Goto | Land | SetLed, Field(discriminator="type")]

#: Commands that move the drone (they block by default); set_led is instant once delivered.
MOVEMENT_COMMANDS = ("takeoff", "goto", "land")


class Phase(StrEnum):
    """Where a command is: queued at the ground station, on the drone, finished or failed."""

    QUEUED = "queued"
    DELIVERED = "delivered"
    DONE = "done"
    FAILED = "failed"


class ErrorCode(StrEnum):
    """Machine-readable reasons a command is refused or fails; each maps to a DroneError."""

    BAD_DRONE_ID = "bad_drone_id"
    NOT_FLYING = "not_flying"
    ALREADY_FLYING = "already_flying"
    INVALID_VALUE = "invalid_value"
    GEOFENCE = "geofence"
    SPEED_LIMIT = "speed_limit"
    CRASHED = "crashed"
    LINK_LOST = "link_lost"
    TIME_LIMIT = "time_limit"
    FAILSAFE = "failsafe"


class CommandError(_Message):
    code: ErrorCode
    message: str


class CommandStatus(_Message):
    seq: int
    drone: int
    phase: Phase
    error: CommandError | None = None
    delivered_at_s: float | None = None
    done_at_s: float | None = None


class Telemetry(_Message):
    """What the ground station last heard from one drone over the link.

    ``age_s`` is how old that report is in show time: as stale as the TDMA frame makes it.
    """

    drone: int
    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    battery_pct: float
    state: str
    sampled_at_s: float
    age_s: float

    def __getattr__(self, name: str):
        """An unknown attribute: the error names the fields there are (and Python adds its
        ``Did you mean`` from ``name``/``obj``)."""
        if name.startswith("_"):
            return super().__getattr__(name)  # pydantic's private attributes
        raise AttributeError(
            f"'Telemetry' object has no attribute {name!r}; it has "
            f"{', '.join(type(self).model_fields)}", name=name, obj=self)


# ------------------------------------------------------------------ the grader's pipe
# A sandboxed script (``client_api.transports.pipe``) asks, the trusted host
# (``server.runner.host``) answers: strictly one reply per request, in order.


class Hello(_Message):
    """First request: which show is this? Answered with a :class:`ShowInfo`."""

    type: Literal["hello"] = "hello"
    version: int = PROTOCOL_VERSION


class SubmitRequest(_Message):
    type: Literal["submit"] = "submit"
    command: Command


class StatusRequest(_Message):
    type: Literal["status"] = "status"
    seq: int


class WaitFinishedRequest(_Message):
    type: Literal["wait_finished"] = "wait_finished"
    seqs: list[int]
    timeout_s: float | None = None


class SleepRequest(_Message):
    type: Literal["sleep"] = "sleep"
    seconds: float


class TelemetryRequest(_Message):
    type: Literal["telemetry"] = "telemetry"
    drone: int


class FinishRequest(_Message):
    type: Literal["finish"] = "finish"


class ScriptEnded(_Message):
    """Last request, from the sandbox's bootstrap: how the script ended, in its own words.

    Advisory only (the sandbox is untrusted): it supplies the student's traceback; the host
    decides the outcome from what it saw itself.
    """

    type: Literal["script_ended"] = "script_ended"
    ok: bool
    error_type: str | None = None
    message: str | None = None
    traceback_text: str | None = None


Request = Annotated[
    Hello | SubmitRequest | StatusRequest | WaitFinishedRequest | SleepRequest
    | TelemetryRequest | FinishRequest | ScriptEnded,
    Field(discriminator="type")]


class ShowInfo(_Message):
    version: int = PROTOCOL_VERSION
    n_drones: int
    home_positions_m: list[tuple[float, float, float]]


class ReplyError(_Message):
    """A request the host refused or that failed. ``code`` set: the matching DroneError;
    else ``kind`` names the Python exception the embedded simulator would have raised
    (``ValueError``, ``KeyError``) or ``protocol`` for a message the host could not accept."""

    code: ErrorCode | None = None
    kind: str = "protocol"
    message: str


class Reply(_Message):
    """The host's answer; ``time_s`` is show time after the request, the rest per request."""

    time_s: float
    show: ShowInfo | None = None
    status: CommandStatus | None = None
    finished: bool | None = None
    telemetry: Telemetry | None = None
    error: ReplyError | None = None
