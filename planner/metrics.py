"""Flight metrics of a recording: distances, timing, speed and acceleration against the limits,
smoothness, energy, completion, hotspots and timelines.

All functions read a :class:`~planner.recording.Recording` and work through it in time chunks
so memory stays O(N * chunk) even for record-size shows.  Samples after a drone crashed are
left out of speed, acceleration, jerk and energy (a falling wreck is not flying).

Definitions (SI units throughout):

* **path length** of a drone: sum over intervals of ``|p[k+1] - p[k]|`` (linear motion between
  samples, as everywhere in scoring); **makespan** ``J`` is the longest path length.
* **mission time**: from the start of the first interval in which any drone moves faster than
  :data:`MOVING_SPEED_MPS` to the end of the last such interval.
* **acceleration** ``(v[k+1] - v[k]) / dt`` and **jerk** (the difference of consecutive
  accelerations over the mean interval), both from the recorded velocity; the maximum
  acceleration is taken over intervals where the drone is airborne at both ends (not LANDED,
  not CRASHED), so a touchdown is not counted as a manoeuvre.
* **smoothness**: the squared-jerk integral ``sum |jerk|^2 dt`` per drone, m^2/s^5, averaged
  over drones (lower is smoother; minimum-jerk trajectories minimise exactly this).
* **energy**: see :class:`EnergyModel`.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from planner.collision import PairApproaches, min_separation_timeline, parked_mask
from planner.limits import DroneLimits, ScoringParams
from planner.recording import DroneState, Recording
from planner.risk import log10_p_coll_gaussian, p_coll_seed

#: A drone faster than this (m/s) between two samples counts as moving (for mission time).
MOVING_SPEED_MPS = 0.1
#: Elements (samples x drones) processed per time chunk.
_CHUNK_ELEMENTS = 2_000_000
STANDARD_GRAVITY_MPS2 = 9.80665
DEFAULT_LIMITS = DroneLimits()
#: How far a *flown* drone may exceed its limits before the report says it broke them. The
#: limits bound the commanded setpoints; a quadrotor tracking them overshoots a little: its
#: speed by under 5 %, and its acceleration for ~0.1-0.2 s after each step of the trapezoid's
#: acceleration while it tilts — under 1.8x on a straight goto (asserted in
#: tests/sim/test_vehicles.py), about 1.84x at a 90-degree corner (examples/lit_square.py).
#: A sampled plan meets the limits themselves.
SPEED_TRACKING_ALLOWANCE = 1.05
ACCEL_TRACKING_ALLOWANCE = 2.0


@dataclass(frozen=True)
class EnergyModel:
    """Electrical power of a light-show quadrotor while its motors run (W):

    ``P = hover_power_w + 0.5 * air_density * drag_area * |v|^3 + mass * g * max(v_z, 0) /
    climb_efficiency``: hover power, parasitic drag power, and the extra power to gain height.
    Induced-power savings in forward flight are ignored (a conservative estimate).  Defaults
    are those of a ~350 g show drone hovering on about 45 W.  Energy is the integral of P over
    the samples where the motors run (any state but LANDED and CRASHED), in watt-hours.
    """

    hover_power_w: float = 45.0
    mass_kg: float = 0.35
    drag_area_m2: float = 0.015
    air_density_kgpm3: float = 1.225
    climb_efficiency: float = 0.6

    def power_w(self, vel: np.ndarray, speed: np.ndarray | None = None) -> np.ndarray:
        """Power (W) at velocities vel (..., 3) m/s (``speed``: their norms, if known)."""
        speed = np.sqrt(np.einsum("...k,...k->...", vel, vel)) if speed is None else speed
        climb = np.maximum(vel[..., 2], 0.0)
        return (self.hover_power_w + 0.5 * self.air_density_kgpm3 * self.drag_area_m2 * speed ** 3
                + self.mass_kg * STANDARD_GRAVITY_MPS2 * climb / self.climb_efficiency)


DEFAULT_ENERGY = EnergyModel()


@dataclass(frozen=True)
class FlightMetrics:
    """Per-show kinematic figures (see the module docstring for definitions)."""

    path_length_m: np.ndarray  # (N,)
    makespan_m: float
    total_distance_m: float
    mean_distance_m: float
    mission_time_s: float
    max_speed_mps: float
    max_horizontal_speed_mps: float
    max_climb_mps: float
    max_descent_mps: float
    max_accel_mps2: float
    speed_ok: bool  # horizontal, climb and descent speeds within DroneLimits (+ allowance)
    accel_ok: bool  # acceleration within DroneLimits (+ the tracking allowance)
    mean_squared_jerk_integral: float  # m^2/s^5, mean over drones
    energy_wh: np.ndarray  # (N,)
    speed_max_per_sample_mps: np.ndarray  # (T,) fastest alive drone at each sample


def _time_chunks(n_samples: int, n_drones: int) -> Iterator[tuple[int, int]]:
    """Sample ranges [k0, k1) covering 0..n_samples; consecutive ranges share two samples,
    so every interval and every three-sample (jerk) stencil lies wholly inside one range."""
    step = max(3, _CHUNK_ELEMENTS // max(n_drones, 1))
    k0 = 0
    while True:
        k1 = min(n_samples, k0 + step)
        yield k0, k1
        if k1 >= n_samples:
            return
        k0 = k1 - 2


def _norm(v: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (size 3), float32 in, float32 out."""
    return np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2 + v[..., 2] ** 2)


