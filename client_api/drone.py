"""``Drone``: the handle of one virtual drone, with the calls of a single-drone SDK.

Movement calls (``takeoff``, ``goto``, ``land``) block in show time until the drone reports it
is done, as on Tello/CoDrone SDKs; ``wait=False`` returns a :class:`CommandHandle` at once.
``set_led`` returns at once (it takes effect when the link delivers it). A drone's commands run
in the order they were given. Every misuse raises a :class:`~client_api.errors.DroneError`.

Reactive control (``docs/reactive-control.md``): ``sense`` reads the drone's own sensors (no
link, no show time), ``set_velocity`` streams a velocity setpoint through the link, and
``run_onboard`` registers a controller that runs on the drone itself, without the link.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from client_api.errors import InvalidValueError
from client_api.protocol import (
    Command,
    Goto,
    Land,
    OnboardState,
    SensorReading,
    SetLed,
    Takeoff,
    Telemetry,
)

if TYPE_CHECKING:
    from client_api.show import CommandHandle, Show

#: Default cruise speed of ``goto`` when none is given, m/s.
DEFAULT_SPEED_MPS = 2.0


class Drone:
    """One drone of a show. Get it with ``connect(i)`` or ``show.connect(i)``."""

    def __init__(self, show: Show, drone_id: int) -> None:
        self.show = show
        self.id = drone_id

    def __repr__(self) -> str:
        return f"<Drone {self.id}>"

    def takeoff(self, altitude: float = 2.0, wait: bool = True) -> CommandHandle:
        """Climb straight up to ``altitude`` metres above the ground and hover there."""
        return self.show._send(_message(Takeoff, drone=self.id, altitude_m=altitude), wait)

    def goto(self, x: float, y: float, z: float, speed: float = DEFAULT_SPEED_MPS,
             wait: bool = True) -> CommandHandle:
        """Fly in a straight line to the absolute position (x, y, z) metres at ``speed`` m/s.

        x is east, y north, z up. The drone accelerates and brakes within its limits, so the
        flight takes about ``distance / speed`` plus the time to reach that speed.
        """
        return self.show._send(
            _message(Goto, drone=self.id, x_m=x, y_m=y, z_m=z, speed_mps=speed), wait)

    def land(self, wait: bool = True) -> CommandHandle:
        """Descend straight down to the ground and stop the motors."""
        return self.show._send(_message(Land, drone=self.id), wait)

    def set_led(self, r: int, g: int, b: int, effect: str = "solid", period: float = 1.0,
                wait: bool = False) -> CommandHandle:
        """Set the LED to (r, g, b), each 0-255, with an effect: ``solid``, ``blink``,
        ``pulse`` or ``rainbow``; ``period`` is the effect's cycle in seconds."""
        for name, value in (("r", r), ("g", g), ("b", b)):
            if isinstance(value, bool) or not isinstance(value, int):
                raise InvalidValueError(
                    f"set_led: {name} must be an int from 0 to 255, got {value!r}")
        return self.show._send(
            _message(SetLed, drone=self.id, r=r, g=g, b=b, effect=effect, period_s=period), wait)

    def get_position(self) -> tuple[float, float, float]:
        """The position (x, y, z) metres in a report of the drone you have not read yet.

        It is as old as the link makes it: see ``get_telemetry().age_s``. Like every read it
        may take show time (see :meth:`get_telemetry`), so a loop polling it makes progress.
        """
        return self.get_telemetry().position_m

    def get_telemetry(self) -> Telemetry:
        """Position, velocity, battery, state and age of a report you have not read yet.

        As on a real radio link a read takes time: if the drone has reported since your last
        read it returns at once, else show time runs until its next report arrives (at most
        one TDMA frame plus the latency: ~1 s in a 1000-drone show, so reading every drone in
        one go costs about one frame, not one each).
        """
        return self.show.transport.telemetry(self.id)

    def sense(self, radius: float | None = None) -> SensorReading:
        """What the drone's own sensors see now: neighbours (id, relative position and
        velocity, range) and the nearest obstacle surface (closest point relative to the drone,
        distance) within ``radius`` metres (None: the sensor's range, 10 m by default).

        The reading is on-board data: it does not use the radio link and takes no show time.
        It is the sensors' last snapshot (``reading.age_s`` old, at most one sensor period:
        1/20 s by default) with the sensor's noise (seeded: the same show gives the same
        numbers). The ``EngineConfig.sensor`` settings change range, rate and noise.
        """
        if radius is not None:
            _positive_number("sense", "radius", radius, self.id)
        return self.show.transport.sense(self.id, None if radius is None else float(radius))

    def set_velocity(self, vx: float, vy: float, vz: float,
                     yaw_rate: float | None = None) -> None:
        """Stream a velocity setpoint (vx east, vy north, vz up, m/s) to the flying drone.

        Returns at once. The setpoint travels the TDMA link like a command: it goes out in the
        drone's next slot and arrives the latency later, but it is sent once and never resent
        (a lost one is simply not applied). The drone flies it until the next one arrives, at
        most at its speed limits and within the geofence, changing velocity at its acceleration
        limit; after ``velocity_timeout_s`` (0.5 s by default) without a setpoint it brakes to
        a hover. A goto or land ends velocity mode (the drone first brakes to rest); a setpoint
        ends a goto in progress (the goto is reported done). ``yaw_rate``: these vehicles hold
        a fixed heading, so only None or 0 is accepted.
        """
        velocity = _velocity(self.id, "set_velocity", (vx, vy, vz))
        if yaw_rate is not None and yaw_rate != 0:
            raise InvalidValueError(
                f"drone {self.id}: set_velocity got yaw_rate={yaw_rate!r}, but these vehicles "
                "hold a fixed heading; leave yaw_rate out (or 0)")
        self.show.transport.set_velocity(self.id, velocity)

    def run_onboard(self, fn: Callable[[OnboardState], Any], period_s: float) -> None:
        """Run ``fn(state)`` on the drone every ``period_s`` seconds of show time, the first
        time one period from now (at the first physics step at or after each due time).

        ``state`` has the drone's own ``position_m`` and ``velocity_mps`` and its sensor
        ``reading`` (as :meth:`sense`); ``fn`` returns a velocity setpoint ``(vx, vy, vz)``
        m/s, applied on board at once without the link, or None to keep the last one. It runs
        while the script waits (``sleep``, ``wait``, a blocking command, a telemetry read) and
        in the script's process. A new call replaces the drone's controller; an exception in
        ``fn`` ends the wait it ran in. Stop it with :meth:`stop_onboard`.
        """
        if not callable(fn):
            raise InvalidValueError(f"drone {self.id}: run_onboard needs a function "
                                    f"fn(state) -> (vx, vy, vz) or None, got {fn!r}")
        _positive_number("run_onboard", "period_s", period_s, self.id)
        self.show._register_onboard(self.id, fn, float(period_s))

    def stop_onboard(self) -> None:
        """Stop the drone's on-board controller (the drone keeps its last setpoint until the
        velocity timeout, then hovers). Nothing happens if none runs."""
        self.show._register_onboard(self.id, None, None)


