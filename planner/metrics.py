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
* **speed and acceleration extremes** against the limits: see :mod:`planner.envelope`
  (from the recorded velocity; acceleration sustained over a window and over one interval).
* **jerk**: the difference of consecutive accelerations ``(v[k+1] - v[k]) / dt`` over the
  mean interval, from the recorded velocity.
* **smoothness**: the squared-jerk integral ``sum |jerk|^2 dt`` per drone, m^2/s^5, averaged
  over drones (lower is smoother; minimum-jerk trajectories minimise exactly this).
* **energy**: see :class:`EnergyModel`.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from planner.chunks import flight_chunks
from planner.collision import PairApproaches, min_separation_timeline, parked_mask
from planner.envelope import Envelope, EnvelopeScan
from planner.limits import DroneLimits, ScoringParams
from planner.recording import DroneState, Recording
from planner.risk import log10_p_coll_gaussian, p_coll_seed

#: A drone faster than this (m/s) between two samples counts as moving (for mission time).
MOVING_SPEED_MPS = 0.1
STANDARD_GRAVITY_MPS2 = 9.80665
DEFAULT_LIMITS = DroneLimits()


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
    mean_squared_jerk_integral: float  # m^2/s^5, mean over drones
    energy_wh: np.ndarray  # (N,)
    speed_max_per_sample_mps: np.ndarray  # (T,) fastest alive drone at each sample
    envelope: Envelope  # the limit checks, per drone: their peaks, speed_ok and accel_ok


def _norm(v: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (size 3), float32 in, float32 out."""
    return np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2 + v[..., 2] ** 2)


def flight_metrics(recording: Recording, limits: DroneLimits = DEFAULT_LIMITS,
                   energy: EnergyModel = DEFAULT_ENERGY) -> FlightMetrics:
    """Distances, timing, speed/acceleration extremes (the :class:`~planner.envelope.Envelope`),
    smoothness and energy of a recording, in one pass over it (float32 arithmetic per sample,
    float64 accumulation per drone)."""
    n, n_samples, t = recording.n_drones, recording.n_samples, recording.t
    path = np.zeros(n)
    jerk_sq = np.zeros(n)
    energy_j = np.zeros(n)
    moving = np.zeros(max(n_samples - 1, 0), dtype=bool)
    speed_max = np.zeros(n_samples)
    scan = EnvelopeScan(recording)
    # Consecutive chunks share at least two samples: every interval and jerk stencil lies in
    # one; each chunk counts those that start before its own_end.
    for chunk in flight_chunks(recording, max(scan.overlap, 2)):
        scan.add(chunk)
        k0, vel = chunk.k0, chunk.vel
        speed = _norm(vel)
        speed_max[k0:chunk.k1] = speed.max(axis=1, initial=0.0)
        dt = np.diff(chunk.t).astype(np.float32)
        own = min(chunk.own_end - k0, dt.size)  # intervals
        if own == 0:
            continue
        step = _norm(chunk.pos[1:own + 1] - chunk.pos[:own])
        path += step.sum(axis=0, dtype=np.float64)
        moving[k0:k0 + own] = (step > MOVING_SPEED_MPS * dt[:own, None]).any(axis=1)
        power = energy.power_w(vel[:own], speed[:own]) * ~chunk.grounded[:own]
        energy_j += np.einsum("tn,t->n", power, dt[:own], dtype=np.float64)
        stencils = min(own, dt.size - 1)
        if stencils > 0:
            acc = np.diff(vel[:stencils + 2], axis=0) / dt[:stencils + 1, None, None]
            dt_mid = 0.5 * (dt[1:stencils + 1] + dt[:stencils])
            jerk = np.diff(acc, axis=0) / dt_mid[:, None, None]
            jerk_sq += np.einsum("tn,t->n", _norm(jerk) ** 2, dt_mid, dtype=np.float64)
    hits = np.flatnonzero(moving)
    return FlightMetrics(
        path_length_m=path,
        makespan_m=float(path.max(initial=0.0)),
        total_distance_m=float(path.sum()),
        mean_distance_m=float(path.mean()) if n else 0.0,
        mission_time_s=float(t[hits[-1] + 1] - t[hits[0]]) if hits.size else 0.0,
        max_speed_mps=float(speed_max.max(initial=0.0)),
        mean_squared_jerk_integral=float(jerk_sq.mean()) if n else 0.0,
        energy_wh=energy_j / 3600.0,
        speed_max_per_sample_mps=speed_max,
        envelope=scan.envelope(limits),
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


#: Hotspot classes, most severe first: contact (``d_min <= 2 * drone_radius``), inside the
#: seed model's cap (``d_min <= d_safe``), closer than the warning distance.
Severity = Literal["collision", "below_d_safe", "below_warning"]
HOTSPOT_SEVERITIES: tuple[Severity, ...] = get_args(Severity)
#: How each class reads for people.
SEVERITY_LABELS = {
    "collision": "collision",
    "below_d_safe": "closer than d_safe",
    "below_warning": "closer than the warning distance",
}


def hotspot_severity(d_min_m: np.ndarray, params: ScoringParams) -> np.ndarray:
    """(k,) index into :data:`HOTSPOT_SEVERITIES` of each distance (m) below the warning
    distance: 0 contact, 1 at or below d_safe, 2 otherwise."""
    d = np.asarray(d_min_m, dtype=np.float64)
    return np.where(d <= 2.0 * params.drone_radius_m, 0, np.where(d <= params.d_safe_m, 1, 2))


@dataclass(frozen=True)
class Hotspot:
    """A pair closer than the warning distance: where and when, how close, how risky, and its
    class (one of :data:`HOTSPOT_SEVERITIES`)."""

    i: int
    j: int
    t_s: float
    place_m: tuple[float, float, float]
    distance_m: float
    p_coll: float
    log10_p_coll_gaussian: float
    severity: Severity


def hotspots(approaches: PairApproaches, params: ScoringParams,
             limit: int | None = None,
             collided: Iterable[tuple[int, int]] = ()) -> list[Hotspot]:
    """Pairs with d_min below ``params.warning_distance_m``, most severe first: by class
    (collision, below d_safe, below the warning distance), then closest first, then
    earliest; at most ``limit`` of them.  ``collided``: pairs (i < j) the simulator saw
    collide (a COLLISION event), which are collisions whatever their sampled distance."""
    near = approaches.d_min_m < params.warning_distance_m
    d = approaches.d_min_m[near]
    p = p_coll_seed(d, params)
    log_g = log10_p_coll_gaussian(d, params)
    i, j, t, place = (approaches.i[near], approaches.j[near], approaches.t_s[near],
                      approaches.place_m[near])
    rank = hotspot_severity(d, params)
    hit = {(min(a, b), max(a, b)) for a, b in collided}
    if hit:
        rank[[(int(a), int(b)) in hit for a, b in zip(i, j, strict=True)]] = 0
    order = np.lexsort((t, d, rank))[:limit]
    return [Hotspot(int(i[k]), int(j[k]), float(t[k]), tuple(float(x) for x in place[k]),
                    float(d[k]), float(p[k]), float(log_g[k]), HOTSPOT_SEVERITIES[rank[k]])
            for k in order]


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
