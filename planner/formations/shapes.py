"""Analytic shapes: grids, line, ring, polygon, star, heart, sphere, helix.

Each generator returns exactly ``n`` points. Planar shapes are drawn in a local (u, v) plane
and laid on ``plane`` (see :mod:`planner.formations.transforms`) centred on ``center_m``.
The size argument (pitch, length, radius, height) is optional: left out, the shape is scaled
so its closest pair is exactly ``spacing_m`` apart (the smallest shape that fits); given, the
spacing is checked and :class:`~planner.formations.spacing.SpacingError` names the closest
pair and the largest ``n`` that fits at that size.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planner.formations.base import Formation
from planner.formations.colors import RGB, WHITE, check_rgb
from planner.formations.spacing import (
    check_count,
    check_spacing_value,
    largest_fitting_n,
    require_spacing,
    scale_to_spacing,
)
from planner.formations.transforms import Plane, Vec3, local_to_world

UnitShape = Callable[[int], np.ndarray]  # n -> (n, 3) points of the shape at unit size
ORIGIN: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _build(name: str, unit: UnitShape, n: int, spacing_m: float, size: float | None,
           plane: Plane | None, center_m: Vec3, color: RGB) -> Formation:
    """Size (or check) the unit shape, place it and colour it."""
    check_count(n)
    check_spacing_value(spacing_m)
    if size is None:
        local = scale_to_spacing(unit(n), spacing_m)
    else:
        if not size > 0:
            raise ValueError(f"{name}: size must be positive, got {size!r}")
        local = require_spacing(unit(n) * size, spacing_m, name,
                                lambda: largest_fitting_n(lambda k: unit(k) * size, spacing_m, n))
    if plane is None:
        points = local + np.asarray(center_m, dtype=np.float64)
    else:
        points = local_to_world(local, plane, center_m)
    return Formation(name, points, np.broadcast_to(check_rgb(color), local.shape))


def _flat(uv: np.ndarray) -> np.ndarray:
    return np.column_stack([uv, np.zeros(len(uv))])


def resample_closed(vertices: np.ndarray, n: int) -> np.ndarray:
    """``n`` points equally spaced by arc length around the closed polyline ``vertices``
    (V, D), starting at the first vertex."""
    closed = np.vstack([vertices, vertices[:1]])
    seg = np.diff(closed, axis=0)
    length = np.linalg.norm(seg, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(length)])
    s = np.arange(n) * (cum[-1] / n)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    frac = (s - cum[idx]) / length[idx]
    return closed[idx] + frac[:, None] * seg[idx]


def _grid_uv(n: int, columns: int) -> np.ndarray:
    k = np.arange(n)
    rows = -(-n // columns)
    uv = np.column_stack([k % columns, k // columns]).astype(np.float64)
    return uv - [(columns - 1) / 2, (rows - 1) / 2]


def grid(n: int, spacing_m: float, *, columns: int | None = None, pitch_m: float | None = None,
         plane: Plane = "horizontal", center_m: Vec3 = ORIGIN, color: RGB = WHITE,
         name: str = "grid") -> Formation:
    """Rows of ``columns`` points (default: a square-ish grid), ``pitch_m`` apart (default:
    ``spacing_m``), filled row by row. Horizontal by default: the takeoff grid."""
    cols = columns or int(np.ceil(np.sqrt(n)))
    if cols < 1:
        raise ValueError(f"columns must be at least 1, got {columns!r}")
    return _build(name, lambda k: _flat(_grid_uv(k, min(cols, k))), n, spacing_m, pitch_m,
                  plane, center_m, color)


def _grid3d_unit(n: int, columns: int | None, rows: int | None) -> np.ndarray:
    side = int(np.ceil(np.cbrt(n)))
    cols = columns or side
    rws = rows or (side if columns is None else max(1, int(np.ceil(np.sqrt(n / cols)))))
    k = np.arange(n)
    layers = -(-n // (cols * rws))
    xyz = np.column_stack([k % cols, (k // cols) % rws, k // (cols * rws)]).astype(np.float64)
    return xyz - [(cols - 1) / 2, (rws - 1) / 2, (layers - 1) / 2]


def grid3d(n: int, spacing_m: float, *, columns: int | None = None, rows: int | None = None,
           pitch_m: float | None = None, center_m: Vec3 = ORIGIN, color: RGB = WHITE,
           name: str = "grid3d") -> Formation:
    """A block of ``columns`` x ``rows`` points per horizontal layer (default: a cube-ish
    block), layers stacked upwards, ``pitch_m`` apart (default: ``spacing_m``)."""
    return _build(name, lambda k: _grid3d_unit(k, columns, rows), n, spacing_m, pitch_m, None,
                  center_m, color)


def line(n: int, spacing_m: float, *, length_m: float | None = None,
         plane: Plane = "vertical", center_m: Vec3 = ORIGIN, color: RGB = WHITE,
         name: str = "line") -> Formation:
    """Evenly spaced points on a straight segment along the plane's u axis (east)."""
    return _build(name, lambda k: _flat(np.column_stack([np.linspace(-0.5, 0.5, k) if k > 1
                                                         else [0.0], np.zeros(k)])),
                  n, spacing_m, length_m, plane, center_m, color)


def _ring_unit(n: int) -> np.ndarray:
    a = 2 * np.pi * np.arange(n) / n + np.pi / 2
    return _flat(np.column_stack([np.cos(a), np.sin(a)]))


def ring(n: int, spacing_m: float, *, radius_m: float | None = None, plane: Plane = "vertical",
         center_m: Vec3 = ORIGIN, color: RGB = WHITE, name: str = "ring") -> Formation:
    """Points evenly around a circle of ``radius_m``, the first at the top."""
    return _build(name, _ring_unit, n, spacing_m, radius_m, plane, center_m, color)