def flight_metrics(recording: Recording, limits: DroneLimits = DEFAULT_LIMITS,
                   energy: EnergyModel = DEFAULT_ENERGY) -> FlightMetrics:
    """Distances, timing, speed/acceleration extremes, smoothness and energy of a recording,
    in one pass over it (float32 arithmetic per sample, float64 accumulation per drone)."""
    n, n_samples, t = recording.n_drones, recording.n_samples, recording.t
    path = np.zeros(n)
    jerk_sq = np.zeros(n)
    energy_j = np.zeros(n)
    moving = np.zeros(max(n_samples - 1, 0), dtype=bool)
    speed_max = np.zeros(n_samples)
    max_h = max_up = max_down = max_acc = 0.0
    for k0, k1 in _time_chunks(n_samples, n):
        pos, vel = recording.pos[k0:k1], recording.vel[k0:k1]
        state = recording.state[k0:k1]
        crashed = state == DroneState.CRASHED
        if crashed.any():
            vel = np.where(crashed[..., None], np.float32(0), vel)
        speed = _norm(vel)
        speed_max[k0:k1] = speed.max(axis=1, initial=0.0)
        max_h = max(max_h, float(np.hypot(vel[..., 0], vel[..., 1]).max(initial=0.0)))
        max_up = max(max_up, float(vel[..., 2].max(initial=0.0)))
        max_down = max(max_down, float((-vel[..., 2]).max(initial=0.0)))
        dt = np.diff(t[k0:k1]).astype(np.float32)
        if dt.size == 0:
            continue
        # Intervals: the chunk's last interval is the next chunk's first; count it there.
        own = dt.size if k1 == n_samples else dt.size - 1
        step = _norm(pos[1:own + 1] - pos[:own])
        path += step.sum(axis=0, dtype=np.float64)
        moving[k0:k0 + own] = (step > MOVING_SPEED_MPS * dt[:own, None]).any(axis=1)
        motors_on = ~crashed[:own] & (state[:own] != DroneState.LANDED)
        power = energy.power_w(vel[:own], speed[:own]) * motors_on
        energy_j += np.einsum("tn,t->n", power, dt[:own], dtype=np.float64)
        acc = np.diff(vel, axis=0) / dt[:, None, None]
        # Acceleration counts only while airborne at both ends: touching down (or being put
        # down on the ground) stops a drone in one sample, which is contact, not flight.
        airborne = ~crashed & (state != DroneState.LANDED)
        max_acc = max(max_acc, float(np.where(airborne[1:] & airborne[:-1], _norm(acc),
                                              np.float32(0)).max(initial=0.0)))
        if dt.size >= 2:
            dt_mid = 0.5 * (dt[1:] + dt[:-1])
            jerk = np.diff(acc, axis=0) / dt_mid[:, None, None]
            jerk_sq += np.einsum("tn,t->n", _norm(jerk) ** 2, dt_mid, dtype=np.float64)
    hits = np.flatnonzero(moving)
    allowance = SPEED_TRACKING_ALLOWANCE
    speed_ok = (max_h <= limits.max_speed_horizontal_mps * allowance
                and max_up <= limits.max_speed_up_mps * allowance
                and max_down <= limits.max_speed_down_mps * allowance)
    return FlightMetrics(
        path_length_m=path,
        makespan_m=float(path.max(initial=0.0)),
        total_distance_m=float(path.sum()),
        mean_distance_m=float(path.mean()) if n else 0.0,
        mission_time_s=float(t[hits[-1] + 1] - t[hits[0]]) if hits.size else 0.0,
        max_speed_mps=float(speed_max.max(initial=0.0)),
        max_horizontal_speed_mps=max_h, max_climb_mps=max_up, max_descent_mps=max_down,
        max_accel_mps2=max_acc, speed_ok=speed_ok,
        accel_ok=max_acc <= limits.max_accel_mps2 * ACCEL_TRACKING_ALLOWANCE,
        mean_squared_jerk_integral=float(jerk_sq.mean()) if n else 0.0,
        energy_wh=energy_j / 3600.0,
        speed_max_per_sample_mps=speed_max,
    )


