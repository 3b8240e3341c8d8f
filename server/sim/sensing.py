"""On-board sensing: what each drone's own sensors see, from snapshots of the fleet.

At the first physics step at or after each multiple of ``1 / rate_hz`` seconds of show time
:meth:`Sensors.snapshot` copies the fleet's positions and velocities (and the time); a reading
(:meth:`Sensors.read`) is computed from the last snapshot, so it is at most one sensor period
old (one physics step, if that is longer) and never waits for the radio link.

Noise is counter-based: the Gaussian error of one number is a hash of (seed, snapshot index,
observer, observed object, axis), so a reading does not depend on which drones were read
before it or how often (reading the same snapshot twice gives the same numbers), and the
whole batch of observers is computed with array operations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from client_api.protocol import ObstacleSeen, SensorReading
from server.sim.config import SensorConfig

_M64 = 0xFFFFFFFFFFFFFFFF
_GOLDEN = 0x9E3779B97F4A7C15
_KEY_ADD = 0x632BE59BD9B4E019
#: Chunk of observers whose (k, N) distance rows are computed at once (bounds the memory).
_CHUNK_CELLS = 4_000_000
# Salts separating the noise streams (relative position, velocity, surface point, distance).
_POS, _VEL, _POINT, _DIST = range(4)


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser on uint64 ``x``: a well-mixed 64-bit hash of each value (uint64
    arithmetic wraps modulo 2**64)."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def _mix_int(x: int) -> int:
    """:func:`_mix` of one value as a Python int in [0, 2**64)."""
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _M64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _M64
    return x ^ (x >> 31)


def gaussian(seed: int, *keys: np.ndarray | int) -> np.ndarray:
    """Standard normal numbers, one per element of the broadcast integer ``keys``, each a
    deterministic function of ``seed`` and its keys (Box-Muller on two hashed uniforms).

    The leading scalar keys (salt, snapshot index) are hashed once as Python ints and only the
    array keys element-wise, so a reading of one drone costs a few array operations."""
    shape = np.broadcast_shapes(*(np.shape(k) for k in keys))
    h0 = (seed * _GOLDEN) & _M64
    rest = list(keys)
    while rest and np.ndim(rest[0]) == 0:
        h0 = _mix_int(h0 ^ ((int(rest.pop(0)) + _KEY_ADD) & _M64))
    with np.errstate(over="ignore"):
        h = np.full(shape, h0, dtype=np.uint64)
        for key in rest:
            h = _mix(h ^ (np.asarray(key).astype(np.uint64) + np.uint64(_KEY_ADD)))
        u1 = ((h >> np.uint64(11)).astype(np.float64) + 0.5) / 2.0 ** 53
        u2 = ((_mix(h) >> np.uint64(11)).astype(np.float64) + 0.5) / 2.0 ** 53
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


@dataclass(frozen=True)
class Readings:
    """Readings of k observers from one snapshot taken at ``sampled_s``.

    Neighbours, flattened over observers: ``observer`` (m,) index into the observers,
    ``neighbour`` (m,) drone ids, ``rel_pos_m`` / ``rel_vel_mps`` (m, 3) the neighbour minus the
    observer, ``distance_m`` (m,) the measured range. Obstacles, one row per observer:
    ``obstacle`` (k,) index into the world's obstacles (-1: none within the radius),
    ``obstacle_point_m`` (k, 3) the closest surface point relative to the observer,
    ``obstacle_distance_m`` (k,) the measured distance to it.
    """

    sampled_s: float
    radius_m: np.ndarray
    observer: np.ndarray
    neighbour: np.ndarray
    rel_pos_m: np.ndarray
    rel_vel_mps: np.ndarray
    distance_m: np.ndarray
    obstacle: np.ndarray
    obstacle_point_m: np.ndarray
    obstacle_distance_m: np.ndarray


class Sensors:
    """The fleet's on-board sensors: the snapshot schedule and the readings taken from it."""

    def __init__(self, config: SensorConfig, n: int, seed: int) -> None:
        self.config = config
        self.period_s = 1.0 / config.rate_hz
        self.seed = seed
        self.pos = np.zeros((n, 3))
        self.vel = np.zeros((n, 3))
        self.sampled_s = 0.0
        self.index = -1  # snapshots taken so far - 1
        self.next_s = 0.0

    def snapshot(self, t_s: float, pos: np.ndarray, vel: np.ndarray) -> None:
        """Take the snapshot due at ``t_s`` (the fleet's (N, 3) positions and velocities)."""
        np.copyto(self.pos, pos)
        np.copyto(self.vel, vel)
        self.sampled_s = t_s
        self.index += 1
        self.next_s = (math.floor(t_s / self.period_s + 1e-9) + 1) * self.period_s

    def read(self, ids: np.ndarray, radius_m: np.ndarray, nearest) -> Readings:
        """Readings of drones ``ids`` (k,) within ``radius_m`` (k,) metres each.

        ``nearest(points)`` gives the nearest obstacle surfaces of (k, 3) points at the
        snapshot's time (:meth:`server.sim.engine.Engine.closest_obstacle`). A neighbour is
        in range when its true distance is within the radius; the noise applies to what is
        measured of it.
        """
        cfg, n = self.config, self.pos.shape[0]
        observers, neighbours = [], []
        chunk = max(1, _CHUNK_CELLS // max(n, 1))
        for lo in range(0, ids.size, chunk):  # chunks of observers, not one per drone
            sub = ids[lo:lo + chunk]
            d = np.linalg.norm(self.pos[None, :, :] - self.pos[sub, None, :], axis=2)
            d[np.arange(sub.size), sub] = np.inf  # a drone does not see itself
            o, j = np.nonzero(d <= radius_m[lo:lo + chunk, None])
            observers.append(o + lo)
            neighbours.append(j)
        o = np.concatenate(observers) if observers else np.empty(0, np.intp)
        j = np.concatenate(neighbours) if neighbours else np.empty(0, np.intp)
        me = ids[o]
        axis = np.arange(3)[None, :]
        keys = (self.index, me[:, None], j[:, None], axis)
        rel_pos = self.pos[j] - self.pos[me] + cfg.position_noise_m * gaussian(
            self.seed, _POS, *keys)
        rel_vel = self.vel[j] - self.vel[me] + cfg.velocity_noise_mps * gaussian(
            self.seed, _VEL, *keys)
        near = nearest(self.pos[ids])
        seen = near.distance_m <= radius_m
        point = np.where(seen[:, None], near.point_m - self.pos[ids], np.nan)
        point += cfg.position_noise_m * gaussian(self.seed, _POINT, self.index, ids[:, None],
                                                 axis)
        dist = np.where(seen, near.distance_m, np.inf)
        dist = dist + cfg.distance_noise_m * gaussian(self.seed, _DIST, self.index, ids)
        return Readings(self.sampled_s, radius_m, o, j, rel_pos, rel_vel,
                        np.linalg.norm(rel_pos, axis=1), np.where(seen, near.obstacle, -1),
                        point, dist)


def to_wire(ids: np.ndarray, readings: Readings, now_s: float) -> list[SensorReading]:
    """The readings of drones ``ids`` as wire :class:`~client_api.protocol.SensorReading`s.

    The neighbour columns are converted to flat Python lists once for all observers and cut
    per observer (``readings.observer`` is sorted), and the readings are built without
    re-validation (the engine's own numbers): no Python container per neighbour is made here
    (so none for the garbage collector to scan either);
    :attr:`SensorReading.neighbours` builds its records only when a script reads them.
    """
    cut = np.searchsorted(readings.observer, np.arange(ids.size + 1)).tolist()
    nbr, dist = readings.neighbour.tolist(), readings.distance_m.tolist()
    pos, vel = readings.rel_pos_m.ravel().tolist(), readings.rel_vel_mps.ravel().tolist()
    obstacle, radius = readings.obstacle.tolist(), readings.radius_m.tolist()
    point, gap = readings.obstacle_point_m.tolist(), readings.obstacle_distance_m.tolist()
    out = []
    for k, d in enumerate(ids.tolist()):
        lo, hi = cut[k], cut[k + 1]
        seen = [] if obstacle[k] < 0 else [ObstacleSeen.model_construct(
            obstacle=obstacle[k], point_m=tuple(point[k]), distance_m=gap[k])]
        out.append(SensorReading.model_construct(
            drone=d, sampled_at_s=readings.sampled_s, age_s=now_s - readings.sampled_s,
            radius_m=radius[k], neighbour_ids=nbr[lo:hi],
            neighbour_positions_m=pos[3 * lo:3 * hi], neighbour_velocities_mps=vel[3 * lo:3 * hi],
            neighbour_distances_m=dist[lo:hi],
            obstacles=seen))
    return out
