"""Per-point colours: one colour, or a gradient along an axis. (Image colours come from
:mod:`planner.formations.image`.) Colours are uint8 RGB (N, 3)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.formations.base import Formation

RGB = Sequence[int]
AXES = {"x": 0, "y": 1, "z": 2}
WHITE: tuple[int, int, int] = (255, 255, 255)


def check_rgb(rgb: RGB) -> np.ndarray:
    """Validate one colour (three integers 0-255) and return it as uint8 (3,)."""
    arr = np.asarray(rgb)
    if arr.shape != (3,) or not np.all((arr >= 0) & (arr <= 255)):
        raise ValueError(f"a colour is three numbers 0-255 (red, green, blue), got {rgb!r}")
    return np.rint(arr).astype(np.uint8)


def solid(f: Formation, rgb: RGB) -> Formation:
    """Every point the same colour."""
    return Formation(f.name, f.points, np.broadcast_to(check_rgb(rgb), f.points.shape))


def gradient(f: Formation, axis: str, start_rgb: RGB, end_rgb: RGB) -> Formation:
    """Blend linearly from ``start_rgb`` at the lowest coordinate along ``axis`` ("x", "y" or
    "z") to ``end_rgb`` at the highest; a formation flat along that axis gets ``start_rgb``."""
    if axis not in AXES:
        raise ValueError(f"gradient axis must be x, y or z, got {axis!r}")
    c = f.points[:, AXES[axis]]
    span = float(c.max() - c.min())
    s = (c - c.min()) / span if span > 0 else np.zeros_like(c)
    a, b = check_rgb(start_rgb).astype(np.float64), check_rgb(end_rgb).astype(np.float64)
    return Formation(f.name, f.points, np.rint(a + s[:, None] * (b - a)).astype(np.uint8))
