"""The Formation contract: named points with colours and a guaranteed minimum spacing."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.nearest import closest_pair


@dataclass(frozen=True)
class Formation:
    """``points`` float64 (N, 3) metres (x east, y north, z up); ``colors`` uint8 (N, 3)."""

    name: str
    points: np.ndarray
    colors: np.ndarray

    def __post_init__(self) -> None:
        points = np.asarray(self.points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ValueError(f"formation points must have shape (N, 3), got {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError("formation points must be finite")
        colors = np.asarray(self.colors)
        if colors.shape == (3,):
            colors = np.broadcast_to(colors, points.shape)
        if colors.shape != points.shape:
            raise ValueError(f"colors must have shape {points.shape}, got {colors.shape}")
        if np.any((colors < 0) | (colors > 255)):
            raise ValueError("colors must be in 0..255")
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "colors", np.ascontiguousarray(colors, dtype=np.uint8))

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def min_spacing(self) -> tuple[float, tuple[int, int]]:
        """The smallest distance between two points, metres, and that pair (i < j)."""
        return closest_pair(self.points)

    def check_spacing(self, min_spacing_m: float) -> None:
        """Raise ValueError naming the offending pair if two points are closer than allowed."""
        d, (i, j) = self.min_spacing()
        if d < min_spacing_m:
            raise ValueError(
                f"formation {self.name!r}: points {i} and {j} are {d:.3f} m apart, "
                f"closer than the minimum spacing {min_spacing_m:.3f} m")
