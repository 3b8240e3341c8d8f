"""Settings of one simulated show: drones, clock, flight envelope, radio link, disturbances,
obstacles.

Every field has a working default, so ``EngineConfig()`` is a valid one-drone show.
:meth:`EngineConfig.from_env` reads the ``SHOWLAB_*`` variables a student's ``showlab run`` or
a plain ``python script.py`` sets. Units are SI and named (``_s``, ``_m``, ``_hz``).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from planner.ground import HOME_SPACING_M, grid_half_extent_m, ground_grid
from planner.limits import DroneLimits, Geofence
from planner.obstacles import Cylinder, Obstacle, ObstacleSet, Sphere, label
from server.sim.obstacle_field import ObstacleField

Fidelity = Literal["dynamic", "kinematic"]

#: Physics rate used when ``physics_rate_hz`` is not given, per fidelity (Hz). The rigid-body
#: model needs 200 Hz for its motor lag and attitude loop. The kinematic model ends every
#: step at the setpoint of the step's end, exact at any step, so it steps at the record rate,
#: and never coarser than this.
DEFAULT_PHYSICS_RATE_HZ: dict[str, float] = {"dynamic": 200.0, "kinematic": 25.0}


class _Settings(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class LinkConfig(_Settings):
    """The TDMA radio link between the ground station and the drones.

    A frame is one beacon slot (the ground station's) followed by one slot per drone, so it
    lasts ``(n_drones + 1) * slot_s``. ``loss_prob`` is the long-run probability that a packet
    (either direction) is lost. With ``loss_model="gilbert_elliott"`` losses come in bursts:
    each drone's channel is a two-state Markov chain, every packet of a bad channel is lost
    and none of a good one, the mean burst is ``burst_length_packets`` and the share of time
    in the bad state is ``loss_prob``.
    """

    slot_s: float = Field(0.001, gt=0, description="length of one TDMA slot, seconds")
    latency_s: float = Field(0.002, ge=0, description="delivery delay after the slot, seconds")
    loss_prob: float = Field(0.0, ge=0, le=1, description="probability a packet is lost")
    loss_model: Literal["bernoulli", "gilbert_elliott"] = "bernoulli"
    burst_length_packets: float = Field(5.0, ge=1, description="mean Gilbert-Elliott burst")
    max_retries: int = Field(5, ge=0, description="resends of a lost command before it fails")
    failsafe_timeout_s: float | None = Field(
        None, gt=0, description="silence before a drone fails safe; None: see failsafe_timeout")
    failsafe_hover_s: float = Field(2.0, ge=0, description="hover before a failsafe landing")

    def frame_s(self, n_drones: int) -> float:
        """Seconds one TDMA frame lasts for ``n_drones`` drones (beacon slot included)."""
        return (n_drones + 1) * self.slot_s

    def failsafe_timeout(self, n_drones: int) -> float:
        """Seconds of silence after which a drone fails safe.

        The default is ``max(3 s, 10 frames)``: however large the show, a drone gives up only
        after missing at least ten beacons in a row, which a working link almost never does
        (with 30 % loss, 6e-6 per drone per frame; a 3-frame timeout would trip 2.7 % of the
        drones every frame of a 1000-drone show).
        """
        if self.failsafe_timeout_s is not None:
            return self.failsafe_timeout_s
        return max(3.0, 10.0 * self.frame_s(n_drones))


class DisturbanceConfig(_Settings):
    """Wind (steady plus gusts) and position-sensor noise; everything is off by default."""

    wind_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std_mps: float = Field(0.0, ge=0, description="standard deviation of gusts, m/s")
    gust_time_constant_s: float = Field(2.0, gt=0, description="correlation time of gusts, s")
    sensor_noise_m: float = Field(0.0, ge=0, description="std of position noise per axis, m")

    @property
    def active(self) -> bool:
        return any(w != 0 for w in self.wind_mps) or self.gust_std_mps > 0


class SensorConfig(_Settings):
    """Each drone's on-board sensing (:meth:`server.sim.engine.Engine.sense`).

    Every ``1 / rate_hz`` seconds of show time the sensors take a snapshot; a reading is that
    snapshot, so it is at most one sensor period old. Within ``radius_m`` a drone sees its
    neighbours (relative position and velocity) and the nearest obstacle surface (closest
    point and distance). The noise is Gaussian, independent per axis, per observed object and
    per snapshot, and seeded by the show's seed (the same snapshot read twice is the same).
    """

    radius_m: float = Field(10.0, gt=0, description="sensor range, metres")
    rate_hz: float = Field(20.0, gt=0, description="snapshots per second of show time")
    position_noise_m: float = Field(
        0.05, ge=0, description="std per axis of a relative position and a surface point, m")
    velocity_noise_mps: float = Field(
        0.05, ge=0, description="std per axis of a relative velocity, m/s")
    distance_noise_m: float = Field(
        0.05, ge=0, description="std of an obstacle's measured distance, m")


class EngineConfig(_Settings):
    """One show's settings. ``EngineConfig()`` is a working one-drone dynamic show."""

    n_drones: int = Field(1, ge=1, le=100_000)
    seed: int = Field(0, ge=0)
    fidelity: Fidelity = "dynamic"
    physics_rate_hz: float | None = Field(
        None, gt=0,
        description="integration rate; None: 200 Hz dynamic, kinematic the record rate (>= 25 Hz)")
    record_rate_hz: float = Field(25.0, gt=0)
    time_limit_s: float = Field(600.0, gt=0)
    limits: DroneLimits = DroneLimits()
    geofence: Geofence = Geofence()
    link: LinkConfig = LinkConfig()
    disturbances: DisturbanceConfig = DisturbanceConfig()
    collision_radius_m: float = Field(0.15, gt=0)
    grid_spacing_m: float = Field(
        HOME_SPACING_M, gt=0, description="spacing of the landed start grid (off the 2 m "
        "warning distance, wide enough for a safe synchronized takeoff)")
    ground_impact_mps: float = Field(
        3.0, gt=0, description="touching the ground faster than this is a ground impact")
    realtime_factor: float | None = Field(
        None, gt=0, description="None: as fast as possible; 1.0: paced to the wall clock")
    battery_flight_time_s: float = Field(
        1200.0, gt=0, description="flight time on a full battery (drain is linear in it)")
    obstacles: tuple[Obstacle, ...] = Field(
        (), description="fixed obstacles (cylinders, spheres; static or moving on a path)")
    obstacle_field: ObstacleField | None = Field(
        None, description="a seeded random field of static obstacles, clear of the home grid")
    sensor: SensorConfig = SensorConfig()
    velocity_timeout_s: float = Field(
        0.5, gt=0, description="a drone in velocity mode that has had no setpoint for this "
        "long brakes to a hover at the acceleration limit")

    @model_validator(mode="after")
    def _record_no_faster_than_physics(self) -> EngineConfig:
        if self.record_rate_hz > 1.0 / self.physics_dt_s:
            raise ValueError(f"record_rate_hz {self.record_rate_hz:g} is faster than the physics "
                             f"({1.0 / self.physics_dt_s:g} Hz); samples are taken at physics "
                             "steps, so record at most that often")
        return self

    @model_validator(mode="after")
    def _home_grid_inside_the_geofence(self) -> EngineConfig:
        half_x, half_y = grid_half_extent_m(self.n_drones, self.grid_spacing_m)
        (x0, y0, _), (x1, y1, _) = self.geofence.min_xyz, self.geofence.max_xyz
        if -half_x < x0 or half_x > x1 or -half_y < y0 or half_y > y1:
            raise ValueError(
                f"the home grid of {self.n_drones} drones {self.grid_spacing_m:g} m apart spans "
                f"x +-{half_x:g} m, y +-{half_y:g} m, outside the geofence x {x0:g}..{x1:g} m, "
                f"y {y0:g}..{y1:g} m; widen the geofence or fly fewer drones")
        return self

    @model_validator(mode="after")
    def _obstacles_clear_of_the_home_grid(self) -> EngineConfig:
        """Places the obstacle field (so a field that does not fit is refused here) and checks
        that no fixed obstacle stands where a drone stands at 0 s (it would start inside)."""
        _ = self.world_obstacles
        if self.obstacles:
            near = ObstacleSet(self.obstacles).nearest(self.home_positions(), 0.0)
            d = int(np.argmin(near.distance_m))
            if near.distance_m[d] <= self.collision_radius_m:
                k = int(near.obstacle[d])
                gap = float(near.distance_m[d])
                where = "inside it" if gap <= 0 else f"{gap:.2f} m from its surface"
                raise ValueError(
                    f"{label(self.obstacles[k], k)} stands on the home grid at 0 s: drone {d} "
                    f"starts at {tuple(round(float(c), 2) for c in self.home_positions()[d])}, "
                    f"{where} (a drone needs more than its collision radius, "
                    f"{self.collision_radius_m:g} m); move the obstacle off the grid")
        return self

    @property
    def world_obstacles(self) -> tuple[Cylinder | Sphere, ...]:
        """Every obstacle of the show: ``obstacles``, then the field's (``field-0`` ...),
        placed clear of the home grid (the same settings give the same field)."""
        if self.obstacle_field is None:
            return self.obstacles
        half = grid_half_extent_m(self.n_drones, self.grid_spacing_m)
        return _with_field(self.obstacles, self.obstacle_field, half, self.collision_radius_m)

    @property
    def physics_dt_s(self) -> float:
        """Seconds per physics step."""
        rate = self.physics_rate_hz or DEFAULT_PHYSICS_RATE_HZ[self.fidelity]
        if self.physics_rate_hz is None and self.fidelity == "kinematic":
            rate = max(rate, self.record_rate_hz)
        return 1.0 / rate

    @property
    def failsafe_timeout_s(self) -> float:
        return self.link.failsafe_timeout(self.n_drones)

    def home_positions(self) -> np.ndarray:
        """(N,3) f64 start positions: the planner's home grid
        (:func:`planner.ground.ground_grid`) at ``grid_spacing_m``: a landed
        square grid centred at the origin, row-major (rows along y, columns along x, z = 0)."""
        return ground_grid(self.n_drones, self.grid_spacing_m)

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides: object
                 ) -> EngineConfig:
        """Build a config from ``SHOWLAB_*`` variables (unset ones keep their defaults).

        ``SHOWLAB_DRONES`` (int), ``SHOWLAB_SEED`` (int), ``SHOWLAB_FIDELITY``
        (dynamic|kinematic), ``SHOWLAB_LOSS`` (0..1), ``SHOWLAB_LATENCY_MS`` (ms),
        ``SHOWLAB_TIME_LIMIT`` (s). ``overrides`` win over the environment. A bad value raises
        ValueError naming the variable, the value and what is allowed.
        """
        env = os.environ if environ is None else environ
        fields: dict[str, object] = {}
        link: dict[str, object] = {}
        for var, (target, key, parse, scale) in _ENV_VARS.items():
            raw = env.get(var)
            if raw is None or raw.strip() == "":
                continue
            try:
                value = parse(raw.strip())
            except ValueError:
                raise ValueError(f"{var}={raw!r} is not valid: expected {_ENV_HELP[var]}") from None
            (link if target == "link" else fields)[key] = value * scale if scale else value
        if link:
            fields["link"] = LinkConfig(**link) if "link" not in overrides else overrides["link"]
        fields.update(overrides)
        try:
            return cls(**fields)
        except ValidationError as exc:
            problems = "; ".join(
                f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}" for err in exc.errors())
            raise ValueError(f"bad simulator settings from the environment: {problems}") from None


