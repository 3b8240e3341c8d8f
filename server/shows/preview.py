"""A studio preview: the generator's formation, or — when it cannot keep the spacing — the
nearest layout it can make with the drones at fault and the generator's message.

A drone is *at fault* when its nearest neighbour is closer than ``spacing_m``; its problem
names that neighbour and the distance (m). The layout shown for a failed formation is the same
generator with the spacing relaxed (the size and every other parameter kept), so for a shape
of a given size it is exactly the shape asked for; it is for looking at, never saved.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from planner.formations import Formation, SpacingError
from server.shows.generators import Generator

#: Spacing factors tried, in turn, for the layout of a formation that cannot keep its spacing.
RELAXED = (0.5, 0.25, 0.1, 0.02)


@dataclass(frozen=True)
class Problem:
    """Drone ``drone`` is ``distance_m`` from drone ``nearest``, closer than the spacing."""

    drone: int
    nearest: int
    distance_m: float


@dataclass(frozen=True)
class Preview:
    """``formation`` None when not even a relaxed layout exists (then only ``message``)."""

    formation: Formation | None
    problems: list[Problem] = field(default_factory=list)
    message: str | None = None
    largest_n: int | None = None

    @property
    def ok(self) -> bool:
        return self.message is None


def too_close(points: np.ndarray, spacing_m: float) -> list[Problem]:
    """Every drone whose nearest neighbour is closer than ``spacing_m`` (one KD-tree query)."""
    if len(points) < 2:
        return []
    dist, idx = cKDTree(points).query(points, k=2)
    at_fault = np.flatnonzero(dist[:, 1] < spacing_m)
    return [Problem(int(i), int(idx[i, 1]), float(dist[i, 1])) for i in at_fault]


def preview(params: Generator, source: Path | None = None) -> Preview:
    """The formation of ``params`` (``source``: its uploaded file), or its problems.
    Raises :class:`~server.shows.generators.ParamError` for a parameter the generator refuses."""
    try:
        return Preview(params.build(source))
    except SpacingError as err:
        failure = err
    for factor in RELAXED:
        relaxed = params.model_copy(update={"spacing_m": params.spacing_m * factor})
        try:
            layout = relaxed.build(source)
        except SpacingError:
            continue
        return Preview(layout, too_close(layout.points, params.spacing_m), str(failure),
                       failure.largest_n)
    return Preview(None, [], str(failure), failure.largest_n)
