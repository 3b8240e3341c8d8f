"""The home grid: where the simulator's drones stand landed before a show, and land again.

One definition, used by the simulator (``EngineConfig.home_positions``) and by every plan that
takes off or lands (:mod:`planner.trajectories.show`, :mod:`planner.trajectories.script`).
The spacing is off the scoring's 2.0 m warning distance and wide enough that a synchronized
(CAPT) move between the home grid at any altitude and another set at least as wide keeps the
scoring's separation:
``2.5 / sqrt(2) = 1.77 m`` > ``required_separation_m()`` ≈ 1.64 m.
"""

from __future__ import annotations

import math

import numpy as np

#: Spacing of the home grid (m).
HOME_SPACING_M = 2.5


def grid_half_extent_m(n: int, spacing_m: float = HOME_SPACING_M) -> tuple[float, float]:
    """``(x, y)`` half-widths (m) of :func:`ground_grid` ``(n, spacing_m)`` about the origin."""
    cols = max(math.ceil(math.sqrt(n)), 1)
    rows = max(math.ceil(n / cols), 1)
    return (cols - 1) / 2.0 * spacing_m, (rows - 1) / 2.0 * spacing_m


def ground_grid(n: int, spacing_m: float = HOME_SPACING_M) -> np.ndarray:
    """(N, 3) landed positions (metres): a square grid centred at the origin, row-major.

    Drone ``i`` is in row ``i // cols`` (along y), column ``i % cols`` (along x),
    ``cols = ceil(sqrt(N))``, z = 0.
    """
    if n < 0 or not spacing_m > 0:
        raise ValueError(f"a ground grid needs n >= 0 drones and a spacing > 0 m, got {n}, "
                         f"{spacing_m}")
    cols = max(math.ceil(math.sqrt(n)), 1)
    rows = math.ceil(n / cols)
    i = np.arange(n)
    x = (i % cols - (cols - 1) / 2.0) * spacing_m
    y = (i // cols - (rows - 1) / 2.0) * spacing_m
    return np.stack([x, y, np.zeros(n)], axis=1)
