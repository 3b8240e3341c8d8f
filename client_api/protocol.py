"""The wire: versioned pydantic messages between a student script and a simulator.

Shared by every transport (local, pipe, remote) and implemented by ``server.sim``.
A command carries the drone id and a per-show sequence number ``seq`` assigned by the
ground station; outcomes come back as :class:`CommandStatus`.

:data:`PROTOCOL_VERSION` changes whenever a message changes; both ends send theirs first
(:class:`Hello` / :class:`OpenSession` up, :class:`ShowInfo` down) and a mismatch is refused
with both numbers named.
"""

from __future__ import annotations

from enum import StrEnum
from functools import cached_property
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

#: 2: ``PollRequest`` (a handle's poll no longer reads telemetry) and ``OpenSession``.
#: 3: on-board sensing and velocity control (``SenseRequest``, ``SetVelocityRequest``,
#: ``OnboardRequest``, ``OnboardSetpoints``; ``Reply.reading`` and ``Reply.onboard``).
#: 4: ``SensorReading`` carries its neighbours as flat columns (``neighbour_ids``, ...).
#: 5: ``Reply.changed``, the statuses that changed since the previous reply (clients read
#: their commands' statuses from it instead of sending ``StatusRequest``).
PROTOCOL_VERSION = 5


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


Vec3 = tuple[float, float, float]


class Neighbour(NamedTuple):
    """A drone the sensors see: its id, position and velocity relative to the observer (the
    neighbour's minus the observer's, m and m/s) and the measured range, m. A plain immutable
    record (a tuple), built only when :attr:`SensorReading.neighbours` is read."""

    id: int
    position_m: Vec3
    velocity_mps: Vec3
    distance_m: float


class ObstacleSeen(_Message):
    """The nearest obstacle surface within the sensor radius: its index in the show's
    obstacles, the closest surface point relative to the observer (m), the distance to it (m;
    negative inside)."""

    obstacle: int
    point_m: Vec3
    distance_m: float


class NeighbourArrays(NamedTuple):
    """A reading's neighbours as numpy arrays, row ``k`` one neighbour: ``ids`` (n,) int,
    ``positions_m`` and ``velocities_mps`` (n, 3) relative (theirs minus mine), ``distances_m``
    (n,)."""

    ids: np.ndarray
    positions_m: np.ndarray
    velocities_mps: np.ndarray
    distances_m: np.ndarray


class SensorReading(_Message):
    """What one drone's own sensors saw in their last snapshot (``sampled_at_s``, at most one
    sensor period before the read, ``age_s`` ago), within ``radius_m``.

    The neighbours travel as flat columns (id order): ``neighbour_ids`` (n), the relative
    positions ``neighbour_positions_m`` (3 n: x, y, z of each neighbour in turn, m), the
    relative velocities ``neighbour_velocities_mps`` (3 n, m/s) and the measured ranges
    ``neighbour_distances_m`` (n, m). A reading of many neighbours is then a few lists of
    numbers (no object per neighbour to build, send or collect); :attr:`neighbours` gives
    them as :class:`Neighbour` records, :meth:`arrays` as numpy arrays.
    """

    drone: int
    sampled_at_s: float
    age_s: float
    radius_m: float
    neighbour_ids: list[int]
    neighbour_positions_m: list[float]
    neighbour_velocities_mps: list[float]
    neighbour_distances_m: list[float]
    obstacles: list[ObstacleSeen]

    @model_validator(mode="after")
    def _columns_of_one_length(self) -> SensorReading:
        n = len(self.neighbour_ids)
        lengths = (len(self.neighbour_positions_m), len(self.neighbour_velocities_mps),
                   len(self.neighbour_distances_m))
        if lengths != (3 * n, 3 * n, n):
            raise ValueError(f"a sensor reading of {n} neighbours needs {3 * n} position and "
                             f"velocity numbers and {n} distances, got {lengths[0]}, "
                             f"{lengths[1]} and {lengths[2]}")
        return self

    @cached_property
    def neighbours(self) -> list[Neighbour]:
        """Every drone within the radius as a :class:`Neighbour` (id order; built on the first
        read, then kept)."""
        p, v = self.neighbour_positions_m, self.neighbour_velocities_mps
        return list(map(Neighbour, self.neighbour_ids,
                        zip(p[0::3], p[1::3], p[2::3], strict=True),
                        zip(v[0::3], v[1::3], v[2::3], strict=True), self.neighbour_distances_m))

    def arrays(self) -> NeighbourArrays:
        """The neighbours as numpy arrays (for vectorized control laws)."""
        return NeighbourArrays(np.array(self.neighbour_ids, dtype=np.int64),
                               np.array(self.neighbour_positions_m).reshape(-1, 3),
                               np.array(self.neighbour_velocities_mps).reshape(-1, 3),
                               np.array(self.neighbour_distances_m))


class OnboardState(_Message):
    """What an on-board controller gets: its drone's own state estimate and sensor reading."""

    drone: int
    t_s: float
    position_m: Vec3
    velocity_mps: Vec3
    reading: SensorReading


class OnboardTick(_Message):
    """On-board controllers are due at show time ``t_s``: one state per drone, in id order."""

    t_s: float
    states: list[OnboardState]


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


