"""The ground station: it checks each command, queues it per drone, and tracks its outcome.

Validation happens at :meth:`GroundStation.submit` against the drone's *planned* state: where
it will be, and whether it will be airborne, once every command accepted before has run. A
refused command comes back ``FAILED`` with an :class:`ErrorCode` and a message saying the
value, the limit and what to do; nothing else changes.

An accepted command waits in its drone's queue. The link (:mod:`server.sim.link`) asks for
the head of the queue in the drone's slot; the command is resent every slot until telemetry
acknowledges it, at most ``1 + max_retries`` times, after which it fails with ``LINK_LOST``
(and so do the commands queued behind it, which were planned on top of it). Acknowledged
movement commands are ``DELIVERED`` until the drone's telemetry reports them completed
(``DONE``); ``set_led`` is ``DONE`` once acknowledged (it takes effect on delivery).

A host serving a script in another process can ask for the statuses that changed
(:meth:`GroundStation.track_changes`, then :meth:`GroundStation.take_changes` with each
reply), so the script's side keeps every status current without asking for each one.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from client_api.protocol import (
    Command,
    CommandError,
    CommandStatus,
    ErrorCode,
    Goto,
    Land,
    Phase,
    SetLed,
    Takeoff,
)
from planner.leds import EFFECTS as LED_EFFECTS
from planner.limits import DroneLimits, Geofence
from planner.recording import Event, EventKind
from server.sim.link import CommandPacket, TdmaLink

_NO_SEQ = int(np.iinfo(np.int64).max)  # the head seq of an empty queue


class Refused(Exception):
    """A command the ground station will not send (carries the code and the message)."""

    def __init__(self, code: ErrorCode, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


@dataclass
class CommandRecord:
    """One accepted command and what has happened to it so far.

    ``phase`` is always current (:meth:`delivered`, :meth:`done`, :meth:`failed` move it on); the
    :class:`CommandStatus` (an immutable message) is rebuilt from the changes only when someone
    asks for it (:meth:`current_status`), not at every step of the command's life.
    """

    seq: int
    command: Command
    submitted_s: float
    status: CommandStatus  # as last built; ``_changes`` are still to be applied to it
    attempts: int = 0
    packets: list[CommandPacket] = field(default_factory=list)
    phase: Phase = Phase.QUEUED
    _changes: dict[str, object] = field(default_factory=dict)
    kind: str = field(init=False)  # the command's ``type``, read many times in its life

    def __post_init__(self) -> None:
        self.kind = self.command.type

    def delivered(self, done_at_s: float | None = None) -> None:
        """The drone has it (acknowledged); ``done_at_s`` when that also finishes it."""
        changes = self._changes
        changes["delivered_at_s"] = self.delivered_at_s()
        if done_at_s is None:
            self.phase = changes["phase"] = Phase.DELIVERED
        else:
            self.done(done_at_s)

    def done(self, t_s: float) -> None:
        self.phase = self._changes["phase"] = Phase.DONE
        self._changes["done_at_s"] = t_s

    def failed(self, error: CommandError) -> None:
        self.phase = self._changes["phase"] = Phase.FAILED
        self._changes["error"] = error

    def current_status(self) -> CommandStatus:
        if self._changes:
            self.status = self.status.model_copy(update=self._changes)
            self._changes = {}
        return self.status

    @property
    def drone(self) -> int:
        return self.command.drone

    def delivered_at_s(self) -> float | None:
        """When the first copy reached the drone (None if none has yet). Packets are kept in
        the order they were sent, one slot of the drone apart, so they arrive in that order."""
        for packet in self.packets:
            if not packet.lost:
                return packet.arrive_s
        return None


@dataclass
class PlannedState:
    """Per-drone state after all accepted commands: airborne (N,) bool and position (N,3) m."""

    airborne: np.ndarray
    pos: np.ndarray

    def copy(self) -> PlannedState:
        return PlannedState(self.airborne.copy(), self.pos.copy())

    def apply(self, command: Command) -> None:
        """Move drone ``command.drone``'s plan past ``command`` (which was validated)."""
        d = command.drone
        if isinstance(command, Takeoff):
            self.airborne[d] = True
            self.pos[d, 2] = command.altitude_m
        elif isinstance(command, Goto):
            self.pos[d] = (command.x_m, command.y_m, command.z_m)
        elif isinstance(command, Land):
            self.airborne[d] = False
            self.pos[d, 2] = 0.0


