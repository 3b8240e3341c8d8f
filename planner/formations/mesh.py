"""Mesh formations: drones spread evenly over the surface of a 3-D model (OBJ, STL, GLB, PLY
... anything trimesh reads), sampled densely and then thinned by farthest-point sampling."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from planner.formations.base import Formation
from planner.formations.colors import RGB, WHITE, check_rgb
from planner.formations.raster import AREA_PER_DRONE, OVERSAMPLE, grow_until_fits
from planner.formations.spacing import check_count, check_spacing_value, sample_evenly
from planner.formations.transforms import Vec3

if TYPE_CHECKING:  # trimesh costs ~0.1-0.3 s to import: only mesh formations load it
    import trimesh

#: Bounds on the dense surface sample the drones are picked from.
MIN_CANDIDATES_PER_DRONE, MAX_CANDIDATES = 20, 300_000


def load_mesh(path: str | Path) -> trimesh.Trimesh:
    """Read a mesh file (scenes are merged into one mesh); ValueError if unreadable/empty."""
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh")
    except (OSError, ValueError, KeyError, IndexError, NotImplementedError) as exc:
        raise ValueError(f"cannot read mesh {path}: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0 or mesh.area <= 0:
        raise ValueError(f"{path}: no surface to place drones on (empty mesh)")
    return mesh


def mesh(path: str | Path, n: int, spacing_m: float, *, size_m: float | None = None,
         center_m: Vec3 = (0.0, 0.0, 0.0), color: RGB = WHITE, seed: int = 0,
         name: str | None = None) -> Formation:
    """``n`` drones evenly over the model's surface, scaled so its longest bounding-box side
    is ``size_m`` (default: just large enough for ``n`` drones) and its box centred on
    ``center_m``. The model's axes are kept (z up). ``seed`` fixes the dense sample."""
    label = name or f"mesh {Path(path).name}"
    check_count(n)
    check_spacing_value(spacing_m)
    colour = check_rgb(color)
    model = load_mesh(path)
    lo, hi = model.bounds
    extent = float(np.max(hi - lo))
    if size_m is None:
        size = extent * np.sqrt(AREA_PER_DRONE * n * spacing_m**2 / model.area)
    elif size_m > 0:
        size = float(size_m)
    else:
        raise ValueError(f"{label}: size_m must be positive, got {size_m!r}")

    def sample_at(size: float) -> np.ndarray:
        factor = size / extent
        area = model.area * factor**2
        count = int(np.clip(area * (OVERSAMPLE / spacing_m) ** 2,
                            MIN_CANDIDATES_PER_DRONE * n, MAX_CANDIDATES))
        from trimesh.sample import sample_surface

        dense, _ = sample_surface(model, count, seed=seed)
        candidates = (np.asarray(dense) - (lo + hi) / 2) * factor
        return sample_evenly(candidates, n, spacing_m, label)

    points = grow_until_fits(sample_at, size, size_m is None, n)
    return Formation(label, points + np.asarray(center_m, dtype=np.float64),
                     np.broadcast_to(colour, points.shape))