@dataclass(frozen=True)
class Completion:
    """Whether every drone ended within tolerance of its target; None when there are no
    targets.  ``distance_m`` (N,) is each drone's final distance to its target."""

    completed: bool | None
    not_completed: list[int]
    distance_m: np.ndarray | None


def completion(recording: Recording, tolerance_m: float,
               targets: np.ndarray | None = None) -> Completion:
    """Compare final positions with ``targets`` (N, 3) metres (default: recording.targets).
    A crashed drone never completes."""
    targets = recording.targets if targets is None else np.asarray(targets, dtype=np.float64)
    if targets is None:
        return Completion(None, [], None)
    if targets.shape != (recording.n_drones, 3):
        raise ValueError(f"targets must have shape ({recording.n_drones}, 3), "
                         f"got {targets.shape}")
    dist = np.linalg.norm(recording.pos[-1].astype(np.float64) - targets, axis=1)
    failed = (dist > tolerance_m) | (recording.state[-1] == DroneState.CRASHED)
    missing = [int(i) for i in np.flatnonzero(failed)]
    return Completion(not missing, missing, dist)


@dataclass(frozen=True)
class Hotspot:
    """A pair closer than the warning distance: where and when, how close, how risky."""

    i: int
    j: int
    t_s: float
    place_m: tuple[float, float, float]
    distance_m: float
    p_coll: float
    log10_p_coll_gaussian: float


def hotspots(approaches: PairApproaches, params: ScoringParams,
             limit: int | None = None) -> list[Hotspot]:
    """Pairs with d_min below ``params.warning_distance_m``, riskiest first (seed P_coll
    descending, ties by distance), at most ``limit`` of them."""
    near = approaches.d_min_m < params.warning_distance_m
    d = approaches.d_min_m[near]
    p = p_coll_seed(d, params)
    log_g = log10_p_coll_gaussian(d, params)
    order = np.lexsort((d, -p))[:limit]
    i, j, t, place = (approaches.i[near], approaches.j[near], approaches.t_s[near],
                      approaches.place_m[near])
    return [Hotspot(int(i[k]), int(j[k]), float(t[k]), tuple(float(x) for x in place[k]),
                    float(d[k]), float(p[k]), float(log_g[k])) for k in order]


@dataclass(frozen=True)
class Timeline:
    """Binned series for plots: at most ``max_points`` bins, each starting at ``t_s``.

    ``min_separation_m``: the nearest-pair distance at the bin's first sample, lowered to the
    continuous closest approach of any pair whose closest approach falls in the bin (so every
    dip below the approach cutoff shows exactly where it happened; in between it is sampled);
    speeds (m/s): median and 90th percentile over alive drones at the bin's first sample, and
    the largest speed in the bin."""

    t_s: np.ndarray
    min_separation_m: np.ndarray
    speed_p50_mps: np.ndarray
    speed_p90_mps: np.ndarray
    speed_max_mps: np.ndarray


def timeline(recording: Recording, approaches: PairApproaches,
             metrics: FlightMetrics | None = None, max_points: int = 500) -> Timeline:
    """Downsampled minimum-separation and speed series of a recording (``metrics``: the
    :func:`flight_metrics` of the same recording, computed if not given)."""
    metrics = flight_metrics(recording) if metrics is None else metrics
    n_samples = recording.n_samples
    starts = np.unique(np.linspace(0, n_samples, min(max_points, n_samples),
                                   endpoint=False).astype(np.intp))
    alive = recording.state != DroneState.CRASHED
    sep = min_separation_timeline(recording.t, recording.pos, starts, alive,
                                  parked_mask(recording))
    bin_of_approach = np.searchsorted(recording.t[starts], approaches.t_s, side="right") - 1
    np.minimum.at(sep, np.maximum(bin_of_approach, 0), approaches.d_min_m)
    speed_max = np.maximum.reduceat(metrics.speed_max_per_sample_mps, starts)
    speed = _norm(recording.vel[starts]).astype(np.float64)
    speed[~alive[starts]] = np.nan
    with warnings.catch_warnings():  # a frame with every drone crashed has no percentile
        warnings.simplefilter("ignore", RuntimeWarning)
        p50, p90 = (np.nan_to_num(np.nanpercentile(speed, q, axis=1)) if speed.shape[1]
                    else np.zeros(starts.size) for q in (50, 90))
    return Timeline(recording.t[starts], sep, p50, p90, speed_max)
