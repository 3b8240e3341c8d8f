"""Obstacles of a show's world: the data contract, their motion, and their surfaces.

The models (:class:`Cylinder`, :class:`Sphere`, the :data:`Obstacle` union) are what the
simulator's ``EngineConfig.obstacles``, a recording's ``meta["obstacles"]`` and an assignment's
YAML carry; they round-trip through JSON (``model_dump(mode="json")`` and
:func:`obstacles_from_json`). This module imports none of its consumers.

Shapes (metres, x east, y north, z up):

* a vertical cylinder: axis at ``centre_m`` (x, y), solid from ``base_m`` up to
  ``base_m + height_m``, radius ``radius_m`` (a tower, a mast, a tree);
* a sphere: centre ``centre_m`` (x, y, z), radius ``radius_m`` (a balloon).

Motion: ``path`` is a list of :class:`Waypoint` (time, offset), strictly increasing in time;
the obstacle is displaced by the offset interpolated linearly between waypoints and held at
the first before it and at the last after it. No path: static. An obstacle's *anchor* is the
point the offset moves: the sphere's centre, the cylinder's base centre (x, y, base).

:class:`ObstacleSet` holds K obstacles as arrays and answers, vectorized over points and
obstacles, where the anchors are at a time (:meth:`ObstacleSet.anchors`) and the closest
surface point and signed distance (negative inside) of every point to every obstacle
(:meth:`ObstacleSet.surface`) or to the nearest one (:meth:`ObstacleSet.nearest`). The signed
distance to a convex solid is a convex, 1-Lipschitz function of the point: along a straight
motion its minimum is found by golden-section search, which the simulator's swept contact test
and the report's clearance scan rely on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, field_validator


class Waypoint(BaseModel):
    """Where a moving obstacle is displaced to at ``t_s``: offset from its given place, m."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    t_s: float = Field(ge=0, description="show time, s")
    offset_m: tuple[float, float, float] = Field(description="displacement (x, y, z), m")