class GroundStation:
    """Validation, per-drone command queues and the status of every command of the show.

    ``crashed`` and ``failsafe`` are the engine's live (N,) bool arrays; ``events`` its event
    list, to which the station appends command events.
    """

    def __init__(self, n: int, home: np.ndarray, limits: DroneLimits, geofence: Geofence,
                 link: TdmaLink, crashed: np.ndarray, failsafe: np.ndarray,
                 events: list[Event]) -> None:
        self.n = n
        self.limits = limits
        self.geofence = geofence
        self.link = link
        self.max_attempts = 1 + link.config.max_retries
        self._crashed = crashed
        self._failsafe = failsafe
        self._events = events
        self.closed_reason: str | None = None  # set when the show stops taking commands
        self.planned = PlannedState(np.zeros(n, dtype=bool), home.astype(np.float64).copy())
        self._acked_plan = self.planned.copy()
        self._statuses: list[CommandStatus | CommandRecord] = []  # by seq; records if accepted
        self._queues: dict[int, deque[CommandRecord]] = {}
        self._running: dict[int, deque[CommandRecord]] = {}
        #: (N,) bool: the drone has a queued command waiting for its slot
        self.ready = np.zeros(n, dtype=bool)
        self._head_seq = np.full(n, _NO_SEQ, dtype=np.int64)
        self._done_seq = np.full(n, -1, dtype=np.int64)
        # records whose phase moved since the last take_changes (None: nobody is tracking)
        self._moved: list[CommandRecord] | None = None

    # ----------------------------------------------------------------- queries
    def status(self, seq: int) -> CommandStatus:
        if not 0 <= seq < len(self._statuses):
            raise KeyError(f"no command with seq {seq}: this show has issued "
                           f"{len(self._statuses)} (seq 0..{len(self._statuses) - 1})")
        entry = self._statuses[seq]
        return entry if isinstance(entry, CommandStatus) else entry.current_status()

    def track_changes(self) -> None:
        """From now on, remember every command whose status changes (for take_changes)."""
        self._moved = []

    def take_changes(self) -> list[CommandStatus]:
        """The current status of every command whose status changed since the last call (or
        since :meth:`track_changes`), each once, in the order they first changed. A status
        changes only while show time runs (acknowledged, done, failed), never at submit."""
        moved = self._moved
        if not moved:
            return []
        self._moved = []
        return [record.current_status() for record in {r.seq: r for r in moved}.values()]

    def _moved_on(self, record: CommandRecord) -> None:
        if self._moved is not None:
            self._moved.append(record)

    @property
    def has_queued(self) -> bool:
        """Some drone has a command waiting for its slot."""
        return bool(self._queues)

    def busy(self) -> bool:
        """Some command is still queued here or running on a drone."""
        return bool(self._queues) or bool(self._running)

    # ------------------------------------------------------------------ submit
    def submit(self, command: Command, t_s: float) -> CommandStatus:
        """Check ``command``; queue it (``QUEUED``) or refuse it (``FAILED``, nothing changed)."""
        seq = len(self._statuses)
        drone = command.drone if isinstance(command.drone, int) else -1
        try:
            self._validate(command)
        except Refused as refusal:
            status = CommandStatus(seq=seq, drone=drone, phase=Phase.FAILED,
                                   error=CommandError(code=refusal.code, message=refusal.message))
            self._statuses.append(status)
            return status
        status = CommandStatus(seq=seq, drone=drone, phase=Phase.QUEUED)
        record = CommandRecord(seq, command, t_s, status)
        self._statuses.append(record)
        self.planned.apply(command)
        queue = self._queues.setdefault(drone, deque())
        queue.append(record)
        if len(queue) == 1:
            self._set_head(drone)
        return status

    def _validate(self, cmd: Command) -> None:
        d = cmd.drone
        if not (isinstance(d, int) and 0 <= d < self.n):
            raise Refused(ErrorCode.BAD_DRONE_ID,
                          f"drone {d!r} does not exist: this show has {self.n} drones, "
                          f"ids 0..{self.n - 1}")
        if self._crashed[d]:
            raise Refused(ErrorCode.CRASHED, f"drone {d} has crashed and cannot take commands; "
                          "leave it out of the rest of your script")
        if self._failsafe[d]:
            raise Refused(ErrorCode.FAILSAFE,
                          f"drone {d} lost the radio link and went into failsafe (hover, then "
                          "land); it takes no more commands in this show")
        if self.closed_reason is not None:
            raise Refused(ErrorCode.TIME_LIMIT, self.closed_reason)
        airborne = bool(self.planned.airborne[d])
        here = self.planned.pos[d]
        if isinstance(cmd, Takeoff):
            _finite(d, "takeoff altitude_m", cmd.altitude_m)
            if cmd.altitude_m <= 0:
                raise Refused(ErrorCode.INVALID_VALUE,
                              f"drone {d}: takeoff altitude {cmd.altitude_m:g} m must be above "
                              "the ground; ask for a height in metres, e.g. takeoff(2.0)")
            if airborne:
                raise Refused(ErrorCode.ALREADY_FLYING,
                              f"drone {d} is already flying (or will be once its queued "
                              "commands run); use goto() to change height, or land() first")
            self._inside_geofence(d, (here[0], here[1], cmd.altitude_m))
        elif isinstance(cmd, Goto):
            for name in ("x_m", "y_m", "z_m", "speed_mps"):
                _finite(d, f"goto {name}", getattr(cmd, name))
            if not airborne:
                raise Refused(ErrorCode.NOT_FLYING,
                              f"drone {d} is not flying (or will have landed by then): call "
                              "takeoff() before goto()")
            target = (cmd.x_m, cmd.y_m, cmd.z_m)
            self._inside_geofence(d, target)
            self._speed_allowed(d, here, np.asarray(target), cmd.speed_mps)
        elif isinstance(cmd, Land):
            if not airborne:
                raise Refused(ErrorCode.NOT_FLYING,
                              f"drone {d} is not flying (or will have landed by then), so it "
                              "cannot land; call takeoff() first")
        elif isinstance(cmd, SetLed):
            _check_led(cmd)

    def _inside_geofence(self, d: int, target: tuple[float, float, float]) -> None:
        if not self.geofence.contains(*target):
            lo, hi = self.geofence.min_xyz, self.geofence.max_xyz
            raise Refused(ErrorCode.GEOFENCE,
                          f"drone {d}: target ({target[0]:g}, {target[1]:g}, {target[2]:g}) m "
                          f"is outside the geofence x {lo[0]:g}..{hi[0]:g}, y {lo[1]:g}.."
                          f"{hi[1]:g}, z {lo[2]:g}..{hi[2]:g} m; pick a point inside it")

    def _speed_allowed(self, d: int, here: np.ndarray, target: np.ndarray,
                       speed: float) -> None:
        if speed <= 0:
            raise Refused(ErrorCode.SPEED_LIMIT,
                          f"drone {d}: speed {speed:g} m/s must be above 0; e.g. speed=2.0")
        cap = max_path_speed(target - here, self.limits)
        if speed > cap * (1 + 1e-9):
            lim = self.limits
            raise Refused(ErrorCode.SPEED_LIMIT,
                          f"drone {d}: speed {speed:g} m/s is more than it can fly in that "
                          f"direction ({cap:.3g} m/s; limits: {lim.max_speed_horizontal_mps:g} "
                          f"horizontal, {lim.max_speed_up_mps:g} up, "
                          f"{lim.max_speed_down_mps:g} down); ask for at most {cap:.3g} m/s")

    # -------------------------------------------------------------- the link
    def _set_head(self, drone: int) -> int:
        """Point ``ready`` and the head seq at the first queued command; returns its seq (a
        huge number when none is queued)."""
        queue = self._queues.get(drone)
        if queue:
            self.ready[drone] = True
            self._head_seq[drone] = queue[0].seq
            return queue[0].seq
        self._queues.pop(drone, None)
        self.ready[drone] = False
        self._head_seq[drone] = _NO_SEQ
        return _NO_SEQ

    def transmit(self, drone: int, t_s: float) -> CommandPacket | None:
        """The head command of ``drone`` for its slot at ``t_s``, or None.

        None when the acknowledgement of the last try could still be on its way (the latency
        is longer than a frame), or when the command has run out of tries: giving up fails it
        with ``LINK_LOST``, and the commands queued behind it.
        """
        record = self._queues[drone][0]
        if record.packets and record.packets[-1].arrive_s > t_s:
            return None  # the reply to the last try is not due yet (latency over a frame)
        if record.attempts >= self.max_attempts:
            self._give_up(record, t_s)
            return None
        record.attempts += 1
        packet = CommandPacket(record.seq, drone, record.attempts, record)
        record.packets.append(packet)
        self._events.append(Event(EventKind.COMMAND_SENT, t_s, (drone,),
                                  {"seq": record.seq, "type": record.kind,
                                   "attempt": record.attempts}))
        return packet

    def _give_up(self, record: CommandRecord, t_s: float) -> None:
        drone = record.drone
        tries = record.attempts
        loss = self.link.channel.loss_prob
        self.link.note_failed(drone)  # a link failure: the command it gave up on, not its followers
        self._fail(record, t_s, ErrorCode.LINK_LOST,
                   f"{record.kind} (command {record.seq}) to drone {drone} was not acknowledged "
                   f"after {tries} tries ({self.max_attempts - 1} retries) over "
                   f"{t_s - record.submitted_s:.2f} s; the radio link is losing packets "
                   f"(loss setting {loss:g}). Send it again, or fly with less loss")
        queue = self._queues.pop(drone)
        queue.popleft()
        for later in queue:
            self._fail(later, t_s, ErrorCode.LINK_LOST,
                       f"{later.kind} (command {later.seq}) to drone {drone} was dropped because "
                       f"command {record.seq} before it could not be delivered; send it again")
        self._reset_plan(drone)
        self._set_head(drone)

    def _reset_plan(self, drone: int) -> None:
        self.planned.airborne[drone] = self._acked_plan.airborne[drone]
        self.planned.pos[drone] = self._acked_plan.pos[drone]

    def heard(self, drones: np.ndarray, t_s: float) -> None:
        """Telemetry from ``drones`` (no repeats) arrived at ``t_s``: acknowledge and complete
        commands."""
        board = self.link.board
        if self._queues:
            received = board.received_seq[drones]
            new = received >= self._head_seq[drones]
            for d, seq in zip(drones[new].tolist(), received[new].tolist(), strict=True):
                while self._acknowledged(d, t_s) <= seq:
                    pass  # the report acknowledges the next command too
        if self._running:
            completed = board.completed_seq[drones]
            new = completed > self._done_seq[drones]
            for d, seq in zip(drones[new].tolist(), completed[new].tolist(), strict=True):
                self._completed(d, int(seq), t_s)

    def _acknowledged(self, drone: int, t_s: float) -> int:
        """The drone has its head command; returns the seq of the next one (or a huge number)."""
        queue = self._queues[drone]
        record = queue.popleft()
        self._acked_plan.apply(record.command)
        self._moved_on(record)
        if record.kind == "set_led":
            record.delivered(done_at_s=t_s)  # it took effect on arrival
        else:
            record.delivered()
            running = self._running.get(drone)
            if running is None:
                self._running[drone] = running = deque()
            running.append(record)
        return self._set_head(drone)

    def _completed(self, drone: int, completed_seq: int, t_s: float) -> None:
        self._done_seq[drone] = completed_seq
        running = self._running.get(drone)
        while running and running[0].seq <= completed_seq:
            record = running.popleft()
            record.done(t_s)
            self._moved_on(record)
        if not running:
            self._running.pop(drone, None)

    # ---------------------------------------------------------------- failures
    def fail_drone(self, drone: int, code: ErrorCode, message: str, t_s: float) -> None:
        """Fail every queued and running command of ``drone`` (it crashed or failed safe)."""
        for record in (*self._queues.pop(drone, ()), *self._running.pop(drone, ())):
            self._fail(record, t_s, code, message)
        self._set_head(drone)

    def _fail(self, record: CommandRecord, t_s: float, code: ErrorCode, message: str) -> None:
        record.failed(CommandError(code=code, message=message))
        self._moved_on(record)
        self._events.append(Event(EventKind.COMMAND_FAILED, t_s, (record.drone,),
                                  {"seq": record.seq, "type": record.kind, "code": str(code),
                                   "message": message}))

    def fail_everything(self, code: ErrorCode, message: str, t_s: float) -> None:
        """Stop taking commands and fail every outstanding one (the show is over)."""
        self.closed_reason = message
        for drone in sorted({*self._queues, *self._running}):
            self.fail_drone(drone, code, message, t_s)



