"""Camera presets as pure geometry: each returns where the camera is and what it looks at.

Metres, world frame x east, y north, z up. The audience stands south of the show (negative y)
at eye height, as at a real light show.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Eye height of the audience viewpoint, metres.
EYE_HEIGHT_M = 1.7
#: Vertical field of view of the viser client's camera (its default), radians.
CLIENT_FOV_RAD = np.deg2rad(75.0)
#: How far above the horizon the default view looks down on the show, radians: enough that a
#: horizontal ring reads as a ring (an ellipse half as tall as wide), not a line.
SHOW_VIEW_ELEVATION_RAD = np.deg2rad(30.0)
#: Room left around the show in the default view (1 = the show's bounding sphere touches the
#: top and bottom of the picture).
SHOW_VIEW_MARGIN = 1.15


@dataclass(frozen=True)
class CameraPose:
    """A camera placement: position and look-at point, metres."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]


@dataclass(frozen=True)
class ShowBounds:
    """Axis-aligned box (metres) around everything the show occupies over its whole duration."""

    lo: np.ndarray  # (3,)
    hi: np.ndarray  # (3,)

    @classmethod
    def of(cls, points: np.ndarray, min_half_m: float = 1.0) -> ShowBounds:
        """Bounds of any array of points (..., 3); NaNs ignored; at least ``2 * min_half_m``
        wide per axis."""
        flat = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        flat = flat[np.all(np.isfinite(flat), axis=1)]
        if flat.size == 0:
            raise ValueError("the show has no finite positions to frame")
        lo, hi = flat.min(axis=0), flat.max(axis=0)
        centre = (lo + hi) / 2.0
        half = np.maximum((hi - lo) / 2.0, min_half_m)
        return cls(centre - half, centre + half)

    @property
    def centre(self) -> np.ndarray:
        return (self.lo + self.hi) / 2.0

    @property
    def extent_m(self) -> float:
        """Largest side of the box."""
        return float(np.max(self.hi - self.lo))

    @property
    def radius_m(self) -> float:
        """Radius of the box's bounding sphere (half its diagonal)."""
        return float(np.linalg.norm(self.hi - self.lo) / 2.0)

    def union(self, other: ShowBounds) -> ShowBounds:
        """The smallest box holding both."""
        return ShowBounds(np.minimum(self.lo, other.lo), np.maximum(self.hi, other.hi))


def _pose(position: np.ndarray, look_at: np.ndarray) -> CameraPose:
    return CameraPose(tuple(float(v) for v in position), tuple(float(v) for v in look_at))


def show_view(bounds: ShowBounds, fov_rad: float = CLIENT_FOV_RAD) -> CameraPose:
    """The default view: from the audience side (south), :data:`SHOW_VIEW_ELEVATION_RAD` above
    the show's centre, just far enough that the whole show fits the picture's height (the
    bounding sphere with :data:`SHOW_VIEW_MARGIN`). It frames the drones, never the geofence."""
    c = bounds.centre
    distance = SHOW_VIEW_MARGIN * bounds.radius_m / np.sin(fov_rad / 2.0)
    e = SHOW_VIEW_ELEVATION_RAD
    return _pose(c + distance * np.array([0.0, -np.cos(e), np.sin(e)]), c)


def overhead(bounds: ShowBounds) -> CameraPose:
    """Looking down on the show from above (nudged south so 'up' on screen is north)."""
    c = bounds.centre
    height = 1.3 * bounds.extent_m + 5.0
    return _pose(np.array([c[0], c[1] - 0.02 * height, bounds.hi[2] + height]), c)


def audience(bounds: ShowBounds) -> CameraPose:
    """A fixed ground viewpoint south of the show at eye height, looking at its centre."""
    c = bounds.centre
    distance = 1.5 * bounds.extent_m + 4.0
    return _pose(np.array([c[0], bounds.lo[1] - distance, EYE_HEIGHT_M]), c)


def orbit(bounds: ShowBounds, angle_rad: float) -> CameraPose:
    """The cinematic orbit at ``angle_rad`` (0 = south of the show), slightly above it."""
    c = bounds.centre
    radius = 1.2 * bounds.extent_m + 5.0
    offset = np.array([np.sin(angle_rad) * radius, -np.cos(angle_rad) * radius, 0.35 * radius])
    return _pose(c + offset, c)


def follow(drone_pos: np.ndarray, distance_m: float = 12.0) -> CameraPose:
    """Behind and above one drone (south-west of it), looking at it."""
    p = np.asarray(drone_pos, dtype=np.float64)
    return _pose(p + distance_m * np.array([-0.45, -0.8, 0.4]), p)


def frame_pair(a: np.ndarray, b: np.ndarray) -> CameraPose:
    """Close enough to see two drones and the gap between them."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    mid = (a + b) / 2.0
    distance = max(6.0, 6.0 * float(np.linalg.norm(a - b)))
    return _pose(mid + distance * np.array([0.3, -0.9, 0.35]), mid)
