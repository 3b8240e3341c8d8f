"""``Drone``: the handle of one virtual drone, with the calls of a single-drone SDK.

Movement calls (``takeoff``, ``goto``, ``land``) block in show time until the drone reports it
is done, as on Tello/CoDrone SDKs; ``wait=False`` returns a :class:`CommandHandle` at once.
``set_led`` returns at once (it takes effect when the link delivers it). A drone's commands run
in the order they were given. Every misuse raises a :class:`~client_api.errors.DroneError`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from client_api.errors import InvalidValueError
from client_api.protocol import Command, Goto, Land, SetLed, Takeoff, Telemetry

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