@functools.lru_cache(maxsize=32)
def _with_field(fixed: tuple[Cylinder | Sphere, ...], field: ObstacleField,
                half_m: tuple[float, float], radius_m: float) -> tuple[Cylinder | Sphere, ...]:
    """``fixed`` and ``field``'s obstacles placed clear of a home grid of half-widths
    ``half_m`` (x, y) and drones of ``radius_m`` (cached: a field is placed once)."""
    (hx, hy), r = half_m, radius_m
    return fixed + field.generate(((-hx - r, -hy - r), (hx + r, hy + r)), fixed)


def _fidelity(raw: str) -> str:
    if raw not in DEFAULT_PHYSICS_RATE_HZ:
        raise ValueError(raw)
    return raw


#: variable -> (where it goes, field name, parser, unit scale or None)
_ENV_VARS = {
    "SHOWLAB_DRONES": ("engine", "n_drones", int, None),
    "SHOWLAB_SEED": ("engine", "seed", int, None),
    "SHOWLAB_FIDELITY": ("engine", "fidelity", _fidelity, None),
    "SHOWLAB_LOSS": ("link", "loss_prob", float, None),
    "SHOWLAB_LATENCY_MS": ("link", "latency_s", float, 1e-3),
    "SHOWLAB_TIME_LIMIT": ("engine", "time_limit_s", float, None),
}
_ENV_HELP = {
    "SHOWLAB_DRONES": "a whole number of drones, e.g. 16",
    "SHOWLAB_SEED": "a whole number >= 0, e.g. 1",
    "SHOWLAB_FIDELITY": "'dynamic' or 'kinematic'",
    "SHOWLAB_LOSS": "a packet-loss probability between 0 and 1, e.g. 0.3",
    "SHOWLAB_LATENCY_MS": "a latency in milliseconds, e.g. 5",
    "SHOWLAB_TIME_LIMIT": "a time limit in seconds, e.g. 600",
}
