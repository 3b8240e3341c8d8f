"""Showlab's emulated drone SDK: fly virtual drones from a plain Python script.

    from client_api import connect, parallel, sleep

    drone = connect(0)
    drone.takeoff(2.0)
    drone.set_led(255, 0, 0)
    drone.goto(4.0, 0.0, 2.0, speed=2.0)
    drone.land()

Where the drones fly — the embedded simulator, the grader or a course server — comes from the
environment (``SHOWLAB_SERVER`` and ``SHOWLAB_TOKEN``, ``SHOWLAB_DRONES``, ...) or from an
explicit :class:`Show` (``Show.local``, ``Show.remote``); the script never changes. Importing
this package never loads the simulator, and flying on a course server needs neither it nor
the server's packages.
"""

from __future__ import annotations

from contextlib import AbstractContextManager

from client_api.drone import Drone
from client_api.errors import (
    AlreadyFlyingError,
    CommandTimeoutError,
    DroneCrashedError,
    DroneError,
    DroneIdError,
    FailsafeError,
    GeofenceError,
    InvalidValueError,
    LinkLostError,
    NotFlyingError,
    SessionLimitError,
    ShowTimeLimitError,
    SpeedLimitError,
    TransportError,
)
from client_api.protocol import Telemetry
from client_api.show import CommandHandle, Show, current_show, use_show


def connect(drone_id: int) -> Drone:
    """Open the link to drone ``drone_id`` of the current show."""
    return current_show().connect(drone_id)


def sleep(seconds: float) -> None:
    """Let ``seconds`` of show time pass while the drones fly their queued commands."""
    current_show().sleep(seconds)


def wait(*drones: Drone) -> None:
    """Block until every queued command of ``drones`` (of all drones if none given) is done."""
    current_show().wait(*drones)


def parallel() -> AbstractContextManager[None]:
    """``with parallel(): ...`` — movement calls inside return at once; the block ends when
    all of them are done. Use it to fly many drones together."""
    return current_show().parallel()


__all__ = [
    "AlreadyFlyingError", "CommandHandle", "CommandTimeoutError", "Drone", "DroneCrashedError",
    "DroneError", "DroneIdError", "FailsafeError", "GeofenceError", "InvalidValueError",
    "LinkLostError", "NotFlyingError", "SessionLimitError", "Show", "ShowTimeLimitError",
    "SpeedLimitError", "Telemetry", "TransportError", "connect", "current_show", "parallel",
    "sleep", "use_show", "wait",
]
