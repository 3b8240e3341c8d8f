"""The show a script flies: which simulator it talks to, its clock, and the command handles.

A :class:`Show` is chosen once — explicitly (``Show.local(...)``) or from the environment
(``SHOWLAB_SERVER`` unset means the embedded simulator) — and every :class:`~client_api.drone.Drone`
of the script talks through it. Show time advances only while the script waits or reads
telemetry (a read takes a round trip, as on a real link).
"""

from __future__ import annotations

import contextlib
import math
import numbers
import os
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, NamedTuple

from client_api.errors import (
    CommandTimeoutError,
    DroneIdError,
    InvalidValueError,
    error_from_wire,
)
from client_api.protocol import (
    MOVEMENT_COMMANDS,
    Command,
    CommandStatus,
    OnboardTick,
    Phase,
)
from client_api.transports.base import Transport

if TYPE_CHECKING:
    from client_api.drone import Drone


class CommandHandle:
    """One command in flight. ``done()`` polls it; ``wait()`` blocks in show time."""

    def __init__(self, show: Show, status: CommandStatus, kind: str) -> None:
        self.show = show
        self.seq = status.seq
        self.drone = status.drone
        self.kind = kind
        self._final: CommandStatus | None = None

    def __repr__(self) -> str:
        return f"<CommandHandle {self.kind} drone={self.drone} seq={self.seq} {self.status.phase}>"

    @property
    def status(self) -> CommandStatus:
        """The command's current :class:`~client_api.protocol.CommandStatus`."""
        if self._final is not None:
            return self._final
        status = self.show.transport.status(self.seq)
        if status.phase in (Phase.DONE, Phase.FAILED):
            self._final = status
        return status

    def done(self) -> bool:
        """True once the command has finished; raises its error if it failed.

        Asking costs the round trip a telemetry read of the drone costs (the ground station
        learns of completion from the drone's reports), so ``while not h.done(): ...`` makes
        progress; the drone's telemetry the script has not read stays unread.
        """
        status = self.status
        if status.phase not in (Phase.DONE, Phase.FAILED):
            status = self.show.transport.poll(self.seq)
            if status.phase in (Phase.DONE, Phase.FAILED):
                self._final = status
        if status.phase is Phase.FAILED:
            self.show._observed(self)
            raise error_from_wire(status.error)
        return status.phase is Phase.DONE

    def wait(self, timeout: float | None = None) -> CommandHandle:
        """Block until the command finished (``timeout`` in simulated seconds).

        Raises the command's :class:`~client_api.errors.DroneError` if it failed, and
        :class:`~client_api.errors.CommandTimeoutError` if ``timeout`` ran out first.
        """
        if not self.show.transport.wait_finished([self.seq], timeout):
            raise CommandTimeoutError(
                f"drone {self.drone}: {self.kind} (command {self.seq}) was not finished after "
                f"{timeout:g} s of show time; wait longer or check the drone's telemetry")
        self.done()
        self.show._observed(self)
        return self


_TICK_EPS_S = 1e-9


def _seconds(value: Any) -> bool:
    """``value`` is a finite real number >= 0 (not a bool)."""
    return (not isinstance(value, bool) and isinstance(value, numbers.Real)
            and math.isfinite(value) and value >= 0)


class Tick(NamedTuple):
    """One tick of :meth:`Show.control_loop`: its ``index`` (0, 1, ...) and show time ``t_s``."""

    index: int
    t_s: float