def max_path_speed(delta_m: np.ndarray, limits: DroneLimits) -> float:
    """Highest speed (m/s) along ``delta_m`` (3,) that respects every axis limit; inf if 0.

    The scalar form of :func:`planner.profiles.max_speed_along` (one command at a time,
    without numpy's per-call overhead); a test checks that they agree.
    """
    dx, dy, dz = (float(c) for c in delta_m)
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    if length == 0.0:
        return math.inf
    horizontal = math.hypot(dx, dy) / length
    vertical = abs(dz) / length
    cap = limits.max_speed_horizontal_mps / horizontal if horizontal > 0 else math.inf
    if vertical > 0:
        climb = limits.max_speed_up_mps if dz > 0 else limits.max_speed_down_mps
        cap = min(cap, climb / vertical)
    return cap


def _finite(drone: int, name: str, value: float) -> None:
    if not math.isfinite(value):
        raise Refused(ErrorCode.INVALID_VALUE,
                      f"drone {drone}: {name} is {value!r}; give a finite number "
                      "(check for a division by zero or an unset variable)")


def _check_led(cmd: SetLed) -> None:
    d = cmd.drone
    for name in ("r", "g", "b"):
        value = getattr(cmd, name)
        if not 0 <= value <= 255:
            raise Refused(ErrorCode.INVALID_VALUE,
                          f"drone {d}: LED {name}={value} is outside 0..255; use whole numbers "
                          "from 0 (off) to 255 (full)")
    if cmd.effect not in LED_EFFECTS:
        raise Refused(ErrorCode.INVALID_VALUE,
                      f"drone {d}: unknown LED effect {cmd.effect!r}; choose one of "
                      f"{', '.join(LED_EFFECTS)}")
    if not (math.isfinite(cmd.period_s) and cmd.period_s > 0):
        raise Refused(ErrorCode.INVALID_VALUE,
                      f"drone {d}: LED period {cmd.period_s!r} s must be a positive number of "
                      "seconds, e.g. period=1.0")


class OnboardQueues:
    """Commands each drone has received but not yet started, in order."""

    def __init__(self) -> None:
        self._queues: dict[int, deque[CommandRecord]] = {}

    def push(self, drone: int, record: CommandRecord) -> None:
        self._queues.setdefault(drone, deque()).append(record)

    def pop(self, drone: int) -> CommandRecord:
        queue = self._queues[drone]
        record = queue.popleft()
        if not queue:
            del self._queues[drone]
        return record

    def clear(self, drone: int) -> None:
        self._queues.pop(drone, None)

    def drones(self) -> list[int]:
        """The drones with commands waiting, in no particular order."""
        return list(self._queues)

    def __bool__(self) -> bool:
        return bool(self._queues)