class _Shape(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str | None = Field(None, description="what events and reports call it")
    radius_m: float = Field(gt=0, description="radius, m")
    path: tuple[Waypoint, ...] = Field(
        (), description="waypoints of its displacement, linear in between; empty: static")

    @field_validator("path")
    @classmethod
    def _times_increase(cls, path: tuple[Waypoint, ...]) -> tuple[Waypoint, ...]:
        times = [w.t_s for w in path]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ValueError(f"path waypoint times must increase strictly, got {times}")
        return path

    @property
    def moving(self) -> bool:
        return len(self.path) > 0


class Cylinder(_Shape):
    """A vertical cylinder: axis at ``centre_m`` (x, y), from ``base_m`` up ``height_m``."""

    kind: Literal["cylinder"] = "cylinder"
    centre_m: tuple[float, float] = Field(description="axis position (x, y), m")
    base_m: float = Field(0.0, description="height of its bottom, m")
    height_m: float = Field(gt=0, description="height from the base to the top, m")

    @property
    def anchor_m(self) -> tuple[float, float, float]:
        return (self.centre_m[0], self.centre_m[1], self.base_m)


class Sphere(_Shape):
    """A sphere of ``radius_m`` about ``centre_m`` (x, y, z)."""

    kind: Literal["sphere"] = "sphere"
    centre_m: tuple[float, float, float] = Field(description="centre (x, y, z), m")

    @property
    def anchor_m(self) -> tuple[float, float, float]:
        return self.centre_m


Obstacle = Annotated[Cylinder | Sphere, Field(discriminator="kind")]
_OBSTACLES = TypeAdapter(tuple[Obstacle, ...])


def obstacles_from_json(data: Any) -> tuple[Cylinder | Sphere, ...]:
    """Obstacles from their JSON form (a list of dicts with ``kind``); ``None`` gives none."""
    return _OBSTACLES.validate_python(data or ())


def obstacles_to_json(obstacles: Sequence[Cylinder | Sphere]) -> list[dict[str, Any]]:
    """The JSON form :func:`obstacles_from_json` reads back (as a recording's meta holds it)."""
    return [o.model_dump(mode="json") for o in obstacles]


def label(obstacle: Cylinder | Sphere, index: int) -> str:
    """How people read obstacle ``index``: ``"obstacle 2 (tower)"``."""
    return f"obstacle {index}" + (f" ({obstacle.name})" if obstacle.name else "")


# ------------------------------------------------------------------- geometry
def surface(rel: np.ndarray, is_cylinder: np.ndarray, radius: np.ndarray,
            height: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance (...) from points to solids, and each closest surface point (..., 3).

    ``rel`` (..., 3) is each point relative to its obstacle's anchor; ``is_cylinder``,
    ``radius`` and ``height`` broadcast against ``rel[..., 0]``. The distance is negative
    inside (minus the depth); the closest point is relative to the anchor, like ``rel``.
    """
    rel = np.asarray(rel, dtype=np.float64)
    x, y, z = rel[..., 0], rel[..., 1], rel[..., 2]
    cyl = np.broadcast_to(is_cylinder, x.shape)
    r = np.broadcast_to(radius, x.shape)
    h = np.broadcast_to(height, x.shape)
    # sphere: along the ray from the centre (straight up from the centre itself)
    n = np.sqrt(x * x + y * y + z * z)
    safe_n = np.where(n > 0, n, 1.0)
    unit = np.where((n > 0)[..., None], rel / safe_n[..., None], [0.0, 0.0, 1.0])
    sphere_d, sphere_p = n - r, unit * r[..., None]
    # cylinder: radial direction (east from the axis itself)
    rho = np.hypot(x, y)
    safe_rho = np.where(rho > 0, rho, 1.0)
    ux, uy = np.where(rho > 0, x / safe_rho, 1.0), np.where(rho > 0, y / safe_rho, 0.0)
    out_r, out_z = np.maximum(rho - r, 0.0), np.maximum(np.maximum(-z, z - h), 0.0)
    outside = (out_r > 0) | (out_z > 0)
    depth_side, depth_bottom, depth_top = r - rho, z, h - z
    depth = np.minimum(depth_side, np.minimum(depth_bottom, depth_top))
    cyl_d = np.where(outside, np.hypot(out_r, out_z), -depth)
    rho_c = np.where(outside | (depth != depth_side), np.minimum(rho, r), r)
    z_c = np.where(outside, np.clip(z, 0.0, h),
                   np.where(depth == depth_side, z, np.where(depth == depth_bottom, 0.0, h)))
    cyl_p = np.stack([ux * rho_c, uy * rho_c, z_c], axis=-1)
    return np.where(cyl, cyl_d, sphere_d), np.where(cyl[..., None], cyl_p, sphere_p)


@dataclass(frozen=True)
class Nearest:
    """Each point's nearest obstacle: its index (M,) (-1: none), the closest surface point
    (M, 3) m (NaN: none) and the signed distance (M,) m (negative inside; inf: none)."""

    obstacle: np.ndarray
    point_m: np.ndarray
    distance_m: np.ndarray


class ObstacleSet:
    """K obstacles as arrays: kind, anchor, size and padded paths (see the module docstring).

    ``is_cylinder`` (K,) bool, ``anchor_m`` (K, 3) the anchors without displacement,
    ``radius_m`` (K,), ``height_m`` (K,) (0 for spheres), ``moving`` (K,) bool.
    """

    def __init__(self, obstacles: Sequence[Cylinder | Sphere] = ()) -> None:
        self.obstacles = tuple(obstacles)
        k = self.k = len(self.obstacles)
        self.is_cylinder = np.array([o.kind == "cylinder" for o in self.obstacles], dtype=bool)
        self.anchor_m = np.array([o.anchor_m for o in self.obstacles], dtype=np.float64
                                 ).reshape(k, 3)
        self.radius_m = np.array([o.radius_m for o in self.obstacles], dtype=np.float64)
        self.height_m = np.array([getattr(o, "height_m", 0.0) for o in self.obstacles],
                                 dtype=np.float64)
        self.moving = np.array([o.moving for o in self.obstacles], dtype=bool)
        width = max((len(o.path) for o in self.obstacles), default=0) or 1
        # paths padded to one width: times +inf beyond each path's end (a static obstacle has
        # one waypoint at 0 s, offset 0), never read past the path's last waypoint
        self._times = np.full((k, width), np.inf)
        self._times[:, 0] = 0.0
        self._offsets = np.zeros((k, width, 3))
        for i, o in enumerate(self.obstacles):
            if o.path:
                self._times[i, :len(o.path)] = [w.t_s for w in o.path]
                self._offsets[i, :len(o.path)] = [w.offset_m for w in o.path]
        self._last = np.array([max(len(o.path) - 1, 0) for o in self.obstacles], dtype=np.intp)

    def __len__(self) -> int:
        return self.k

    @property
    def any_moving(self) -> bool:
        return bool(self.moving.any())

    def anchors(self, t_s: float | np.ndarray) -> np.ndarray:
        """Anchors at show time(s) ``t_s``: (K, 3) for a scalar, (T, K, 3) for (T,) times."""
        t = np.asarray(t_s, dtype=np.float64)
        scalar = t.ndim == 0
        t = t.reshape(-1)
        if not self.any_moving:
            out = np.broadcast_to(self.anchor_m, (t.size, self.k, 3)).copy()
            return out[0] if scalar else out
        after = (self._times[None] <= t[:, None, None]).sum(axis=2)  # (T, K) waypoints passed
        last = self._last[None]
        hi, lo = np.minimum(after, last), np.clip(after - 1, 0, last)
        kk = np.arange(self.k)[None]
        t_lo, t_hi = self._times[kk, lo], self._times[kk, hi]
        # between two waypoints: linear; before the first and after the last: held (lo == hi)
        w = np.where(hi > lo, (t[:, None] - t_lo) / np.where(hi > lo, t_hi - t_lo, 1.0), 0.0)
        o_lo, o_hi = self._offsets[kk, lo], self._offsets[kk, hi]
        offset = o_lo + w[..., None] * (o_hi - o_lo)
        out = self.anchor_m[None] + offset
        return out[0] if scalar else out

    def surface(self, points: np.ndarray, t_s: float = 0.0
                ) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (M, K) m from each of ``points`` (M, 3) to each obstacle at
        ``t_s``, and the closest surface points (M, K, 3) m (world coordinates)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        anchors = self.anchors(t_s)
        d, q = surface(p[:, None, :] - anchors[None], self.is_cylinder, self.radius_m,
                       self.height_m)
        return d, q + anchors[None]

    def nearest(self, points: np.ndarray, t_s: float = 0.0) -> Nearest:
        """Each of ``points`` (M, 3)'s nearest obstacle at ``t_s``, its closest surface point
        and signed distance (see :class:`Nearest`)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        m = p.shape[0]
        if self.k == 0:
            return Nearest(np.full(m, -1, dtype=np.intp), np.full((m, 3), np.nan),
                           np.full(m, np.inf))
        d, q = self.surface(p, t_s)
        best = np.argmin(d, axis=1)
        rows = np.arange(m)
        return Nearest(best.astype(np.intp), q[rows, best], d[rows, best])

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """Each solid's axis-aligned box relative to its anchor: low and high corners (K, 3)."""
        r = self.radius_m
        lo = np.stack([-r, -r, np.where(self.is_cylinder, 0.0, -r)], axis=1)
        hi = np.stack([r, r, np.where(self.is_cylinder, self.height_m, r)], axis=1)
        return lo, hi
