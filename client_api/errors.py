"""The ``DroneError`` tree: every misuse and every failure a student script can meet.

Each error carries the wire :class:`~client_api.protocol.ErrorCode` it stands for, so a refusal
from any simulator (embedded, grader, course server) becomes the same exception.
"""

from __future__ import annotations

from client_api.protocol import CommandError, ErrorCode


class DroneError(Exception):
    """Base of every Showlab error a script can catch. ``code`` is the wire error code."""

    code: ErrorCode | None = None


class DroneIdError(DroneError, IndexError):
    """The drone id is not part of this show."""

    code = ErrorCode.BAD_DRONE_ID


class NotFlyingError(DroneError):
    """goto or land before takeoff."""

    code = ErrorCode.NOT_FLYING


class AlreadyFlyingError(DroneError):
    """takeoff while the drone is flying (or will be, after its queued commands)."""

    code = ErrorCode.ALREADY_FLYING


class InvalidValueError(DroneError, ValueError):
    """NaN or infinite coordinates, LED values outside 0-255, an unknown LED effect, ..."""

    code = ErrorCode.INVALID_VALUE


class GeofenceError(DroneError):
    """The target lies outside the show's geofence."""

    code = ErrorCode.GEOFENCE


class SpeedLimitError(DroneError):
    """The asked speed is not positive or above what the drone can fly in that direction."""

    code = ErrorCode.SPEED_LIMIT


class DroneCrashedError(DroneError):
    """The drone has crashed; it stays down and refuses every command."""

    code = ErrorCode.CRASHED


class LinkLostError(DroneError):
    """The radio link could not deliver a command within its retries."""

    code = ErrorCode.LINK_LOST


class FailsafeError(DroneError):
    """The drone lost the link for too long and went into failsafe (hover, then land)."""

    code = ErrorCode.FAILSAFE


class ShowTimeLimitError(DroneError):
    """The show reached its time limit; the script is cut off here."""

    code = ErrorCode.TIME_LIMIT


class CommandTimeoutError(DroneError, TimeoutError):
    """``handle.wait(timeout=...)`` ran out of (simulated) time before the command finished."""


class TransportError(DroneError, ConnectionError):
    """The script could not reach a simulator (bad environment settings, server gone, ...)."""


class SessionLimitError(TransportError):
    """The course server refused: one of its limits (sessions, drones, show length, message
    rate) is reached. The message names the limit and its value."""


_BY_CODE: dict[ErrorCode, type[DroneError]] = {
    cls.code: cls
    for cls in (DroneIdError, NotFlyingError, AlreadyFlyingError, InvalidValueError,
                GeofenceError, SpeedLimitError, DroneCrashedError, LinkLostError,
                FailsafeError, ShowTimeLimitError)
}


def error_from_wire(error: CommandError) -> DroneError:
    """The exception for a refusal or failure reported by a simulator."""
    return _BY_CODE[error.code](error.message)