class Show:
    """A running show and its clock. Use :meth:`local` or :func:`current_show` to get one."""

    def __init__(self, transport: Transport) -> None:
        self.transport = transport
        self._drones: dict[int, Drone] = {}
        self._unobserved: dict[int, CommandHandle] = {}
        self._parallel_depth = 0
        self._parallel_handles: list[CommandHandle] = []
        #: True once :meth:`finish` ran (the show then takes no more commands).
        self.finished = False
        self._recording = None
        #: on-board controllers by drone id (``Drone.run_onboard``)
        self._controllers: dict[int, Callable] = {}
        transport.onboard_handler = self._run_controllers

    # --------------------------------------------------------------- creation
    @classmethod
    def local(cls, n_drones: int = 1, seed: int = 0, fidelity: str = "dynamic",
              link: Any = None, **settings: Any) -> Show:
        """A show on the embedded simulator in this process.

        ``link`` is a ``server.sim.config.LinkConfig`` or a dict of its fields (``loss_prob``,
        ``latency_s``, ...); ``settings`` are further ``EngineConfig`` fields (``time_limit_s``,
        ``record_rate_hz``, ``realtime_factor``, ...).
        """
        from server.sim.config import EngineConfig  # lazy: the simulator is server-side

        if link is not None:
            settings["link"] = link
        config = EngineConfig(n_drones=n_drones, seed=seed, fidelity=fidelity, **settings)
        return cls.from_config(config)

    @classmethod
    def from_config(cls, config: Any) -> Show:
        """A show on the embedded simulator with a ready ``EngineConfig``."""
        from client_api.transports.local import LocalTransport

        return cls(LocalTransport(config))

    @classmethod
    def remote(cls, url: str, token: str, drones: int | None = None,
               assignment: int | None = None, scenario: str | None = None,
               seed: int | None = None, fidelity: str | None = None, link: Any = None,
               time_limit_s: float | None = None, speed: float = 1.0, keep: bool = False,
               environment: dict[str, str] | None = None, script: str = "script.py") -> Show:
        """A show in a new live session on the course server at ``url`` (``https://...``),
        authenticated by the API ``token``.

        Either a free show (``drones``, ``seed``, ``fidelity``, ``link`` — a dict of link
        settings such as ``loss_prob`` —, ``time_limit_s``; unset ones as the embedded
        simulator's defaults) or an assignment's validation scenario (``assignment`` id and
        ``scenario`` name; the scenario fixes the rest). ``speed`` is show seconds per wall
        second (1: show speed, for watchers; 0: as fast as possible). ``keep`` stores the
        recording on the server when the script finishes (``show.session.id`` names it).
        """
        from client_api.transports.remote import open_remote  # lazy: needs `websockets`

        settings = {name: value for name, value in (
            ("n_drones", drones), ("seed", seed), ("fidelity", fidelity), ("link", link),
            ("time_limit_s", time_limit_s)) if value is not None}
        return cls(open_remote(url, token, environment=environment or {}, settings=settings,
                               assignment=assignment, scenario=scenario, speed=speed,
                               keep=keep, script=script))

    @classmethod
    def from_env(cls, environ: dict[str, str] | None = None) -> Show:
        """The show the environment names: ``SHOWLAB_PIPE_FD`` inside the grader's sandbox;
        ``SHOWLAB_SERVER`` with ``SHOWLAB_TOKEN`` for a live session on a course server
        (``SHOWLAB_ASSIGNMENT`` and ``SHOWLAB_SCENARIO``, ``SHOWLAB_SPEED``, ``SHOWLAB_KEEP``;
        the show is finished when the script exits); else the embedded simulator. Both
        simulators read ``SHOWLAB_DRONES``, ``SHOWLAB_SEED``, ``SHOWLAB_FIDELITY``,
        ``SHOWLAB_LOSS``, ``SHOWLAB_LATENCY_MS``, ``SHOWLAB_TIME_LIMIT``."""
        environ = dict(os.environ if environ is None else environ)
        from client_api.transports.pipe import PIPE_FD_ENV, PipeTransport

        if environ.get(PIPE_FD_ENV):  # inside the grader's sandbox
            return cls(PipeTransport.from_env_value(environ[PIPE_FD_ENV]))
        if environ.get("SHOWLAB_SERVER"):
            from client_api.remote_env import finish_at_exit, remote_arguments

            return finish_at_exit(cls.remote(**remote_arguments(environ)))
        from server.sim.config import EngineConfig

        return cls.from_config(EngineConfig.from_env(environ))

    @property
    def session(self):
        """The course server's :class:`~client_api.protocol.SessionInfo` (None elsewhere)."""
        return getattr(self.transport, "session", None)

    # ------------------------------------------------------------------ drones
    @property
    def n_drones(self) -> int:
        return self.transport.n_drones

    @property
    def time_s(self) -> float:
        """Show time in seconds; it advances only while the script waits or reads telemetry."""
        return self.transport.time_s

    @property
    def home_positions(self):
        """(N, 3) metres: where each drone starts, landed on the ground grid."""
        return self.transport.home_positions

    def connect(self, drone_id: int) -> Drone:
        """The handle of drone ``drone_id`` (0 <= id < n_drones); the same object each time."""
        from client_api.drone import Drone

        if isinstance(drone_id, bool) or not isinstance(drone_id, int):
            raise DroneIdError(f"drone id must be an int, got {drone_id!r}")
        if not 0 <= drone_id < self.n_drones:
            raise DroneIdError(
                f"there is no drone {drone_id} in this show: valid ids are 0 to "
                f"{self.n_drones - 1} ({self.n_drones} drones; ask for more with --drones)")
        if drone_id in self.transport.scripted_drones:
            raise DroneIdError(self.transport.scripted_drones[drone_id])
        if drone_id not in self._drones:
            self._drones[drone_id] = Drone(self, drone_id)
        return self._drones[drone_id]

    # ------------------------------------------------------------------- time
    def sleep(self, seconds: float) -> None:
        """Let ``seconds`` of show time pass (drones keep flying their queued commands)."""
        if not seconds >= 0:
            raise ValueError(f"sleep needs a duration >= 0 seconds, got {seconds!r}")
        self.transport.sleep(float(seconds))
        self._raise_deferred()

    def wait(self, *drones: Drone) -> None:
        """Block until every queued command of these drones (all drones if none) is done."""
        handles = [h for h in self._unobserved.values()
                   if not drones or any(h.drone == d.id for d in drones)]
        self._wait_all(handles)

    def control_loop(self, period_s: float, duration_s: float | None = None) -> Iterator[Tick]:
        """Yield a :class:`Tick` every ``period_s`` seconds of show time, for ``duration_s``
        seconds (None: until the show's time limit ends the script), for code that runs each
        tick on the ground::

            for tick in show.control_loop(0.1, duration_s=20):
                drone.set_velocity(...)

        Tick ``k`` is due at ``t0 + k * period_s`` (``t0``: show time at the first tick); show
        time runs between ticks. A body that took longer than a period (telemetry reads cost
        show time) gets its next tick at once, late; the schedule does not drift.
        """
        if not _seconds(period_s) or period_s <= 0:
            raise InvalidValueError(f"control_loop needs period_s as a finite number of seconds "
                                    f"> 0, got {period_s!r}")
        if duration_s is not None and not _seconds(duration_s):
            raise InvalidValueError(f"control_loop needs duration_s as a finite number of "
                                    f"seconds >= 0 or None, got {duration_s!r}")
        t0 = self.time_s
        index = 0
        while duration_s is None or index * period_s <= duration_s + _TICK_EPS_S:
            if index:
                self.sleep(max(0.0, t0 + index * period_s - self.time_s))
            yield Tick(index, self.time_s)
            index += 1

    @contextlib.contextmanager
    def parallel(self) -> Iterator[None]:
        """Inside the block every movement call returns at once; leaving it waits for all."""
        self._parallel_depth += 1
        try:
            yield
        finally:
            self._parallel_depth -= 1
        if self._parallel_depth == 0:
            handles, self._parallel_handles = self._parallel_handles, []
            self._wait_all(handles)

    def finish(self, land_reason: str | None = None):
        """Run the show until every drone is idle or the time limit; return its Recording.

        ``land_reason`` (the script stopped early: why) makes the show first land every drone
        still flying, recorded as an ``auto_land`` event.
        """
        if not self.finished:
            self.finished = True
            self._recording = self.transport.finish(land_reason)
        return self._recording

    # ----------------------------------------------------- on-board controllers
    def _register_onboard(self, drone: int, fn: Callable | None, period_s: float | None) -> None:
        """Run ``fn`` on board ``drone`` every ``period_s`` (None: stop it)."""
        self.transport.set_onboard(drone, period_s)
        if fn is None:
            self._controllers.pop(drone, None)
        else:
            self._controllers[drone] = fn

    def _run_controllers(self, tick: OnboardTick) -> list:
        """The setpoints of one on-board tick: each due drone's controller on its state."""
        from client_api.drone import _velocity

        out = []
        for state in tick.states:
            fn = self._controllers.get(state.drone)
            answer = None if fn is None else fn(state)
            out.append(None if answer is None
                       else _velocity(state.drone, "an on-board controller's result", answer))
        return out

    # ------------------------------------------------------- command plumbing
    def _send(self, command: Command, wait: bool) -> CommandHandle:
        """Submit one command; raise at once if refused, block if asked (and not parallel)."""
        status = self.transport.submit(command)
        if status.phase is Phase.FAILED:
            raise error_from_wire(status.error)
        handle = CommandHandle(self, status, command.type)
        self._unobserved[handle.seq] = handle
        if self._parallel_depth and command.type in MOVEMENT_COMMANDS:
            self._parallel_handles.append(handle)
        elif wait and not self._parallel_depth:
            handle.wait()
            self._raise_deferred()
        return handle

    def _wait_all(self, handles: list[CommandHandle]) -> None:
        if handles:
            self.transport.wait_finished([h.seq for h in handles], None)
        for h in handles:
            h.done()
            self._observed(h)
        self._raise_deferred()

    def _observed(self, handle: CommandHandle) -> None:
        self._unobserved.pop(handle.seq, None)

    def _raise_deferred(self) -> None:
        """Raise the error of a command that failed while nobody was waiting for it.

        A non-blocking command (``wait=False``, ``set_led``) that fails — link lost, drone
        crashed — is reported at the script's next blocking call, never silently dropped.
        """
        for handle in list(self._unobserved.values()):
            if handle.status.phase is Phase.DONE:
                self._observed(handle)
            elif handle.status.phase is Phase.FAILED:
                handle.done()


_current: Show | None = None


def current_show() -> Show:
    """The show module-level calls use: set by :func:`use_show`, else made from the environment."""
    global _current
    if _current is None:
        _current = Show.from_env()
    return _current


def use_show(show: Show | None) -> None:
    """Make ``show`` the one ``connect()``, ``sleep()``, ``wait()`` and ``parallel()`` use."""
    global _current
    _current = show
