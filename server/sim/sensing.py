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

from client_api.protocol import Neighbour, ObstacleSeen, SensorReading
from server.sim.config import SensorConfig

_MASK64 = np.uint64(0xFFFFFFFFFFFFFFFF)
#: Chunk of observers whose (k, N) distance rows are computed at once (bounds the memory).
_CHUNK_CELLS = 4_000_000
# Salts separating the noise streams (relative position, velocity, surface point, distance).
_POS, _VEL, _POINT, _DIST = range(4)


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser on uint64 ``x``: a well-mixed 64-bit hash of each value."""
    with np.errstate(over="ignore"):
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return x ^ (x >> np.uint64(31))


def gaussian(seed: int, *keys: np.ndarray) -> np.ndarray:
    """Standard normal numbers, one per element of the broadcast integer ``keys``, each a
    deterministic function of ``seed`` and its keys (Box-Muller on two hashed uniforms)."""
    with np.errstate(over="ignore"):
        h = np.full(np.broadcast_shapes(*(np.shape(k) for k in keys)),
                    np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) & _MASK64, dtype=np.uint64)
        for key in keys:
            h = _mix(h ^ (np.asarray(key).astype(np.uint64) + np.uint64(0x632BE59BD9B4E019)))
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
    """The readings of drones ``ids`` as wire :class:`~client_api.protocol.SensorReading`s."""
    by_observer = np.split(np.arange(readings.observer.size),
                           np.searchsorted(readings.observer, np.arange(1, ids.size)))
    pos, vel, dist = (readings.rel_pos_m.tolist(), readings.rel_vel_mps.tolist(),
                      readings.distance_m.tolist())
    nbr = readings.neighbour.tolist()
    out = []
    for k, (d, rows) in enumerate(zip(ids.tolist(), by_observer, strict=True)):
        seen = []
        if readings.obstacle[k] >= 0:
            seen = [ObstacleSeen(obstacle=int(readings.obstacle[k]),
                                 point_m=tuple(readings.obstacle_point_m[k].tolist()),
                                 distance_m=float(readings.obstacle_distance_m[k]))]
        out.append(SensorReading(
            drone=d, sampled_at_s=readings.sampled_s, age_s=now_s - readings.sampled_s,
            radius_m=float(readings.radius_m[k]), obstacles=seen,
            neighbours=[Neighbour(id=nbr[r], position_m=tuple(pos[r]), velocity_mps=tuple(vel[r]),
                                  distance_m=dist[r]) for r in rows.tolist()]))
    return out
