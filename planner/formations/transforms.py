"""Transform helpers: each returns a new Formation (colours kept), never mutating its input.

Planes: a *vertical* "sky canvas" is the x-z plane seen by an audience standing south of it
(at -y, looking north): the shape's local u axis points east (+x, the audience's right), its
local v axis points up (+z). A *horizontal* plane is the x-y plane seen from above: u east,
v north.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from planner.formations.base import Formation

Plane = Literal["vertical", "horizontal"]
PLANES: tuple[str, ...] = ("vertical", "horizontal")
Vec3 = Sequence[float]


def _moved(f: Formation, points: np.ndarray, name: str | None) -> Formation:
    return Formation(name or f.name, points, f.colors)


def translate(f: Formation, offset_m: Vec3, name: str | None = None) -> Formation:
    """Shift every point by ``offset_m`` (3,) metres."""
    return _moved(f, f.points + np.asarray(offset_m, dtype=np.float64), name)


def centroid(f: Formation) -> np.ndarray:
    """Mean of the points, metres (3,)."""
    return f.points.mean(axis=0)


def center_at(f: Formation, center_m: Vec3, name: str | None = None) -> Formation:
    """Translate so the middle of the bounding box sits at ``center_m``."""
    mid = (f.points.min(axis=0) + f.points.max(axis=0)) / 2
    return translate(f, np.asarray(center_m, dtype=np.float64) - mid, name)


def scale(f: Formation, factor: float | Vec3, about_m: Vec3 | None = None,
          name: str | None = None) -> Formation:
    """Scale about ``about_m`` (default: the centroid) by a factor, or one factor per axis.

    Scaling by less than 1 shrinks spacing: check it again with ``check_spacing``.
    """
    factor_arr = np.broadcast_to(np.asarray(factor, dtype=np.float64), (3,))
    if np.any(factor_arr <= 0):
        raise ValueError(f"scale factors must be positive, got {factor!r}")
    about = centroid(f) if about_m is None else np.asarray(about_m, dtype=np.float64)
    return _moved(f, (f.points - about) * factor_arr + about, name)


def rotation_matrix(axis: Vec3, angle_deg: float) -> np.ndarray:
    """Right-handed rotation by ``angle_deg`` about ``axis`` (Rodrigues), (3, 3)."""
    a = np.asarray(axis, dtype=np.float64)
    norm = np.linalg.norm(a)
    if norm == 0:
        raise ValueError("rotation axis must not be zero")
    x, y, z = a / norm
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    t = np.radians(angle_deg)
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * (k @ k)


def rotate(f: Formation, angle_deg: float, axis: Vec3 = (0.0, 0.0, 1.0),
           about_m: Vec3 | None = None, name: str | None = None) -> Formation:
    """Rotate by ``angle_deg`` about ``axis`` through ``about_m`` (default: the centroid).

    Rotation keeps every distance, so it keeps the spacing."""
    about = centroid(f) if about_m is None else np.asarray(about_m, dtype=np.float64)
    r = rotation_matrix(axis, angle_deg)
    return _moved(f, (f.points - about) @ r.T + about, name)


def fit_in_box(f: Formation, size_m: Vec3, center_m: Vec3 | None = None,
               name: str | None = None) -> Formation:
    """Uniformly scale (aspect kept) so the bounding box fits inside ``size_m`` (3,) metres,
    centred on ``center_m`` (default: the current box centre). Axes where the shape is flat
    impose no limit; a size of 0 on an axis is allowed only where the shape is flat."""
    lo, hi = f.points.min(axis=0), f.points.max(axis=0)
    extent = hi - lo
    size = np.asarray(size_m, dtype=np.float64)
    if np.any(size < 0):
        raise ValueError(f"box size must not be negative, got {size_m!r}")
    used = extent > 1e-12
    if np.any(size[used] == 0):
        raise ValueError("the box has zero size along an axis the formation spans")
    factor = float(np.min(size[used] / extent[used])) if np.any(used) else 1.0
    mid = (lo + hi) / 2
    target = mid if center_m is None else np.asarray(center_m, dtype=np.float64)
    return _moved(f, (f.points - mid) * factor + target, name)


def plane_axes(plane: Plane) -> np.ndarray:
    """World directions of the local (u, v, w) axes as rows (3, 3); w is the plane normal
    (towards the audience for the vertical canvas, up for the horizontal plane)."""
    if plane == "vertical":
        return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    if plane == "horizontal":
        return np.eye(3)
    raise ValueError(f"plane must be one of {', '.join(PLANES)}, got {plane!r}")


def local_to_world(uvw: np.ndarray, plane: Plane, center_m: Vec3 = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Map local shape coordinates (K, 3) (u, v in the plane, w out of it) into the world."""
    return uvw @ plane_axes(plane) + np.asarray(center_m, dtype=np.float64)


def place_on_plane(f: Formation, plane: Plane, center_m: Vec3 = (0.0, 0.0, 0.0),
                   name: str | None = None) -> Formation:
    """Lay a formation drawn in the x-y plane (x = u, y = v, z = w) onto ``plane``, centred
    (bounding box) on ``center_m``."""
    mid = (f.points.min(axis=0) + f.points.max(axis=0)) / 2
    return _moved(f, local_to_world(f.points - mid, plane, center_m), name)