def _positive_number(call: str, name: str, value: Any, drone: int) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or not (math.isfinite(value) and value > 0):
        raise InvalidValueError(f"drone {drone}: {call} needs {name} as a finite number > 0, "
                                f"got {value!r}")


def _velocity(drone: int, call: str, value: Any) -> tuple[float, float, float]:
    """``value`` as three finite floats (m/s), else an InvalidValueError naming ``call``."""
    try:
        vx, vy, vz = value
        ok = all(not isinstance(c, bool) and isinstance(c, numbers.Real) and math.isfinite(c)
                 for c in (vx, vy, vz))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidValueError(f"drone {drone}: {call} needs a velocity of three finite "
                                f"numbers (vx, vy, vz) in m/s, got {value!r}")
    return float(vx), float(vy), float(vz)


_ARGUMENT_NAMES = {"altitude_m": "altitude", "x_m": "x", "y_m": "y", "z_m": "z",
                   "speed_mps": "speed", "period_s": "period"}


def _message(cls: type[Command], **fields: Any) -> Command:
    """Build a wire message; a value of the wrong type becomes an InvalidValueError."""
    try:
        return cls(**fields)
    except ValidationError as exc:
        err = exc.errors()[0]
        name = _ARGUMENT_NAMES.get(str(err["loc"][0]), str(err["loc"][0]))
        raise InvalidValueError(
            f"drone {fields['drone']}: {cls.model_fields['type'].default} got "
            f"{name}={err.get('input')!r}, which is not valid ({err['msg']})") from None
