"""The simulated show: ground station, radio link, drones and the clock, stepped together.

``Engine(config)`` places the drones landed on their start grid and waits for commands.
Time advances only inside :meth:`Engine.run_until`, :meth:`Engine.advance`,
:meth:`Engine.read_telemetry` (a script's read waits for a report it has not read) and
:meth:`Engine.finish`, one physics step of ``config.physics_dt_s`` at a time. One step, for
every drone at once (arrays of shape (N, ...); Python touches only the sparse commands):

1. drones with a received command and nothing running start it as a setpoint segment;
2. the TDMA slots beginning in the step run (:mod:`server.sim.link`): beacons, commands,
   telemetry; acknowledgements and completions reach the ground station;
3. the fleet integrates towards the setpoint (sampled at the step start; the kinematic fleet
   also takes the one at the step end, where its drones on their track arrive); drones in
   velocity mode (:mod:`server.sim.velocity`) take their reference instead, advanced here;
4. the collider checks every pair's motion within the step; touching drones crash, and so
   do a drone touching an obstacle during the step (a swept test, however thin the obstacle)
   and one hitting the ground faster than ``ground_impact_mps``;
5. command packets and streamed velocity setpoints that have arrived are taken in by their
   drones; the sensors take their snapshot when due; finished segments complete (land
   disarms on the ground); silent drones fail safe;
6. at the record rate: geofence check, a recording sample, the frame listeners; with a
   ``realtime_factor`` the step then waits for the wall clock;
7. (in :meth:`Engine.run_until`) the on-board controllers due run through
   :attr:`Engine.onboard_hook`; their setpoints apply at once, without the link.

Drone behaviour: ``takeoff(alt)`` climbs straight up from where the drone stands at the up
limit; ``goto`` flies a straight segment from the current setpoint at the asked speed;
``land`` descends straight down at the down limit and turns the motors off on the ground;
``set_led`` takes effect when delivered; a velocity setpoint (ground-sent or on-board) puts a
flying drone in velocity mode, which a command ends (brake, then the command) and which brakes
to a hover after ``velocity_timeout_s`` without a setpoint (``docs/reactive-control.md``).
A drone that has heard nothing (no beacon, no command) for the failsafe timeout drops its
commands, hovers ``failsafe_hover_s`` and lands.
When a script stops early, :meth:`Engine.land_everyone` lands every drone still flying.
"""

from __future__ import annotations

import contextlib
import gc
import math
import time
from collections.abc import Callable, Iterator
from importlib import metadata

import numpy as np

from client_api.errors import DroneCrashedError, InvalidValueError, NotFlyingError
from client_api.protocol import (
    Command,
    CommandStatus,
    ErrorCode,
    OnboardState,
    OnboardTick,
    Phase,
    SensorReading,
    SetLed,
    Telemetry,
)
from planner.obstacles import Nearest, label, obstacles_to_json
from planner.recording import DroneState, Event, EventKind, Recording
from server.sim.collisions import ContinuousCollider, ground_contacts
from server.sim.commands import CommandRecord, GroundStation, OnboardQueues
from server.sim.config import EngineConfig
from server.sim.disturbances import PositionNoise, Wind
from server.sim.link import CommandPacket, TdmaLink
from server.sim.obstacle_collider import ObstacleCollider
from server.sim.onboard import OnboardSchedule
from server.sim.quadrotor import GRAVITY_MPS2
from server.sim.recorder import Frame, LedState, Recorder
from server.sim.sensing import Sensors, to_wire
from server.sim.setpoints import SetpointTracks
from server.sim.vehicles import DynamicFleet, Fleet, KinematicFleet
from server.sim.velocity import VelocityMode

# What each drone is running (``Engine._kind``); 0 = nothing (landed or hovering). A failsafe
# and the show's own landing (``land_everyone``) each hover first, then land.
# Velocity mode flies streamed setpoints (``_VELOCITY``) and brakes to a hover when it ends.
_IDLE, _TAKEOFF, _GOTO, _LAND, _FS_HOVER, _FS_LAND, _AUTO_HOLD, _AUTO_LAND, _VELOCITY, \
    _VEL_BRAKE = range(10)
#: What each hover is followed by.
_DESCENT_AFTER = ((_FS_HOVER, _FS_LAND), (_AUTO_HOLD, _AUTO_LAND))
# The state while a command runs, by what runs (only commands: takeoff, goto, land)
_STATE_WHILE = np.array([DroneState.FLYING, DroneState.TAKING_OFF, DroneState.FLYING,
                         DroneState.LANDING], dtype=np.uint8)
_STATE_NAMES = {int(s): s.name.lower() for s in DroneState}
_FAILSAFE_CHECK_S = 0.1  # silence is checked this often (show time)
_TIME_EPS_S = 1e-9
_MAX_BEHIND_S = 0.25  # realtime pacing: how far behind the wall clock before re-anchoring
#: The show's own landing (``Engine.land_everyone``) hovers drones this long, seconds, once
#: they have braked to rest, before they descend.
AUTO_LAND_HOLD_S = 1.0

FrameListener = Callable[[Frame], None]
#: Runs the on-board controllers of one tick: one velocity (m/s) or None per state, in order.
OnboardHook = Callable[[OnboardTick], list]