def _polygon_vertices(sides: int, inner_ratio: float | None = None) -> np.ndarray:
    """Vertices of a regular polygon (or, with ``inner_ratio``, a star) of circumradius 1."""
    if inner_ratio is None:
        a = 2 * np.pi * np.arange(sides) / sides + np.pi / 2
        return np.column_stack([np.cos(a), np.sin(a)])
    a = np.pi * np.arange(2 * sides) / sides + np.pi / 2
    r = np.where(np.arange(2 * sides) % 2 == 0, 1.0, inner_ratio)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def polygon(n: int, spacing_m: float, *, sides: int = 5, radius_m: float | None = None,
            plane: Plane = "vertical", center_m: Vec3 = ORIGIN, color: RGB = WHITE,
            name: str = "polygon") -> Formation:
    """Points evenly along the outline of a regular polygon of circumradius ``radius_m``."""
    if sides < 3:
        raise ValueError(f"a polygon needs at least 3 sides, got {sides}")
    verts = _polygon_vertices(sides)
    return _build(name, lambda k: _flat(resample_closed(verts, k)), n, spacing_m, radius_m,
                  plane, center_m, color)


def star(n: int, spacing_m: float, *, arms: int = 5, inner_ratio: float = 0.45,
         radius_m: float | None = None, plane: Plane = "vertical", center_m: Vec3 = ORIGIN,
         color: RGB = WHITE, name: str = "star") -> Formation:
    """Points evenly along the outline of an ``arms``-pointed star: tips at ``radius_m``,
    inner corners at ``inner_ratio * radius_m``."""
    if arms < 3 or not 0 < inner_ratio < 1:
        raise ValueError(f"a star needs arms >= 3 and 0 < inner_ratio < 1, "
                         f"got arms={arms}, inner_ratio={inner_ratio}")
    verts = _polygon_vertices(arms, inner_ratio)
    return _build(name, lambda k: _flat(resample_closed(verts, k)), n, spacing_m, radius_m,
                  plane, center_m, color)


def _semicircle(p: np.ndarray, q: np.ndarray, outward: np.ndarray, samples: int) -> np.ndarray:
    """Points of the half circle on diameter p->q bulging towards ``outward``, p excluded."""
    mid, r = (p + q) / 2, np.linalg.norm(q - p) / 2
    e1 = (p - mid) / r
    e2 = outward - e1 * (outward @ e1)
    e2 /= np.linalg.norm(e2)
    phi = np.linspace(0, np.pi, samples + 1)[1:]
    return mid + r * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)


def _heart_outline(samples: int = 512) -> np.ndarray:
    """A geometric heart of unit height: a square standing on a corner with half circles on
    its two upper sides (every corner 90 degrees or wider, so evenly spaced points stay
    apart). Vertices go bottom tip, right lobe, top dip, left lobe."""
    h = 1 / np.sqrt(2)
    bottom, right, top, left = (np.array(v) for v in ([0, -2 * h], [h, -h], [0.0, 0.0], [-h, -h]))
    centre = np.array([0.0, -h])
    outline = np.vstack([
        bottom[None], _semicircle(right, top, (right + top) / 2 - centre, samples)[:-1],
        top[None], _semicircle(top, left, (top + left) / 2 - centre, samples)[:-1], left[None],
    ])
    outline -= (outline.min(axis=0) + outline.max(axis=0)) / 2
    return outline / np.ptp(outline[:, 1])


def heart(n: int, spacing_m: float, *, height_m: float | None = None, plane: Plane = "vertical",
          center_m: Vec3 = ORIGIN, color: RGB = WHITE, name: str = "heart") -> Formation:
    """Points evenly along a heart outline ``height_m`` tall."""
    outline = _heart_outline()
    return _build(name, lambda k: _flat(resample_closed(outline, k)), n, spacing_m, height_m,
                  plane, center_m, color)


def _fibonacci_sphere(n: int) -> np.ndarray:
    """Fibonacci (golden-angle) lattice: near-even points on the unit sphere."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    r = np.sqrt(1 - z * z)
    a = np.pi * (3 - np.sqrt(5)) * k
    return np.column_stack([r * np.cos(a), r * np.sin(a), z])


def sphere(n: int, spacing_m: float, *, radius_m: float | None = None, center_m: Vec3 = ORIGIN,
           color: RGB = WHITE, name: str = "sphere") -> Formation:
    """Points evenly over a sphere's surface (Fibonacci lattice)."""
    return _build(name, _fibonacci_sphere, n, spacing_m, radius_m, None, center_m, color)


def _helix_unit(n: int, turns: float, aspect: float) -> np.ndarray:
    t = (np.arange(n) + 0.5) / n
    a = 2 * np.pi * turns * t
    return np.column_stack([np.cos(a), np.sin(a), aspect * (t - 0.5)])


def helix(n: int, spacing_m: float, *, radius_m: float | None = None,
          height_m: float | None = None, turns: float = 3.0, center_m: Vec3 = ORIGIN,
          color: RGB = WHITE, name: str = "helix") -> Formation:
    """Points evenly (by arc length) along a vertical helix of ``turns`` turns. Height
    defaults to twice the radius; without a radius the helix is the smallest that fits."""
    if turns <= 0:
        raise ValueError(f"turns must be positive, got {turns}")
    if height_m is not None and radius_m is None:
        raise ValueError("give radius_m together with height_m")
    aspect = 2.0 if height_m is None or radius_m is None else height_m / radius_m
    return _build(name, lambda k: _helix_unit(k, turns, aspect), n, spacing_m, radius_m, None,
                  center_m, color)
