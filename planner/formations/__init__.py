"""Formations: N points in space with a colour each, and the generators that make them.

Every generator returns a :class:`Formation` of exactly ``n`` points that keeps ``spacing_m``
(the minimum distance between any two points, metres) or raises :class:`SpacingError` (a
``ValueError``) naming the closest pair and the largest ``n`` that fits.
"""

from planner.formations.base import Formation
from planner.formations.colors import gradient, solid
from planner.formations.image import image
from planner.formations.mesh import mesh
from planner.formations.points_csv import from_csv
from planner.formations.shapes import grid, grid3d, heart, helix, line, polygon, ring, sphere, star
from planner.formations.spacing import SpacingError
from planner.formations.text import text
from planner.formations.transforms import (
    center_at,
    fit_in_box,
    place_on_plane,
    rotate,
    scale,
    translate,
)

#: Alias: a circle of drones is a ring.
circle = ring

__all__ = [
    "Formation", "SpacingError",
    "grid", "grid3d", "line", "ring", "circle", "polygon", "star", "heart", "sphere", "helix",
    "text", "image", "mesh", "from_csv",
    "scale", "rotate", "translate", "center_at", "fit_in_box", "place_on_plane",
    "solid", "gradient",
]
