"""Formations from a CSV of points: one point per row, ``x,y,z`` metres and optionally
``r,g,b`` (0-255). A first row that is not numbers is taken as a header."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from planner.formations.base import Formation
from planner.formations.colors import RGB, WHITE, check_rgb
from planner.formations.spacing import (
    check_spacing_value,
    farthest_point_order,
    require_spacing,
    sample_evenly,
)
from planner.nearest import nearest


def read_points(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(points (K, 3) float64, colours (K, 3) uint8 or None when the file has no colours)."""
    try:
        with open(path, newline="") as fh:
            rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    except OSError as exc:
        raise ValueError(f"cannot read {path}: {exc}") from exc

    def numbers(row: list[str], line: int) -> list[float]:
        try:
            return [float(c) for c in row]
        except ValueError as exc:
            raise ValueError(f"{path}, line {line}: not numbers: {row!r}") from exc

    start = 0
    if rows:
        try:
            [float(c) for c in rows[0]]
        except ValueError:
            start = 1  # a header row
    data = [numbers(r, k + 1) for k, r in enumerate(rows) if k >= start]
    if not data:
        raise ValueError(f"{path}: no points (expected rows of x,y,z[,r,g,b])")
    widths = {len(r) for r in data}
    if widths not in ({3}, {6}):
        raise ValueError(f"{path}: every row must have 3 (x,y,z) or 6 (x,y,z,r,g,b) numbers, "
                         f"found rows of {sorted(widths)}")
    arr = np.asarray(data, dtype=np.float64)
    if arr.shape[1] == 3:
        return arr, None
    rgb = arr[:, 3:]
    if np.any((rgb < 0) | (rgb > 255)):
        raise ValueError(f"{path}: colours must be 0-255")
    return arr[:, :3], np.rint(rgb).astype(np.uint8)


def from_csv(path: str | Path, spacing_m: float, n: int | None = None, *,
             color: RGB = WHITE, name: str | None = None) -> Formation:
    """The points of the CSV (all of them, or ``n`` picked evenly), keeping ``spacing_m``.
    Rows without colours get ``color``."""
    label = name or f"csv {Path(path).name}"
    check_spacing_value(spacing_m)
    points, colors = read_points(path)
    if colors is None:
        colors = np.broadcast_to(check_rgb(color), points.shape)
    if n is None or n == len(points):
        def largest() -> int:
            return int(np.count_nonzero(farthest_point_order(points, len(points))[1] >= spacing_m))
        require_spacing(points, spacing_m, label, largest)
        return Formation(label, points, colors)
    if n > len(points):
        raise ValueError(f"{path} holds {len(points)} points, fewer than the {n} drones asked for")
    picked = sample_evenly(points, n, spacing_m, label)
    _, idx = nearest(points, picked)
    return Formation(label, picked, colors[idx[:, 0]])