@contextlib.contextmanager
def _collector_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector while the show steps, then restore it.

    A large show allocates hundreds of thousands of long-lived objects while it steps (command
    records, packets, events), and the collector's repeated passes over all of them cost about
    a fifth of the stepping time at 10 000 drones. Reference counting still frees everything
    that is not in a cycle at once; cycles wait until stepping returns.
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def software_version() -> str:
    try:
        return metadata.version("showlab")
    except metadata.PackageNotFoundError:
        return "unknown"


class _Reports:
    """Fills telemetry rows from the live drone arrays (``link.TelemetrySource``)."""

    def __init__(self, engine: Engine) -> None:
        self._e = engine

    def report(self, drones: slice, out: np.ndarray) -> None:
        e = self._e
        out[:, 0:3] = e.fleet.pos[drones]
        out[:, 3:6] = e.fleet.vel[drones]
        out[:, 6] = e.state[drones]
        out[:, 7] = e.fleet.battery_pct[drones]
        out[:, 8] = e.received_seq[drones]
        out[:, 9] = e.completed_seq[drones]


class Engine:
    """One show. See the module docstring for a step, ``docs/simulator-engine.md`` for more."""

    def __init__(self, config: EngineConfig | None = None) -> None:
        self.config = config = config or EngineConfig()
        n = self.n_drones = config.n_drones
        self.dt_s = config.physics_dt_s
        self._step_index = 0
        self.time_s = 0.0
        link_seed, wind_seed, noise_seed = np.random.SeedSequence(config.seed).generate_state(3)
        self.home_positions = config.home_positions()
        self.fleet = self._make_fleet(int(wind_seed), int(noise_seed))
        self.fleet.place(np.arange(n), self.home_positions)
        self.tracks = SetpointTracks(n, config.limits)
        self.tracks.hold(np.arange(n), self.home_positions, 0.0)
        self.collider = ContinuousCollider(config.collision_radius_m, n)
        self.obstacles = ObstacleCollider(config.world_obstacles, config.collision_radius_m, n)
        self.state = np.full(n, DroneState.LANDED, dtype=np.uint8)
        self.armed = np.zeros(n, dtype=bool)
        self.failsafe = np.zeros(n, dtype=bool)
        self.received_seq = np.full(n, -1, dtype=np.int64)
        self.completed_seq = np.full(n, -1, dtype=np.int64)
        self._kind = np.zeros(n, dtype=np.uint8)
        self._running_seq = np.full(n, -1, dtype=np.int64)
        self._end_s = np.full(n, np.inf)  # when what each drone runs ends (inf: nothing)
        self._next_end_s = math.inf  # <= the earliest of them
        self._start_due = False
        self._outside_fence = np.zeros(n, dtype=bool)
        self._fence_lo = np.array(config.geofence.min_xyz).reshape(3, 1)
        self._fence_hi = np.array(config.geofence.max_xyz).reshape(3, 1)
        self._everyone = np.ones(n, dtype=bool)
        # positions (3, N rows, as the fleets keep them) and vertical speeds at a step's start
        self._p0_rows = np.empty((3, n))
        # the setpoint buffers at a step's start and end (the end's become the next start's)
        self._setpoint = tuple(np.empty((3, n)) for _ in range(3))
        self._setpoint_end = tuple(np.empty((3, n)) for _ in range(3))
        self._vz0 = np.empty(n)
        self.leds = LedState(n)
        self.events: list[Event] = []
        self.link = TdmaLink(config.link, n, np.random.default_rng(int(link_seed)),
                             self.home_positions, self.state)
        self.station = GroundStation(n, self.home_positions, config.limits, config.geofence,
                                     self.link, self.fleet.crashed, self.failsafe, self.events)
        self.onboard = OnboardQueues()
        self._reports = _Reports(self)
        self._failsafe_timeout_s = config.failsafe_timeout_s
        self._next_failsafe_check_s = 0.0
        self.recorder = Recorder(n, config.record_rate_hz)
        # Replaced, never mutated, so another thread may add or remove a listener while the
        # simulation thread iterates the tuple it read.
        self._listeners: tuple[FrameListener, ...] = ()
        self._wall_start: float | None = None
        self._recording: Recording | None = None
        self._time_limit_noted = False
        self._stop_s = config.time_limit_s  # the limit, extended only for the show's landing
        self._last_read_s = np.full(n, -np.inf)  # sampled_at_s of the report each last read gave
        sensor_seed = int(np.random.SeedSequence((config.seed, 0x5E45E)).generate_state(1)[0])
        self.sensors = Sensors(config.sensor, n, sensor_seed)
        self.sensors.snapshot(0.0, self.fleet.pos, self.fleet.vel)
        self.velocity = VelocityMode(n, config.limits, config.geofence,
                                     config.velocity_timeout_s)
        self.controllers = OnboardSchedule(n)
        #: Called with each OnboardTick (set by the transport that runs the script's code).
        self.onboard_hook: OnboardHook | None = None
        self._sample()

    def _make_fleet(self, wind_seed: int, noise_seed: int) -> Fleet:
        cfg = self.config
        if cfg.fidelity == "kinematic":
            return KinematicFleet(self.n_drones, limits=cfg.limits)
        dist = cfg.disturbances
        wind = Wind(self.n_drones, dist.wind_mps, dist.gust_std_mps, dist.gust_time_constant_s,
                    seed=wind_seed) if dist.active else None
        noise = (PositionNoise(self.n_drones, dist.sensor_noise_m, seed=noise_seed)
                 if dist.sensor_noise_m > 0 else None)
        return DynamicFleet(self.n_drones, limits=cfg.limits, wind=wind, noise=noise)

    # ------------------------------------------------------------------ the API
    def submit(self, command: Command) -> CommandStatus:
        """Validate and queue ``command``; FAILED at once (nothing changed) if refused."""
        return self.station.submit(command, self.time_s)

    def status(self, seq: int) -> CommandStatus:
        return self.station.status(seq)

    def track_status_changes(self) -> None:
        """Remember from now on which commands' statuses change, for :meth:`status_changes`."""
        self.station.track_changes()

    def status_changes(self) -> list[CommandStatus]:
        """The current status of each command whose status changed since the last call (after
        :meth:`track_status_changes`; statuses change only while show time runs)."""
        return self.station.take_changes()

    def telemetry(self, drone: int) -> Telemetry:
        """The last report the ground station heard from ``drone`` (``age_s`` old)."""
        if not (isinstance(drone, int | np.integer) and 0 <= drone < self.n_drones):
            raise ValueError(f"drone {drone!r} does not exist: this show has {self.n_drones} "
                             f"drones, ids 0..{self.n_drones - 1}")
        b = self.link.board
        p, v = b.pos[drone], b.vel[drone]
        sampled = float(b.sampled_s[drone])
        return Telemetry(drone=int(drone), position_m=(float(p[0]), float(p[1]), float(p[2])),
                         velocity_mps=(float(v[0]), float(v[1]), float(v[2])),
                         battery_pct=float(b.battery_pct[drone]),
                         state=_STATE_NAMES[int(b.state[drone])], sampled_at_s=sampled,
                         age_s=self.time_s - sampled)

    def read_telemetry(self, drone: int) -> Telemetry:
        """A script's telemetry read: a report of ``drone`` it has not read yet.

        When the ground station has heard from ``drone`` since its last read, the read returns
        at once; else show time runs until the drone's next report arrives (its next TDMA slot
        plus the latency, so at most one frame plus the latency; a lost report ends the wait
        with the old one, older). A polling loop therefore makes progress as on a real swarm,
        and reading every drone of a big show in one go costs about one frame, not one each.
        """
        telemetry = self.telemetry(drone)  # first: it refuses an id outside the show
        if self.await_report(drone, float(self._last_read_s[drone])):
            telemetry = self.telemetry(drone)
        self._last_read_s[drone] = telemetry.sampled_at_s
        return telemetry

    def obstacle_anchors(self, t_s: float | None = None) -> np.ndarray:
        """Where the obstacles (``config.world_obstacles``, in that order) are at ``t_s``
        (default: now): their anchors (K, 3) m, a sphere's centre or a cylinder's base centre
        (:mod:`planner.obstacles`)."""
        return self.obstacles.anchors(self.time_s if t_s is None else t_s).copy()

    def closest_obstacle(self, points: np.ndarray, t_s: float | None = None) -> Nearest:
        """For each of ``points`` (M, 3) m, the nearest obstacle at ``t_s`` (default: now):
        its index into ``config.world_obstacles`` (M,) (-1 without obstacles), the closest
        point of its surface (M, 3) m and the signed distance to it (M,) m, negative inside
        (inf without obstacles). Vectorized over points and obstacles; what on-board sensing
        reads."""
        return self.obstacles.nearest(points, self.time_s if t_s is None else t_s)

    def sense(self, ids: np.ndarray, radius_m: float | None = None) -> list[SensorReading]:
        """The on-board readings of drones ``ids`` (k,): neighbours and the nearest obstacle
        surface within ``radius_m`` (default ``config.sensor.radius_m``) as the sensors saw
        them in their last snapshot (at most ``1 / config.sensor.rate_hz`` old). Costs no
        show time and no link traffic. Vectorized over ``ids``."""
        ids = np.asarray(ids, dtype=np.intp).reshape(-1)
        radius = self.config.sensor.radius_m if radius_m is None else radius_m
        if not (math.isfinite(radius) and radius > 0):
            raise InvalidValueError(f"sense: radius must be a finite number of metres > 0, got "
                                    f"{radius_m!r} (None: the sensor's range, "
                                    f"{self.config.sensor.radius_m:g} m)")
        sensors = self.sensors
        readings = sensors.read(ids, np.full(ids.size, float(radius)),
                                lambda points: self.closest_obstacle(points, sensors.sampled_s))
        return to_wire(ids, readings, self.time_s)

    def stream_velocity(self, drone: int, velocity_mps: tuple[float, float, float]) -> None:
        """A ground-sent velocity setpoint for ``drone``: it goes out in the drone's next TDMA
        slot (lost with that slot's packet) and takes effect on arrival
        (:mod:`server.sim.streaming`). Refused at once if the drone is not (going to be)
        flying or has crashed."""
        self._check_velocity(drone, velocity_mps)
        if self.fleet.crashed[drone]:
            raise DroneCrashedError(f"drone {drone} has crashed; it takes no setpoints")
        if not self.station.planned.airborne[drone]:
            raise NotFlyingError(f"set_velocity: drone {drone} is not flying; take off first")
        self.link.stream.post(drone, velocity_mps)

    def register_onboard(self, drone: int, period_s: float | None) -> None:
        """Run ``drone``'s on-board controller (:attr:`onboard_hook`) every ``period_s`` from
        now (None: stop it)."""
        if period_s is not None and not (math.isfinite(period_s) and period_s >= self.dt_s):
            raise InvalidValueError(
                f"run_onboard: period must be a finite number of seconds >= the physics step "
                f"({self.dt_s:g} s), got {period_s!r}")
        self.controllers.register(drone, period_s, self.time_s)

    def _check_velocity(self, drone: int, velocity_mps) -> None:
        if not all(math.isfinite(c) for c in velocity_mps):
            raise InvalidValueError(f"drone {drone}: a velocity setpoint must be three finite "
                                    f"numbers in m/s, got {tuple(velocity_mps)!r}")

    def await_report(self, drone: int, after_s: float) -> bool:
        """Step until the ground station holds a report of ``drone`` sampled after ``after_s``
        (show time, s): at once if it has one, else up to one frame plus the latency (a lost
        report ends the wait with none). True if it stepped. Reads nothing for the script: a
        handle's poll waits here with ``after_s`` = the report it holds, so it costs a round
        trip without taking the script's unread telemetry."""
        board_s = self.link.board.sampled_s
        if board_s[drone] > after_s:
            return False
        self.run_until(lambda: board_s[drone] > after_s,
                       timeout_s=self.link.frame_s + self.link.latency_s)
        return True

    def last_report_s(self, drone: int) -> float:
        """Show time (s) the newest report of ``drone`` the ground station holds was sampled."""
        return float(self.link.board.sampled_s[drone])

    def add_frame_listener(self, listener: FrameListener) -> None:
        """Call ``listener(frame)`` at the record rate from now on (for a live viewer); safe
        to call from another thread."""
        self._listeners = (*self._listeners, listener)

    def remove_frame_listener(self, listener: FrameListener) -> None:
        """Stop calling ``listener`` from the next frame (nothing happens if it was not added;
        compared by equality, so ``obj.method`` read again matches); safe to call from another
        thread."""
        self._listeners = tuple(fn for fn in self._listeners if fn != listener)

    @property
    def time_limit_reached(self) -> bool:
        """Show time has reached the limit (or, during the show's landing, its extension)."""
        return self.time_s >= self._stop_s - _TIME_EPS_S

    def is_idle(self) -> bool:
        """Every drone landed, hovering with nothing queued, or crashed and down; no packet in
        the air."""
        if (self.station.busy() or self.onboard or not self.link.idle or self._kind.any()
                or not self.link.stream.idle):
            return False
        falling = ~self.armed & ~self.fleet.on_ground
        return not falling.any()

    def run_until(self, predicate: Callable[[], bool], timeout_s: float | None = None) -> bool:
        """Step until ``predicate()`` holds, ``timeout_s`` passes or the time limit; its value."""
        deadline = math.inf if timeout_s is None else self.time_s + timeout_s
        with _collector_paused():
            while not predicate():
                if self.time_limit_reached or self.time_s >= deadline - _TIME_EPS_S:
                    self._note_time_limit()
                    return bool(predicate())
                self._step()
                if self.time_s >= self.controllers.next_s - _TIME_EPS_S:
                    self._run_onboard()
        return True

    def advance(self, seconds: float) -> None:
        """Step for ``seconds`` of show time (or up to the time limit)."""
        if not (math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"advance needs a finite time >= 0 s, got {seconds!r}")
        self.run_until(lambda: False, timeout_s=seconds)

    def land_everyone(self, reason: str) -> np.ndarray:
        """Land every drone still flying, now: the show's own landing when its script stopped
        early (an error, a wall-clock or the time limit). Returns their ids (sorted).

        The ground station stops taking commands and fails every outstanding one; commands
        waiting on board are dropped. Each drone that is armed (flying, taking off or landing;
        not crashed, not in failsafe, which lands on its own) brakes to rest straight on at the
        acceleration limit (:meth:`SetpointTracks.brake`: no limit is exceeded), hovers there
        for ``AUTO_LAND_HOLD_S``, then descends straight down at the descent limit and stops its
        motors on the ground (state ``landing`` meanwhile). One ``auto_land`` event names the
        drones, with ``reason``. The landing may run past the time limit: the limit is extended
        by a bound on the time the slowest drone needs to come down.
        """
        t_s = self.time_s
        self.station.fail_everything(
            ErrorCode.TIME_LIMIT,
            f"the show is landing every drone ({reason}); commands can no longer be sent", t_s)
        for d in self.onboard.drones():
            self.onboard.clear(d)
        self.controllers.clear()
        ids = np.flatnonzero(self.armed & ~self.fleet.crashed & ~self.failsafe)
        if not ids.size:
            return ids
        at_rest_s = self._brake(ids, t_s)
        self._kind[ids] = _AUTO_HOLD
        self.state[ids] = DroneState.LANDING
        self._set_end(ids, at_rest_s + AUTO_LAND_HOLD_S)
        self._stop_s = max(self._stop_s, t_s + self._landing_bound_s())
        self.events.append(Event(EventKind.AUTO_LAND, t_s, tuple(ids.tolist()),
                                 {"reason": reason}))
        return ids

    def _landing_bound_s(self) -> float:
        """Seconds within which every airborne drone is down: a hover (the show's or a
        failsafe's), the descent from the highest drone at the descent limit with its ramps,
        and a crashed drone's free fall from there; doubled, plus a second."""
        lim = self.config.limits
        z = float(self.fleet.pos[:, 2].max(initial=0.0))
        descent_s = (z / lim.max_speed_down_mps + lim.max_speed_down_mps / lim.max_accel_mps2
                     + math.sqrt(2.0 * z / GRAVITY_MPS2))
        hover_s = max(AUTO_LAND_HOLD_S, self.config.link.failsafe_hover_s)
        return 2.0 * (hover_s + descent_s) + 1.0

    def finish(self, land_reason: str | None = None) -> Recording:
        """Run until idle or the time limit, stop taking commands, and return the recording.

        With ``land_reason`` (the script stopped early), :meth:`land_everyone` first lands
        the drones still flying.
        """
        if self._recording is None:
            self.controllers.clear()  # the script's on-board code ends with the script
            if land_reason is not None:
                self.land_everyone(land_reason)
            idle = self.run_until(self.is_idle)
            if self.recorder.last_t_s < self.time_s:
                self._sample()  # the final state, off the sampling grid
            self.station.fail_everything(
                ErrorCode.TIME_LIMIT,
                "the show has finished; commands can no longer be sent", self.time_s)
            self._recording = self.recorder.recording(
                self.events, self._meta("idle" if idle else "time_limit"),
                self.link.statistics())
        return self._recording

    # ----------------------------------------------------------------- stepping
    def _step(self) -> None:
        t0 = self.time_s
        t1 = (self._step_index + 1) * self.dt_s
        if self._start_due:  # a command arrived or a segment ended since the last step
            self._start_due = False
            self._start_commands(t0)
        velocity = self.velocity
        if velocity.active.any():
            timed_out = velocity.timed_out(t0)
            if timed_out.size:
                self._end_velocity(timed_out, t0)
        self.link.exchange(t0, t1, self._reports, self.station)
        fleet = self.fleet
        p0, vz0 = self._p0_rows.T, self._vz0
        np.copyto(self._p0_rows, fleet.pos.T)
        np.copyto(vz0, fleet.vel[:, 2])
        start, tracks = self._setpoint, self.tracks
        sp_pos, sp_vel, sp_acc = tracks.sample(t0, start)  # free after a step, but for new segments
        end = None
        if fleet.follows_end:
            end = tracks.sample(t1, self._setpoint_end)[:2]
            self._setpoint, self._setpoint_end = self._setpoint_end, start
        holding = tracks.settled(start)
        if velocity.active.any():  # the reference of drones in velocity mode replaces theirs
            sp_pos, sp_vel, sp_acc = (np.array(a) for a in (sp_pos, sp_vel, sp_acc))
            ids = np.flatnonzero(velocity.active)
            sp_pos[ids], sp_vel[ids] = velocity.pos[ids], velocity.vel[ids]
            velocity.step(self.dt_s)
            sp_acc[ids] = velocity.acc[ids]
            if end is not None:
                end = tuple(np.array(a) for a in end)
                end[0][ids], end[1][ids] = velocity.pos[ids], velocity.vel[ids]
            holding = holding & ~velocity.active
        fleet.step(self.dt_s, sp_pos, sp_vel, sp_acc, self.armed, holding, end)
        p1 = fleet.pos
        self._collide(p0, p1, vz0, t0)
        self._step_index += 1
        self.time_s = t1
        packets = self.link.arrivals(t1)
        if packets:
            self._arrive(packets)
        drones, velocities, arrive_s = self.link.stream.arrivals(t1)
        if drones.size:
            self.link.note_heard(drones, arrive_s)
            self._apply_velocity(drones, velocities, t1)
        if t1 >= self.sensors.next_s - _TIME_EPS_S:
            self.sensors.snapshot(t1, fleet.pos, fleet.vel)
        if self._next_end_s <= t1 + _TIME_EPS_S:
            self._finish_segments(t1)
        if t1 >= self._next_failsafe_check_s:
            self._check_silence(t1)
            self._next_failsafe_check_s = t1 + _FAILSAFE_CHECK_S
        if t1 >= self.recorder.next_sample_s() - _TIME_EPS_S:
            self._check_geofence(t1)
            self._sample()
        if self.config.realtime_factor is not None:
            self._pace()

    def _start_commands(self, t_s: float) -> None:
        """Drones with nothing running start their next received command as a segment."""
        kind = self._kind
        waiting = np.array(self.onboard.drones(), dtype=np.intp)
        flying_velocity = waiting[kind[waiting] == _VELOCITY]
        if flying_velocity.size:  # a command ends velocity mode: brake, then start it
            self._end_velocity(flying_velocity, t_s)
        ready = sorted(d for d in self.onboard.drones() if not kind[d])
        if not ready:
            return
        ids = np.array(ready, dtype=np.intp)
        lim = self.config.limits
        starts, goals, speeds, kinds, seqs = [], [], [], [], []
        # Goto and land start from the held setpoint, takeoff from where the drone stands.
        for d, held, here in zip(ready, self.tracks.goal[ids].tolist(),
                                 self.fleet.pos[ids].tolist(), strict=True):
            record = self.onboard.pop(d)
            cmd = record.command
            if record.kind == "goto":
                starts.append(held)
                goals.append((cmd.x_m, cmd.y_m, cmd.z_m))
                speeds.append(cmd.speed_mps)
                kinds.append(_GOTO)
            elif record.kind == "takeoff":
                starts.append(here)
                goals.append((here[0], here[1], cmd.altitude_m))
                speeds.append(lim.max_speed_up_mps)
                kinds.append(_TAKEOFF)
            else:  # land
                starts.append(held)
                goals.append((held[0], held[1], 0.0))
                speeds.append(lim.max_speed_down_mps)
                kinds.append(_LAND)
            seqs.append(record.seq)
        kind_codes = np.array(kinds, dtype=np.uint8)
        self._begin(ids, np.array(starts), np.array(goals), np.array(speeds), kind_codes, t_s)
        self._running_seq[ids] = seqs
        self.armed[ids[kind_codes == _TAKEOFF]] = True

    def _begin(self, ids: np.ndarray, start: np.ndarray, goal: np.ndarray, speed: np.ndarray,
               kinds: np.ndarray, t_s: float) -> None:
        duration = self.tracks.begin(ids, start, goal, speed, t_s)
        self._kind[ids] = kinds
        self._set_end(ids, t_s + duration)
        commanded = kinds <= _LAND
        self.state[ids[commanded]] = _STATE_WHILE[kinds[commanded]]

    # ------------------------------------------------------------ velocity mode
    def _apply_velocity(self, ids: np.ndarray, velocities: np.ndarray, t_s: float) -> None:
        """Drones ``ids`` (k,) take the velocity setpoints (k, 3) that reached them at ``t_s``.

        Taken by a drone that is flying (hovering, on a goto, in velocity mode or braking out
        of it) with no command waiting on board; others drop it (taking off, landing, failsafe,
        crashed). A goto it interrupts completes now; the drone enters velocity mode from its
        setpoint's state (position and velocity stay continuous)."""
        waiting = np.array(self.onboard.drones(), dtype=np.intp)
        ok = (self.state[ids] == DroneState.FLYING) & ~self.fleet.crashed[ids] \
            & ~np.isin(ids, waiting)
        ids, velocities = ids[ok], velocities[ok]
        if not ids.size:
            return
        kinds = self._kind[ids]
        goto = ids[kinds == _GOTO]
        self.completed_seq[goto] = self._running_seq[goto]
        self._end_s[ids] = np.inf
        entering = np.unique(ids[~self.velocity.active[ids]])
        if entering.size:
            pos, vel, _ = self.tracks.sample(t_s)
            self.velocity.enter(entering, pos[entering], vel[entering])
        self.velocity.set_target(ids, velocities, t_s)
        self._kind[ids] = _VELOCITY

    def _end_velocity(self, ids: np.ndarray, t_s: float) -> None:
        """Drones ``ids`` leave velocity mode: they brake to a hover at the acceleration limit
        (``_VEL_BRAKE`` until at rest, then idle)."""
        at_rest_s = self._brake(ids, t_s)
        self._kind[ids] = _VEL_BRAKE
        self._set_end(ids, at_rest_s)

    def _brake(self, ids: np.ndarray, t_s: float) -> np.ndarray:
        """Brake drones ``ids`` to rest from their setpoint's state at ``t_s`` (a velocity-mode
        reference or a segment, :meth:`SetpointTracks.brake`); those in velocity mode leave it.
        Returns (k,) when each is at rest, s."""
        in_velocity = self.velocity.active[ids]
        at_rest_s = np.empty(ids.size)
        if in_velocity.any():
            v_ids = ids[in_velocity]
            self.velocity.active[v_ids] = False
            at_rest_s[in_velocity] = self.tracks.brake_from(
                v_ids, self.velocity.pos[v_ids], self.velocity.vel[v_ids], t_s)
        if not in_velocity.all():
            at_rest_s[~in_velocity] = self.tracks.brake(ids[~in_velocity], t_s)
        return at_rest_s

    def _run_onboard(self) -> None:
        """Run the on-board controllers due now: their states and readings go to
        :attr:`onboard_hook`, and the setpoints it returns are applied at once (no link)."""
        t_s = self.time_s
        due = self.controllers.take_due(t_s)
        due = due[~self.fleet.crashed[due]]
        if self.onboard_hook is None or not due.size:
            return
        pos, vel = self.fleet.pos[due].tolist(), self.fleet.vel[due].tolist()
        tick = OnboardTick(t_s=t_s, states=[
            OnboardState(drone=d, t_s=t_s, position_m=tuple(p), velocity_mps=tuple(v),
                         reading=r)
            for d, p, v, r in zip(due.tolist(), pos, vel, self.sense(due), strict=True)])
        answers = self.onboard_hook(tick)
        if len(answers) != due.size:
            raise InvalidValueError(f"on-board controllers of drones {due.tolist()} gave "
                                    f"{len(answers)} setpoints for {due.size} states")
        given = [k for k, a in enumerate(answers) if a is not None]
        if given:
            for k in given:
                self._check_velocity(int(due[k]), answers[k])
            self._apply_velocity(due[given], np.array([answers[k] for k in given],
                                                      dtype=np.float64).reshape(-1, 3), t_s)

    def _set_end(self, ids: np.ndarray, end_s: np.ndarray) -> None:
        """What drones ``ids`` run now ends at ``end_s`` (k,)."""
        self._end_s[ids] = end_s
        self._next_end_s = min(self._next_end_s, float(self._end_s[ids].min(initial=math.inf)))

    def _finish_segments(self, t_s: float) -> None:
        end_s = self._end_s
        done = np.flatnonzero(end_s <= t_s + _TIME_EPS_S)
        end_s[done] = np.inf
        self._next_end_s = float(end_s.min(initial=math.inf))
        self._start_due = self._start_due or bool(self.onboard)
        kinds = self._kind[done]
        commands = done[kinds <= _LAND]
        self.completed_seq[commands] = self._running_seq[commands]
        touched_down = done[(kinds == _LAND) | (kinds == _FS_LAND) | (kinds == _AUTO_LAND)]
        self.armed[touched_down] = False
        self.state[touched_down] = DroneState.LANDED
        self.state[done[(kinds == _TAKEOFF) | (kinds == _GOTO)]] = DroneState.FLYING
        self._kind[done] = _IDLE
        for hover, descent in _DESCENT_AFTER:
            hovered = done[kinds == hover]
            if hovered.size:
                start = self.tracks.goal[hovered]
                goal = start.copy()
                goal[:, 2] = 0.0
                self._begin(hovered, start, goal, np.full(hovered.size,
                            self.config.limits.max_speed_down_mps),
                            np.full(hovered.size, descent, dtype=np.uint8), t_s)

    def _arrive(self, packets: list[CommandPacket]) -> None:
        """Drones take in the command packets that reached them (in the order they arrived);
        lost ones are recorded."""
        drones = np.array([p.drone for p in packets], dtype=np.intp)
        out_of_show = (self.fleet.crashed[drones] | self.failsafe[drones]).tolist()
        # the highest seq each drone has, updated packet by packet (a drone may get two)
        has = dict(zip(drones.tolist(), self.received_seq[drones].tolist(), strict=True))
        heard, heard_s, delivered, waited_s = [], [], [], []
        events = self.events
        for packet, out in zip(packets, out_of_show, strict=True):
            record: CommandRecord = packet.payload
            d, seq, t_s = packet.drone, packet.seq, packet.arrive_s
            data = {"seq": seq, "type": record.kind, "attempt": packet.attempt}
            if packet.lost:
                events.append(Event(EventKind.COMMAND_LOST, t_s, (d,), data))
                continue
            if out:
                continue  # the drone is out of the show; its commands have already failed
            heard.append(d)
            heard_s.append(t_s)
            if seq <= has[d] or record.phase == Phase.FAILED:
                continue  # a resend of a command it already has, or one the ground gave up on
            has[d] = seq
            delivered.append(d)
            waited_s.append(t_s - record.submitted_s)
            events.append(Event(EventKind.COMMAND_DELIVERED, t_s, (d,), data))
            cmd = record.command
            if isinstance(cmd, SetLed):
                self.leds.set(d, (cmd.r, cmd.g, cmd.b), cmd.effect, cmd.period_s, t_s)
            else:
                self.onboard.push(d, record)
                self._start_due = True
        if heard:
            self.link.note_heard(np.array(heard), np.array(heard_s))
        if delivered:
            ids = np.array(delivered)
            self.received_seq[ids] = [has[d] for d in delivered]
            self.link.note_delivered(ids, np.array(waited_s))

    # ------------------------------------------------------------ misfortunes
    def _collide(self, p0: np.ndarray, p1: np.ndarray, vz0: np.ndarray, t0: float) -> None:
        """Crash drones that touched each other, or the ground too fast, during the step.

        ``p0``/``p1`` are the positions at the step's start and end, ``vz0`` the vertical
        velocities at its start (the impact speed is the larger of the descent speed then and
        the mean over the step)."""
        alive = ~self.fleet.crashed
        victims: list[int] = []
        pairs, frac = (self.collider.check(p0, p1, alive) if self.n_drones > 1
                       else (np.empty((0, 2), np.intp), np.empty(0)))
        for (i, j), f in zip(pairs.tolist(), frac.tolist(), strict=True):
            where = 0.5 * ((p0[i] + p0[j]) + f * ((p1[i] - p0[i]) + (p1[j] - p0[j])))
            self.events.append(Event(EventKind.COLLISION, t0 + f * self.dt_s, (i, j),
                                     {"position_m": [float(c) for c in where]}))
            victims += [i, j]
        victims += self._hit_obstacles(p0, p1, alive, t0)
        ids, frac = ground_contacts(p0, p1, self._everyone)
        if ids.size:
            speed = np.maximum(-vz0[ids], (p0[ids, 2] - p1[ids, 2]) / self.dt_s)
            hard = speed > self.config.ground_impact_mps
            for d, f, v in zip(ids[hard].tolist(), frac[hard].tolist(), speed[hard].tolist(),
                               strict=True):
                self.events.append(Event(EventKind.GROUND_IMPACT, t0 + f * self.dt_s, (d,),
                                         {"speed_mps": v,
                                          "position_m": [float(c) for c in p1[d]]}))
                if alive[d]:
                    victims.append(d)
        if victims:
            self._crash(np.unique(victims), t0 + self.dt_s)

    def _hit_obstacles(self, p0: np.ndarray, p1: np.ndarray, alive: np.ndarray,
                       t0: float) -> list[int]:
        """Drones that touched an obstacle during the step (an event each); their ids."""
        drones, hit, frac = self.obstacles.check(p0, p1, alive, t0, t0 + self.dt_s)
        world = self.config.world_obstacles
        for d, k, f in zip(drones.tolist(), hit.tolist(), frac.tolist(), strict=True):
            where = p0[d] + f * (p1[d] - p0[d])
            self.events.append(Event(EventKind.OBSTACLE_COLLISION, t0 + f * self.dt_s, (d,),
                                     {"obstacle": k, "obstacle_name": label(world[k], k),
                                      "position_m": [float(c) for c in where]}))
        return drones.tolist()

    def _crash(self, ids: np.ndarray, t_s: float) -> None:
        self.fleet.crash(ids)
        self.state[ids] = DroneState.CRASHED
        self.armed[ids] = False
        self._kind[ids] = _IDLE
        self._end_s[ids] = np.inf
        self.velocity.active[ids] = False
        self.leds.off[ids] = True
        pos = self.fleet.pos
        for d in ids.tolist():
            self.onboard.clear(d)
            self.station.fail_drone(d, ErrorCode.CRASHED,
                                    f"drone {d} crashed at t={t_s:.2f} s; its remaining "
                                    "commands were dropped", t_s)
            self.events.append(Event(EventKind.CRASH, t_s, (d,),
                                     {"position_m": [float(c) for c in pos[d]]}))

    def _check_silence(self, t_s: float) -> None:
        if t_s - float(self.link.last_heard_s.min(initial=math.inf)) <= self._failsafe_timeout_s:
            return  # the usual case: even the drone heard from longest ago is within the timeout
        airborne = (self.state != DroneState.LANDED) & (self.state != DroneState.CRASHED)
        silent = np.flatnonzero(airborne & ~self.failsafe
                                & (t_s - self.link.last_heard_s > self._failsafe_timeout_s))
        if not silent.size:
            return
        self.failsafe[silent] = True
        self.state[silent] = DroneState.FAILSAFE
        here = self.fleet.pos[silent].copy()
        at_rest_s = self._brake(silent, t_s)
        self._kind[silent] = _FS_HOVER
        self._set_end(silent, at_rest_s + self.config.link.failsafe_hover_s)
        for d, p in zip(silent.tolist(), here.tolist(), strict=True):
            silent_s = t_s - float(self.link.last_heard_s[d])
            self.onboard.clear(d)
            self.station.fail_drone(d, ErrorCode.FAILSAFE,
                                    f"drone {d} heard nothing from the ground station for "
                                    f"{silent_s:.1f} s and went into failsafe (hover, then "
                                    "land); its commands were dropped", t_s)
            self.events.append(Event(EventKind.LINK_LOSS, t_s, (d,), {"silent_s": silent_s}))
            self.events.append(Event(EventKind.FAILSAFE, t_s, (d,),
                                     {"silent_s": silent_s, "position_m": p}))

    def _check_geofence(self, t_s: float) -> None:
        pos = self.fleet.pos
        rows = pos.T  # (3, N), contiguous: the fleets keep positions as rows
        if not self._outside_fence.any() and (rows.min(axis=1) >= self._fence_lo[:, 0]).all() \
                and (rows.max(axis=1) <= self._fence_hi[:, 0]).all():
            return  # the usual case: everyone was and is inside (two reductions, no masks)
        outside = ((rows < self._fence_lo) | (rows > self._fence_hi)).any(axis=0)
        breached = np.flatnonzero(outside & ~self._outside_fence)
        self._outside_fence = outside
        for d in breached.tolist():
            self.events.append(Event(EventKind.GEOFENCE_BREACH, t_s, (d,),
                                     {"position_m": [float(c) for c in pos[d]]}))

    def _note_time_limit(self) -> None:
        if self.time_limit_reached and not self._time_limit_noted:
            self._time_limit_noted = True
            self.events.append(Event(EventKind.TIME_LIMIT, self.time_s, (),
                                     {"time_limit_s": self.config.time_limit_s}))
            self.station.fail_everything(
                ErrorCode.TIME_LIMIT,
                f"the show reached its time limit of {self.config.time_limit_s:g} s; "
                "raise the limit or make the show shorter", self.time_s)

    # --------------------------------------------------------------- outputs
    def _sample(self) -> None:
        frame = self.recorder.sample(self.time_s, self.fleet.pos, self.fleet.vel,
                                     self.leds.shown(self.time_s), self.state)
        for listener in self._listeners:
            listener(frame)

    def _pace(self) -> None:
        """Sleep so show time runs ``realtime_factor`` times the wall clock.

        When the show falls more than ``_MAX_BEHIND_S`` behind (the script paused, or the
        machine is too slow) the clock is re-anchored instead of racing to catch up.
        """
        factor = self.config.realtime_factor
        now = time.perf_counter()
        ahead = (-math.inf if self._wall_start is None
                 else self._wall_start + self.time_s / factor - now)
        if ahead < -_MAX_BEHIND_S:
            self._wall_start = now - self.time_s / factor
        elif ahead > 0.002:
            time.sleep(ahead)

    def _meta(self, stopped_by: str) -> dict:
        cfg = self.config
        return {
            "simulator": "showlab.server.sim",
            "software_version": software_version(),
            "seed": cfg.seed,
            "fidelity": cfg.fidelity,
            "n_drones": cfg.n_drones,
            "physics_rate_hz": 1.0 / self.dt_s,
            "record_rate_hz": cfg.record_rate_hz,
            "time_limit_s": cfg.time_limit_s,
            "stopped_by": stopped_by,
            "duration_s": self.time_s,
            "collision_radius_m": cfg.collision_radius_m,
            "ground_impact_mps": cfg.ground_impact_mps,
            "limits": cfg.limits.model_dump(mode="json"),
            "geofence": cfg.geofence.model_dump(mode="json"),
            "link": {**cfg.link.model_dump(mode="json"), "frame_s": self.link.frame_s,
                     "failsafe_timeout_s": self._failsafe_timeout_s},
            "disturbances": cfg.disturbances.model_dump(mode="json"),
            "obstacles": obstacles_to_json(cfg.world_obstacles),
            "sensor": cfg.sensor.model_dump(mode="json"),
            "velocity_timeout_s": cfg.velocity_timeout_s,
        }
