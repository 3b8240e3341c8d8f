"""Drone–obstacle clearance over a recorded show, from the recording alone.

The obstacles come from ``recording.meta["obstacles"]`` (:mod:`planner.obstacles`). A drone's
*clearance* to an obstacle is the signed distance from its centre to the solid minus the drone
radius: 0 at contact, negative when they overlap. Between two samples the drone and the
obstacle's anchor each move in a straight line (the recording's reading), so the relative
position is affine in time and the clearance a convex, 1-Lipschitz function of it: its minimum
over an interval is at least ``(c0 + c1 - L) / 2`` (``c0``, ``c1`` the ends' clearances, ``L``
a bound on the relative motion), and where that bound is low enough to matter a golden-section
search finds the exact minimum. The scan is continuous, not sampled.

Work stays small for large shows: samples go in chunks, and per chunk a drone's box of
positions and an obstacle's box (its solid over the chunk's anchor positions) bound the pair's
clearance from below; only pairs whose bound is below a threshold are computed. The threshold
is the warning distance (every pair closer than it is exact, for the hotspots); when no pair
comes that close it grows until the closest pair is found, so the minimum is exact too.

Samples where a drone is landed or crashed (a wreck) do not count, nor intervals with both ends
so: parked drones are not near misses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.obstacles import ObstacleSet, label, obstacles_from_json, surface
from planner.recording import DroneState, Recording

#: samples per chunk of the scan
CHUNK_SAMPLES = 64
#: golden-section steps refining an interval's minimum: the bracket shrinks to 0.618^n of it
REFINE_STEPS = 60
_GOLDEN = 0.3819660112501051
#: pair-chunk boxes beyond which the threshold grows, as a factor per pass
_GROWTH = 4.0


@dataclass(frozen=True)
class ObstacleHotspot:
    """A drone that came within the warning clearance of an obstacle, at its closest."""

    drone: int
    obstacle: int
    name: str  #: how people read the obstacle: "obstacle 2 (tower)"
    t_s: float
    place_m: tuple[float, float, float]  #: the drone's position then
    clearance_m: float


@dataclass(frozen=True)
class Clearance:
    """The show's closest drone–obstacle clearance and every pair below the warning one.

    ``hotspots`` are sorted closest first, at most the ``max_hotspots`` asked for;
    ``hotspots_total`` counts them all. ``closest`` is None when no drone ever flew.
    """

    closest: ObstacleHotspot | None
    hotspots: tuple[ObstacleHotspot, ...]
    hotspots_total: int


def obstacle_clearance(recording: Recording, drone_radius_m: float, warning_m: float,
                       max_hotspots: int = 1000) -> Clearance | None:
    """The clearance of every drone to every obstacle of ``recording`` (see the module
    docstring); None when the recording has no obstacles."""
    world = obstacles_from_json(recording.meta.get("obstacles"))
    if not world:
        return None
    obstacles = ObstacleSet(world)
    threshold = warning_m
    while True:
        best, when, bound = _pair_minima(recording, obstacles, drone_radius_m, threshold)
        if np.isfinite(best).any() or not np.isfinite(bound):
            break
        threshold = max(bound + warning_m, _GROWTH * threshold)  # nobody that close: wider
    spots = []
    order = np.argsort(best, axis=None, kind="stable")
    for flat in order[:max(max_hotspots, 1)].tolist():
        i, k = divmod(flat, len(obstacles))
        if not np.isfinite(best[i, k]):
            break
        spots.append(_hotspot(recording, world, i, k, float(when[i, k]), float(best[i, k])))
    closest = spots[0] if spots else None
    below = [h for h in spots if h.clearance_m < warning_m][:max_hotspots]
    return Clearance(closest, tuple(below), int(np.count_nonzero(best < warning_m)))


def _hotspot(recording: Recording, world: tuple, i: int, k: int, t_s: float,
             clearance_m: float) -> ObstacleHotspot:
    place = [float(np.interp(t_s, recording.t, recording.pos[:, i, c])) for c in range(3)]
    return ObstacleHotspot(i, k, label(world[k], k), t_s, (place[0], place[1], place[2]),
                           clearance_m)


def _pair_minima(recording: Recording, obstacles: ObstacleSet, r: float, threshold: float
                 ) -> tuple[np.ndarray, np.ndarray, float]:
    """Each (drone, obstacle) pair's minimum clearance (N, K) and its time (N, K), and the
    least lower bound (m) of the pair-chunks left out (inf: none, and then every pair is
    exact). With some left out, only minima below ``threshold`` are kept (exact), the others
    are inf; drones that never fly are inf."""
    n, k = recording.n_drones, len(obstacles)
    best = np.full((n, k), np.inf)
    when = np.full((n, k), np.nan)
    left_out = np.inf
    ext_lo, ext_hi = obstacles.extent()
    down = (recording.state == DroneState.LANDED) | (recording.state == DroneState.CRASHED)
    last = recording.n_samples - 1
    for s0 in range(0, max(last, 1), CHUNK_SAMPLES):
        s1 = min(s0 + CHUNK_SAMPLES, last)
        t = recording.t[s0:s1 + 1]
        pos = recording.pos[s0:s1 + 1].astype(np.float64)  # (C, N, 3)
        anchors = obstacles.anchors(t)  # (C, K, 3)
        off = down[s0:s1 + 1]
        flying = ~off.all(axis=0)
        lo_o, hi_o = anchors.min(axis=0) + ext_lo, anchors.max(axis=0) + ext_hi
        lo_d, hi_d = pos.min(axis=0), pos.max(axis=0)
        gap = np.maximum(np.maximum(lo_o[None] - hi_d[:, None], lo_d[:, None] - hi_o[None]), 0)
        bound = np.linalg.norm(gap, axis=2) - r  # (N, K): no clearance in the chunk is lower
        near = (bound < threshold) & flying[:, None]
        left_out = min(left_out, float(bound[~near & flying[:, None]].min(initial=np.inf)))
        ii, kk = np.nonzero(near)
        if ii.size:
            _update(best, when, t, pos[:, ii], anchors[:, kk], off[:, ii], obstacles, ii, kk,
                    r, threshold)
    if np.isfinite(left_out):  # a pair left out of a chunk is exact only below the threshold
        best[best >= threshold] = np.inf
    return best, when, left_out


def _update(best: np.ndarray, when: np.ndarray, t: np.ndarray, pos: np.ndarray,
            anchors: np.ndarray, off: np.ndarray, obstacles: ObstacleSet, ii: np.ndarray,
            kk: np.ndarray, r: float, threshold: float) -> None:
    """Lower ``best``/``when`` of pairs ``(ii, kk)`` (P,) to their minima over one chunk:
    drone positions and anchors (C, P, 3) at times ``t`` (C,), ``off`` (C, P) parked."""
    cyl, rad, height = obstacles.is_cylinder[kk], obstacles.radius_m[kk], obstacles.height_m[kk]
    rel = pos - anchors
    c = surface(rel, cyl, rad, height)[0] - r  # (C, P) clearance at the samples
    at_samples = np.where(off, np.inf, c)
    s = np.argmin(at_samples, axis=0)
    cols = np.arange(ii.size)
    value, at = at_samples[s, cols], t[s]
    if t.size > 1:
        both_off = off[:-1] & off[1:]
        motion = np.linalg.norm(np.diff(rel, axis=0), axis=2)  # (C-1, P) relative motion
        low = 0.5 * (c[:-1] + c[1:] - motion)
        si, pi = np.nonzero(~both_off & (low < threshold) & (low < np.minimum(c[:-1], c[1:])))
        if si.size:
            u, f = _golden_minimum(rel[si, pi], rel[si + 1, pi], cyl[pi], rad[pi], height[pi], r)
            t_min = t[si] + u * (t[si + 1] - t[si])
            # the lowest refined minimum of each pair: sort by value, keep each pair's first
            order = np.lexsort((f, pi))
            first = np.ones(order.size, dtype=bool)
            first[1:] = pi[order][1:] != pi[order][:-1]
            pick = order[first]
            lower = f[pick] < value[pi[pick]]
            value[pi[pick[lower]]] = f[pick[lower]]
            at[pi[pick[lower]]] = t_min[pick[lower]]
    better = value < best[ii, kk]
    best[ii[better], kk[better]] = value[better]
    when[ii[better], kk[better]] = at[better]


def _golden_minimum(rel0: np.ndarray, rel1: np.ndarray, cyl: np.ndarray, rad: np.ndarray,
                    height: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """The minimum over ``u`` in [0, 1] of the clearance at ``rel0 + u (rel1 - rel0)``
    ((M, 3) each), by golden-section search (the clearance is convex in ``u``): where (M,)
    and how much (M,)."""
    step = rel1 - rel0

    def clearance(u: np.ndarray) -> np.ndarray:
        return surface(rel0 + u[:, None] * step, cyl, rad, height)[0] - r

    lo, hi = np.zeros(len(rel0)), np.ones(len(rel0))
    u1, u2 = lo + _GOLDEN, hi - _GOLDEN
    f1, f2 = clearance(u1), clearance(u2)
    for _ in range(REFINE_STEPS):
        left = f1 < f2  # the minimum lies in [lo, u2]; else in [u1, hi]
        hi, lo = np.where(left, u2, hi), np.where(left, lo, u1)
        new = np.where(left, lo + _GOLDEN * (hi - lo), hi - _GOLDEN * (hi - lo))
        f_new = clearance(new)
        u1, u2, f1, f2 = (np.where(left, new, u2), np.where(left, u1, new),
                          np.where(left, f_new, f2), np.where(left, f1, f_new))
    u = 0.5 * (lo + hi)
    return u, clearance(u)
