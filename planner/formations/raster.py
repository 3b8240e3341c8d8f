"""Shared steps of the pixel-based generators (text, image): a boolean mask becomes candidate
points, sized so ``n`` drones fit at ``spacing_m``, then sampled evenly.

Pixel masks are (H, W) bool, row 0 at the top. Candidate points are pixel centres in local
(u, v) metres, u to the right, v up, centred on the mask's bounding box.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, TypeVar

import numpy as np

from planner.formations.spacing import SpacingError, check_count, check_spacing_value, sample_evenly
from planner.nearest import nearest

T = TypeVar("T")
Fill = Literal["inside", "outline"]
FILLS: tuple[str, ...] = ("inside", "outline")

#: Candidate pixels per spacing length: candidates are this many times denser than the drones.
OVERSAMPLE = 3.0
#: Area (inside) or length (outline) budget per drone, in spacing^2 or spacing, when the size is
#: chosen automatically. Hexagonal packing needs 0.87 s^2; farthest-point sampling needs more.
AREA_PER_DRONE = 1.6
LENGTH_PER_DRONE = 1.25
#: Automatic sizing retries a shape too small for the drones, grown by at least GROW (more when
#: far fewer fitted: see :func:`grow_factor`), up to GROW_TRIES times in all.
GROW, GROW_TRIES = 1.15, 8


def grow_factor(err: SpacingError, n: int) -> float:
    """How much to enlarge a shape that held only ``err.largest_n`` of ``n`` drones."""
    return max(GROW, float(np.sqrt(n / max(err.largest_n, 1))))


def grow_until_fits(sample_at: Callable[[float], T], size: float, grow: bool, n: int) -> T:
    """``sample_at(size)``; with ``grow`` (an automatic size), a SpacingError (the shape at
    that size holds fewer than ``n`` drones) enlarges it by :func:`grow_factor` and tries
    again, up to :data:`GROW_TRIES` in all; the last try's SpacingError is the caller's."""
    for _ in range(GROW_TRIES - 1 if grow else 0):
        try:
            return sample_at(size)
        except SpacingError as err:
            size *= grow_factor(err, n)
    return sample_at(size)


@dataclass(frozen=True)
class Candidates:
    """Candidate points (K, 2) metres and, for images, their colours (K, 3) uint8."""

    uv: np.ndarray
    colors: np.ndarray | None = None


def outline_of(mask: np.ndarray) -> np.ndarray:
    """The mask's boundary pixels (ink pixels with a non-ink 4-neighbour; outside is no ink)."""
    padded = np.pad(mask, 1, constant_values=False)
    interior = (padded[1:-1, 1:-1] & padded[:-2, 1:-1] & padded[2:, 1:-1]
                & padded[1:-1, :-2] & padded[1:-1, 2:])
    return mask & ~interior


def select(mask: np.ndarray, fill: Fill) -> np.ndarray:
    if fill not in FILLS:
        raise ValueError(f"fill must be one of {', '.join(FILLS)}, got {fill!r}")
    return mask if fill == "inside" else outline_of(mask)


def pixel_centres(mask: np.ndarray, pixel_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(uv (K, 2) metres centred on the ink's bounding box, (rows, cols) of those pixels)."""
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        raise ValueError("nothing to draw: the shape has no ink pixels")
    u = cols + 0.5
    v = -(rows + 0.5)
    uv = np.column_stack([u, v]).astype(np.float64)
    uv -= (uv.min(axis=0) + uv.max(axis=0)) / 2
    return uv * pixel_m, np.stack([rows, cols])


def auto_extent_m(n: int, spacing_m: float, ink_px: int, extent_px: int, fill: Fill) -> float:
    """The physical extent (of the side measuring ``extent_px`` pixels) giving the shape room
    for ``n`` drones: area ``AREA_PER_DRONE * n * s^2`` inside, length
    ``LENGTH_PER_DRONE * n * s`` along the outline."""
    if fill == "inside":
        pixel_m = np.sqrt(AREA_PER_DRONE * n * spacing_m**2 / ink_px)
    else:
        pixel_m = LENGTH_PER_DRONE * n * spacing_m / ink_px
    return float(pixel_m * extent_px)


def sample_shape(name: str, n: int, spacing_m: float, extent_m: float | None,
                 auto_extent: Callable[[], float],
                 candidates_at: Callable[[float], Candidates],
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """Choose the size (``extent_m`` or an automatic one), build candidates at that size and
    sample ``n`` of them evenly. Returns local points (n, 3) and their colours or None.

    With an automatic size, a shape that turns out too small is grown and retried."""
    check_count(n)
    check_spacing_value(spacing_m)
    if extent_m is not None and not extent_m > 0:
        raise ValueError(f"{name}: size must be positive, got {extent_m!r}")

    def sample_at(size: float) -> tuple[np.ndarray, Candidates]:
        cand = candidates_at(size)
        return sample_evenly(cand.uv, n, spacing_m, name), cand

    uv, cand = grow_until_fits(sample_at, auto_extent() if extent_m is None else extent_m,
                               extent_m is None, n)
    points = np.column_stack([uv, np.zeros(len(uv))])
    if cand.colors is None:
        return points, None
    _, idx = nearest(cand.uv, uv)  # every picked point is a candidate: exact match
    return points, cand.colors[idx[:, 0]]
