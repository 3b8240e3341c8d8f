"""Random obstacle fields from a seed: static cylinders and spheres scattered over an area.

:class:`ObstacleField` says how many (a ``count``, or a ``density_per_m2`` over the area), how
big (radius and height ranges, a sphere's centre heights) and where (the ``area_m`` rectangle);
:meth:`ObstacleField.generate` places them, the same ones for the same seed. Placement is
rejection sampling on footprints (the horizontal disc of each solid): a candidate is kept when
its disc, grown by ``min_gap_m``, misses the rectangle ``keep_clear`` (the home grid) and the
disc of every obstacle already there (the fixed ones given beside the field, too). Since a
sphere and a cylinder lie within their discs' vertical prisms, disjoint discs mean disjoint
solids.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from planner.obstacles import Cylinder, Sphere

#: candidates drawn per obstacle asked for before giving up
TRIES_PER_OBSTACLE = 200


class ObstacleField(BaseModel):
    """A seeded random field of static obstacles over ``area_m`` ((x0, y0), (x1, y1)) m."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    seed: int = Field(0, ge=0, description="random seed: the same seed, the same field")
    count: int | None = Field(None, ge=0, description="how many obstacles")
    density_per_m2: float | None = Field(
        None, ge=0, description="obstacles per square metre of the area (instead of count)")
    area_m: tuple[tuple[float, float], tuple[float, float]] = Field(
        ((-50.0, -50.0), (50.0, 50.0)), description="the rectangle ((x0, y0), (x1, y1)), m")
    kinds: tuple[Literal["cylinder", "sphere"], ...] = Field(
        ("cylinder",), min_length=1, description="shapes drawn from, equally likely")
    radius_m: tuple[float, float] = Field((0.5, 2.0), description="radius range, m")
    height_m: tuple[float, float] = Field((10.0, 30.0), description="cylinder height range, m")
    sphere_altitude_m: tuple[float, float] = Field(
        (5.0, 20.0), description="range of a sphere's centre height, m")
    min_gap_m: float = Field(2.0, ge=0, description="free space kept around each obstacle, m")

    @model_validator(mode="after")
    def _consistent(self) -> ObstacleField:
        if (self.count is None) == (self.density_per_m2 is None):
            raise ValueError("an obstacle field needs exactly one of count or density_per_m2")
        (x0, y0), (x1, y1) = self.area_m
        if not (x1 > x0 and y1 > y0):
            raise ValueError(f"area_m must be ((x0, y0), (x1, y1)) with x1 > x0 and y1 > y0, "
                             f"got {self.area_m}")
        for name in ("radius_m", "height_m", "sphere_altitude_m"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ValueError(f"{name} must be a range (low, high) with 0 < low <= high, "
                                 f"got {(lo, hi)}")
        return self

    @property
    def n_obstacles(self) -> int:
        """How many obstacles the field asks for."""
        if self.count is not None:
            return self.count
        (x0, y0), (x1, y1) = self.area_m
        return round(self.density_per_m2 * (x1 - x0) * (y1 - y0))

    def generate(self, keep_clear: tuple[tuple[float, float], tuple[float, float]],
                 fixed: Sequence[Cylinder | Sphere] = ()) -> tuple[Cylinder | Sphere, ...]:
        """The field's obstacles, named ``field-0``, ``field-1`` ...: each inside the area,
        ``min_gap_m`` clear of the rectangle ``keep_clear`` ((x0, y0), (x1, y1)) and of every
        other obstacle, ``fixed`` ones included (by footprint, their place at 0 s). Raises
        ValueError when they do not fit."""
        rng = np.random.default_rng(self.seed)
        (ax0, ay0), (ax1, ay1) = self.area_m
        discs = [(o.centre_m[0], o.centre_m[1], o.radius_m) for o in fixed]
        placed: list[Cylinder | Sphere] = []
        wanted = self.n_obstacles
        for _ in range(TRIES_PER_OBSTACLE * wanted):
            if len(placed) == wanted:
                break
            r = float(rng.uniform(*self.radius_m))
            x, y = float(rng.uniform(ax0 + r, ax1 - r)), float(rng.uniform(ay0 + r, ay1 - r))
            kind = self.kinds[int(rng.integers(len(self.kinds)))]
            size = float(rng.uniform(*(self.height_m if kind == "cylinder"
                                       else self.sphere_altitude_m)))
            if not (_clear_of_box(x, y, r + self.min_gap_m, keep_clear)
                    and all(math.hypot(x - cx, y - cy) > r + cr + self.min_gap_m
                            for cx, cy, cr in discs)):
                continue
            discs.append((x, y, r))
            name = f"field-{len(placed)}"
            placed.append(Cylinder(name=name, centre_m=(x, y), radius_m=r, height_m=size)
                          if kind == "cylinder" else
                          Sphere(name=name, centre_m=(x, y, max(size, r)), radius_m=r))
        if len(placed) < wanted:
            raise ValueError(
                f"could place only {len(placed)} of {wanted} obstacles in the area "
                f"{self.area_m} (clear of the home grid and {self.min_gap_m:g} m apart); "
                "ask for fewer or smaller obstacles, a smaller min_gap_m or a larger area")
        return tuple(placed)


def _clear_of_box(x: float, y: float, r: float,
                  box: tuple[tuple[float, float], tuple[float, float]]) -> bool:
    """Whether the disc of radius ``r`` about (x, y) misses the rectangle ``box``."""
    (x0, y0), (x1, y1) = box
    dx, dy = max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1)
    return math.hypot(dx, dy) > r