class PollRequest(_Message):
    """Is command ``seq`` finished? Costs the round trip a telemetry read of its drone costs
    (show time runs to the drone's next report) without taking the script's unread report."""

    type: Literal["poll"] = "poll"
    seq: int


class SenseRequest(_Message):
    """``drone.sense(radius)``: the drone's on-board reading (no show time passes)."""

    type: Literal["sense"] = "sense"
    drone: int
    radius_m: float | None = None


class SetVelocityRequest(_Message):
    """``drone.set_velocity``: stream a velocity setpoint through the link (no reply data)."""

    type: Literal["set_velocity"] = "set_velocity"
    drone: int
    velocity_mps: Vec3
    yaw_rate_radps: float | None = None


class OnboardRequest(_Message):
    """Run (``period_s``) or stop (None) drone ``drone``'s on-board controller. While one runs,
    a blocking request may be answered by a Reply with ``onboard`` (an :class:`OnboardTick`)
    instead of its result; the script answers with :class:`OnboardSetpoints` and the host
    resumes the request, until the request's own Reply comes."""

    type: Literal["onboard"] = "onboard"
    drone: int
    period_s: float | None


class OnboardSetpoints(_Message):
    """The script's answer to an OnboardTick: one velocity (m/s) or None per state, in order;
    applied on board at once, without the link."""

    type: Literal["onboard_setpoints"] = "onboard_setpoints"
    velocities_mps: list[Vec3 | None]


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
    | TelemetryRequest | PollRequest | FinishRequest | ScriptEnded | SenseRequest
    | SetVelocityRequest | OnboardRequest | OnboardSetpoints,
    Field(discriminator="type")]


# ------------------------------------------------------------ the course server's sessions
# ``client_api.transports.remote`` opens ``WS /api/v1/sessions`` and sends one OpenSession;
# the server answers with a Reply carrying ``show`` and ``session``, then serves Requests
# exactly as the grader's host does (one Reply each, in order) until FinishRequest or the
# connection ends.


class OpenSession(_Message):
    """The first message of a live session: what show to fly.

    Either a free show — ``environment`` holds ``SHOWLAB_DRONES``, ``SHOWLAB_SEED``,
    ``SHOWLAB_FIDELITY``, ``SHOWLAB_LOSS``, ``SHOWLAB_LATENCY_MS``, ``SHOWLAB_TIME_LIMIT`` as
    the embedded simulator reads them (the server parses them the same way), ``settings``
    the ``EngineConfig`` fields ``n_drones``, ``seed``, ``fidelity``, ``link`` (a dict of
    ``LinkConfig`` fields), ``time_limit_s``, which win over ``environment`` — or an
    assignment's validation scenario (``assignment`` id and ``scenario`` name: its drones,
    seed, link and limits; ``environment`` and ``settings`` are then refused). ``speed``:
    show seconds per wall second (1 = show speed; 0 = as fast as the server can). ``keep``:
    store the finished show to download (an assignment's scenario as a run of the user's,
    scored by its rubric; a free show with the session). Before
    its FinishRequest the script may send a ScriptEnded (how it ended), as in the sandbox.
    """

    type: Literal["open_session"] = "open_session"
    version: int = PROTOCOL_VERSION
    environment: dict[str, str] = Field(default_factory=dict)
    settings: dict[str, Any] = Field(default_factory=dict)
    assignment: int | None = None
    scenario: str | None = None
    speed: float = Field(default=1.0, ge=0.0)
    keep: bool = False
    #: The script's file name, for the kept recording's ``meta["script"]``.
    script: str = Field(default="script.py", max_length=200)
    #: The script's text: a kept scenario session is stored as a submission of it (a run of
    #: the user's). The server refuses one longer than its submission size limit.
    source: str = ""


class SessionInfo(_Message):
    """The server's session: its id (``GET /api/v1/sessions/{id}``) and its settings."""

    id: str
    speed: float
    keep: bool
    assignment: int | None = None
    scenario: str | None = None


class ShowInfo(_Message):
    version: int = PROTOCOL_VERSION
    n_drones: int
    home_positions_m: list[tuple[float, float, float]]
    #: Drones the show flies itself (an assignment's leader), by id: why a script may not
    #: connect to them (what ``Show.connect`` raises).
    scripted_drones: dict[int, str] = Field(default_factory=dict)


class ReplyError(_Message):
    """A request the host refused or that failed. ``code`` set: the matching DroneError;
    else ``kind`` names the Python exception the embedded simulator would have raised
    (``ValueError``, ``KeyError``), ``limit`` for a course-server limit reached, or
    ``protocol`` for a message the host could not accept."""

    code: ErrorCode | None = None
    kind: str = "protocol"
    message: str


class Reply(_Message):
    """The host's answer; ``time_s`` is show time after the request, the rest per request.

    ``changed`` is the status of every command of the script's whose status changed since the
    previous reply (a status changes only while show time runs), so the script's side keeps
    each command's status current and reading one needs no round trip.
    """

    time_s: float
    changed: tuple[CommandStatus, ...] = ()
    show: ShowInfo | None = None
    status: CommandStatus | None = None
    finished: bool | None = None
    telemetry: Telemetry | None = None
    session: SessionInfo | None = None
    reading: SensorReading | None = None
    onboard: OnboardTick | None = None
    error: ReplyError | None = None
