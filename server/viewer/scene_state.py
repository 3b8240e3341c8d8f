"""What the 3D scene shows at one instant, computed with numpy only (no viser here).

Everything in this module is a pure function of a recording's arrays (or of one live frame),
so it is unit-tested without a browser. Units: metres, seconds; colours are uint8 RGB.

Invariants:

* Playback time maps to a sample index with :func:`frame_index`: the last sample at or before
  that time, clipped to the recording (the viewer shows recorded samples, never invented ones).
* A lit drone is drawn in its LED colour with a glow around it, whatever the colour (white
  included). A crashed drone has no glow: a dark body (:data:`CRASHED_RGB`) under a ✕ mark
  (:func:`crash_marks`, :data:`CRASH_MARK_RGB`), so it differs from a lit drone in shape, not only
  in colour. A drone whose LED is off is drawn as a dim body (:data:`LED_OFF_RGB`) so it stays
  visible against the night sky.
* A proximity line joins two *airborne* drones closer than the warning distance. Its severity is
  ``COLLISION`` at or below contact distance (twice the drone radius), ``DANGER`` below
  ``d_safe`` and ``WARNING`` below the warning distance. The drones of such a pair glow in the
  line's colour (:func:`glow_colors`), since their halos can hide a short line.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from scipy.spatial import cKDTree

from planner.limits import ScoringParams
from planner.recording import DroneState

#: Body colour of a crashed drone lying on the ground (unlit, no glow).
CRASHED_RGB = np.array([60, 62, 70], dtype=np.uint8)
#: Colour of the ✕ drawn over a crashed drone.
CRASH_MARK_RGB = np.array([200, 200, 210], dtype=np.uint8)
#: The ✕ over a crashed drone: two crossed diagonals in each of the x-z, y-z and x-y planes,
#: so it reads as a cross from every side and from above (unit half-lengths).
_CROSS_DIRECTIONS = np.array([[1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1], [1, 1, 0],
                              [1, -1, 0]], dtype=np.float32) / np.float32(np.sqrt(2.0))
#: Segments in one ✕ mark.
CROSS_SEGMENTS = len(_CROSS_DIRECTIONS)
#: Colour of a drone whose LED is off (pure black would vanish against the dark sky).
LED_OFF_RGB = np.array([46, 50, 62], dtype=np.uint8)
#: The night sky behind the show (the halo blend assumes this background).
SKY_RGB = np.array([8, 10, 22], dtype=np.uint8)

#: States in which a drone is in the air and counts for proximity lines.
AIRBORNE_STATES = np.array(
    [DroneState.TAKING_OFF, DroneState.FLYING, DroneState.LANDING, DroneState.FAILSAFE],
    dtype=np.uint8)


class Severity(IntEnum):
    """How close a pair is; the index into :data:`SEVERITY_RGB`."""

    WARNING = 0  # closer than the warning distance
    DANGER = 1  # closer than d_safe
    COLLISION = 2  # touching: centre distance at most twice the drone radius


#: Line colour per :class:`Severity`: amber, red, magenta.
SEVERITY_RGB = np.array([[255, 190, 0], [255, 48, 24], [255, 0, 255]], dtype=np.uint8)
SEVERITY_LABELS = ("closer than the warning distance", "closer than d_safe", "collision")


def frame_index(t: np.ndarray, t_s: float) -> int:
    """Index of the last sample at or before ``t_s`` (seconds), clipped to ``[0, T-1]``."""
    k = int(np.searchsorted(t, t_s, side="right")) - 1
    return min(max(k, 0), int(t.shape[0]) - 1)


def airborne(state: np.ndarray) -> np.ndarray:
    """Bool mask (N,) of drones in the air for a (N,) ``DroneState`` array."""
    return np.isin(state, AIRBORNE_STATES)


def display_colors(led: np.ndarray, state: np.ndarray) -> np.ndarray:
    """Core colour (N,3) uint8 of each drone: its LED, a dark body if crashed, a dim body if
    its LED is off."""
    out = np.array(led, dtype=np.uint8, copy=True)
    out[~np.any(led > 0, axis=1)] = LED_OFF_RGB
    out[state == DroneState.CRASHED] = CRASHED_RGB
    return out


def halo_colors(core: np.ndarray, strength: float = 0.35) -> np.ndarray:
    """Halo colour (N,3) uint8: the core blended onto :data:`SKY_RGB` with weight ``strength``.

    Drawn as larger points behind the cores, this reads as additive glow on the dark sky
    (viser point clouds are opaque, so the blend is done here).
    """
    if not 0.0 <= strength <= 1.0:
        raise ValueError(f"halo strength must be in [0, 1], got {strength}")
    sky = SKY_RGB.astype(np.float32)
    return (sky + (core.astype(np.float32) - sky) * strength).astype(np.uint8)


def alert_levels(n_drones: int, lines: ProximityLines) -> np.ndarray:
    """Per drone (N,) int8: the worst :class:`Severity` of its proximity lines, -1 if none."""
    level = np.full(n_drones, -1, dtype=np.int8)
    for end in (0, 1):
        np.maximum.at(level, lines.pairs[:, end], lines.severity)
    return level


def glow_colors(core: np.ndarray, alert: np.ndarray, strength: float = 0.3,
                alert_strength: float = 0.65, glowing: np.ndarray | None = None) -> np.ndarray:
    """Halo colours (N,3) uint8: the LED glow, or a stronger glow in the severity colour for
    drones in a proximity pair (a close pair's halos would otherwise hide the line between
    them). Drones not ``glowing`` (bool (N,); crashed ones) get the sky colour: no glow."""
    out = halo_colors(core, strength)
    risky = alert >= 0
    out[risky] = halo_colors(SEVERITY_RGB[alert[risky]], alert_strength)
    if glowing is not None:
        out[~glowing] = SKY_RGB
    return out


def crash_marks(pos: np.ndarray, state: np.ndarray, size_m: float) -> np.ndarray:
    """The ✕ marks of the crashed drones: segments (6·C, 2, 3) float32, C = crashed drones.

    Each mark is :data:`_CROSS_DIRECTIONS` scaled to ``size_m`` across, standing on the
    drone's position (its lower tips at the drone's height, so a mark on the ground stays above
    it).
    """
    p = np.asarray(pos, dtype=np.float32)[state == DroneState.CRASHED]  # (C, 3)
    half = np.float32(size_m / 2.0)
    centre = p + np.array([0.0, 0.0, half / np.sqrt(2.0)], dtype=np.float32)
    arm = half * _CROSS_DIRECTIONS  # (6, 3)
    ends = np.stack([centre[:, None] - arm[None], centre[:, None] + arm[None]], axis=2)
    return ends.reshape(-1, 2, 3).astype(np.float32)


def severity_of(distance_m: np.ndarray, params: ScoringParams) -> np.ndarray:
    """:class:`Severity` (as int8) for each centre distance in metres."""
    sev = np.full(np.shape(distance_m), Severity.WARNING, dtype=np.int8)
    sev[distance_m < params.d_safe_m] = Severity.DANGER
    sev[distance_m <= 2.0 * params.drone_radius_m] = Severity.COLLISION
    return sev


def pairs_within(pos: np.ndarray, within_m: float, mask: np.ndarray | None = None) -> np.ndarray:
    """All pairs (M,2) int64 of drones (restricted to ``mask``) closer than ``within_m`` metres.

    A KD-tree query, so far below O(N^2); pairs are ``i < j`` in the original drone indices.
    """
    ids = np.arange(pos.shape[0]) if mask is None else np.flatnonzero(mask)
    if ids.size < 2:
        return np.empty((0, 2), dtype=np.int64)
    local = cKDTree(pos[ids]).query_pairs(within_m, output_type="ndarray")
    return np.sort(ids[local], axis=1).astype(np.int64) if local.size else np.empty(
        (0, 2), dtype=np.int64)


@dataclass(frozen=True)
class ProximityLines:
    """The proximity lines of one instant: drone pairs, their distance and severity."""

    pairs: np.ndarray  # (M, 2) int64 drone ids
    distance_m: np.ndarray  # (M,) float64 centre distance
    severity: np.ndarray  # (M,) int8 Severity

    @property
    def count(self) -> int:
        return int(self.pairs.shape[0])

    def segments(self, pos: np.ndarray) -> np.ndarray:
        """Line endpoints (M, 2, 3) float32 for :meth:`viser.SceneApi.add_line_segments`."""
        return np.asarray(pos, dtype=np.float32)[self.pairs]

    def colors(self) -> np.ndarray:
        """Endpoint colours (M, 2, 3) uint8, both ends in the severity colour."""
        return np.repeat(SEVERITY_RGB[self.severity][:, None, :], 2, axis=1)


def proximity_lines(pos: np.ndarray, state: np.ndarray, params: ScoringParams,
                    candidates: np.ndarray | None = None) -> ProximityLines:
    """Pairs of airborne drones closer than the warning distance at this instant.

    ``candidates`` (K,2) restricts the search to pairs known to come that close at some time
    (the playback precomputes them once from the continuous closest approach); without it a
    KD-tree finds them (the live view).
    """
    pos64 = np.asarray(pos, dtype=np.float64)
    up = airborne(state)
    if candidates is None:
        pairs = pairs_within(pos64, params.warning_distance_m, up)
    else:
        pairs = np.asarray(candidates, dtype=np.int64).reshape(-1, 2)
        pairs = pairs[up[pairs[:, 0]] & up[pairs[:, 1]]]
    d = np.linalg.norm(pos64[pairs[:, 0]] - pos64[pairs[:, 1]], axis=1)
    keep = d < params.warning_distance_m
    return ProximityLines(pairs[keep], d[keep], severity_of(d[keep], params))


def min_separation_m(lines: ProximityLines) -> float | None:
    """Smallest distance (m) among this instant's proximity lines; None when there are none
    (every airborne pair is then at least the warning distance apart)."""
    return float(lines.distance_m.min()) if lines.count else None


def pick_drone(ray_origin: np.ndarray, ray_direction: np.ndarray, pos: np.ndarray,
               max_angle_rad: float = 0.03) -> int | None:
    """The drone a click ray points at: the one nearest the ray within ``max_angle_rad``.

    Among drones within the angular tolerance the one closest to the camera wins; None if the
    ray misses every drone.
    """
    d = np.asarray(ray_direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    rel = np.asarray(pos, dtype=np.float64) - np.asarray(ray_origin, dtype=np.float64)
    along = rel @ d
    off = np.linalg.norm(rel - along[:, None] * d, axis=1)
    angle = np.arctan2(off, np.maximum(along, 1e-9))
    hit = np.flatnonzero((along > 0) & (angle <= max_angle_rad))
    if hit.size == 0:
        return None
    return int(hit[np.argmin(along[hit])])
