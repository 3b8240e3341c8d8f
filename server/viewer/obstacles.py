"""The show's obstacles in the viser scene, and the report's clearance hotspots.

One mesh node per obstacle (``/obstacles/<k>``; a show has a handful, never one per drone),
built around the obstacle's anchor (:mod:`planner.obstacles`: a cylinder's base centre, a
sphere's centre) so that a moving obstacle follows the playback time by its node's position
alone (:meth:`ObstacleLayer.show_at`). The clearance hotspots (``/obstacles/clearance``) are
one line-segments node: from each hotspot drone's place to the closest point of the obstacle's
surface at that time, coloured by how close (contact red, else amber), with a dot at the
drone's end (``/obstacles/clearance_at``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import viser

from planner.obstacles import Cylinder, ObstacleSet, Sphere
from planner.report import ObstacleHotspotModel

OBSTACLE_RGB = (150, 120, 96)
MOVING_RGB = (190, 100, 210)
CONTACT_RGB = (255, 60, 60)
NEAR_RGB = (255, 190, 60)
_SEGMENTS = 32
_RINGS = 12


def cylinder_mesh(radius_m: float, height_m: float, segments: int = _SEGMENTS
                  ) -> tuple[np.ndarray, np.ndarray]:
    """A closed vertical prism of ``segments`` sides from z = 0 to ``height_m`` about the z
    axis: vertices (2 segments + 2, 3) float32 and faces (4 segments, 3) uint32, outward."""
    a = 2.0 * np.pi * np.arange(segments) / segments
    ring = np.stack([radius_m * np.cos(a), radius_m * np.sin(a)], axis=1)
    vertices = np.concatenate([np.c_[ring, np.zeros(segments)], np.c_[ring, np.full(segments,
                               height_m)], [[0.0, 0.0, 0.0], [0.0, 0.0, height_m]]])
    i, j = np.arange(segments), (np.arange(segments) + 1) % segments
    bottom, top = 2 * segments, 2 * segments + 1
    faces = np.concatenate([
        np.stack([i, j, j + segments], 1), np.stack([i, j + segments, i + segments], 1),
        np.stack([np.full(segments, bottom), j, i], 1),
        np.stack([np.full(segments, top), i + segments, j + segments], 1)])
    return vertices.astype(np.float32), faces.astype(np.uint32)


def sphere_mesh(radius_m: float, rings: int = _RINGS, segments: int = _SEGMENTS
                ) -> tuple[np.ndarray, np.ndarray]:
    """A UV sphere about the origin: vertices ((rings - 1) segments + 2, 3) float32 and
    faces (2 (rings - 1) segments, 3) uint32, outward."""
    polar = np.pi * np.arange(1, rings) / rings
    a = 2.0 * np.pi * np.arange(segments) / segments
    p, q = np.meshgrid(polar, a, indexing="ij")
    body = radius_m * np.stack([np.sin(p) * np.cos(q), np.sin(p) * np.sin(q), np.cos(p)], -1)
    vertices = np.concatenate([body.reshape(-1, 3), [[0, 0, radius_m], [0, 0, -radius_m]]])
    north, south = len(vertices) - 2, len(vertices) - 1
    idx = np.arange((rings - 1) * segments).reshape(rings - 1, segments)
    nxt = np.roll(idx, -1, axis=1)
    faces = [np.stack([np.full(segments, north), idx[0], nxt[0]], 1),
             np.stack([np.full(segments, south), nxt[-1], idx[-1]], 1)]
    for r in range(rings - 2):
        faces += [np.stack([idx[r], idx[r + 1], nxt[r + 1]], 1),
                  np.stack([idx[r], nxt[r + 1], nxt[r]], 1)]
    return vertices.astype(np.float32), np.concatenate(faces).astype(np.uint32)


def clearance_segments(obstacles: ObstacleSet, hotspots: Sequence[ObstacleHotspotModel]
                       ) -> tuple[np.ndarray, np.ndarray]:
    """For each hotspot, the segment (M, 2, 3) float32 from the drone's place to the closest
    point of its obstacle's surface at the hotspot's time, and colours (M, 2, 3) uint8."""
    segments = np.zeros((len(hotspots), 2, 3), dtype=np.float32)
    colors = np.zeros((len(hotspots), 2, 3), dtype=np.uint8)
    for m, h in enumerate(hotspots):  # a report lists a few; each at its own time
        _, closest = obstacles.surface(np.array([h.place_m]), h.t_s)
        segments[m] = [h.place_m, closest[0, h.obstacle]]
        colors[m] = CONTACT_RGB if h.clearance_m <= 0 else NEAR_RGB
    return segments, colors


class ObstacleLayer:
    """The obstacle nodes of one scene; :meth:`set` replaces them, :meth:`show_at` moves the
    moving ones to a time, :meth:`mark` draws clearance hotspots."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.obstacles = ObstacleSet()
        self.nodes: list[viser.MeshHandle] = []
        self.clearance: viser.LineSegmentsHandle | None = None
        self.clearance_at: viser.PointCloudHandle | None = None
        self._shown_s: float | None = None

    def set(self, obstacles: Sequence[Cylinder | Sphere]) -> None:
        """Show ``obstacles`` (at 0 s) instead of the ones shown so far; clears the marks."""
        for node in self.nodes:
            node.remove()
        self.mark(())
        self.obstacles = ObstacleSet(obstacles)
        anchors = self.obstacles.anchors(0.0)
        self.nodes = []
        for k, o in enumerate(self.obstacles.obstacles):
            vertices, faces = (cylinder_mesh(o.radius_m, o.height_m) if o.kind == "cylinder"
                               else sphere_mesh(o.radius_m))
            self.nodes.append(self.server.scene.add_mesh_simple(
                f"/obstacles/{k}", vertices, faces,
                color=MOVING_RGB if o.moving else OBSTACLE_RGB, cast_shadow=False,
                receive_shadow=False,
                position=tuple(float(c) for c in anchors[k])))
        self._shown_s = 0.0

    def show_at(self, t_s: float) -> None:
        """Put the moving obstacles where they are at ``t_s`` (static ones never move)."""
        if not self.obstacles.any_moving or t_s == self._shown_s:
            return
        self._shown_s = t_s
        anchors = self.obstacles.anchors(t_s)
        for k in np.flatnonzero(self.obstacles.moving).tolist():
            self.nodes[k].position = tuple(float(c) for c in anchors[k])

    def mark(self, hotspots: Sequence[ObstacleHotspotModel], point_size_m: float = 0.3) -> None:
        """Draw the report's clearance hotspots (none: remove the marks)."""
        for node in (self.clearance, self.clearance_at):
            if node is not None:
                node.remove()
        self.clearance = self.clearance_at = None
        if not hotspots:
            return
        segments, colors = clearance_segments(self.obstacles, hotspots)
        self.clearance = self.server.scene.add_line_segments(
            "/obstacles/clearance", segments, colors, thickness=3.0, thickness_units="screen")
        self.clearance_at = self.server.scene.add_point_cloud(
            "/obstacles/clearance_at", segments[:, 0], colors[:, 0], point_size=point_size_m,
            point_shape="diamond", point_shading="flat", precision="float32")
