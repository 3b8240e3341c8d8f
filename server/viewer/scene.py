"""The viser scene of a show: a fixed set of batched nodes, updated in place frame by frame.

Nodes (never one per drone):

* ``/sky`` background, ``/ground`` grid with its scale label, ``/geofence`` box edges,
  ``/targets`` the target formation as faint ghost points;
* ``/drones/glow0``, ``/drones/glow1`` and ``/drones/core``: point clouds (float32 positions)
  -- two glow rings of falling brightness drawn under the flat core read as light (one flat
  dim ring reads as a grey disc, which for a white LED looked like a crashed drone);
* ``/drones/crashed``: one line-segments node, a ✕ over each crashed drone;
* ``/trails`` (optional) and ``/proximity``: one line-segments node each;
* ``/hotspots`` markers of the report's hotspots plus one ``/hotspots/label`` for the selected
  one; ``/selection`` pin and label of the picked drone;
* ``/obstacles/<k>`` one mesh per obstacle (moving ones follow the frame's time) and
  ``/obstacles/clearance`` the report's clearance hotspots (:mod:`server.viewer.obstacles`);
* the nodes of any further :class:`TimedLayer` a caller adds (:meth:`ShowScene.add_layer`; the
  learning lab's leader path and follower slots, :mod:`server.viewer.learn_scene`).

:meth:`ShowScene.show_frame` assigns only arrays that changed and returns the bytes it queued,
so callers (the live view, the benchmark) can account for bandwidth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import viser

from planner.limits import Geofence
from planner.obstacles import Cylinder, Sphere
from planner.recording import DroneState
from planner.report import HotspotModel as Hotspot
from planner.report import ObstacleHotspotModel
from server.viewer.cameras import ShowBounds
from server.viewer.obstacles import ObstacleLayer
from server.viewer.scene_state import (
    CRASH_MARK_RGB,
    SKY_RGB,
    ProximityLines,
    alert_levels,
    crash_marks,
    display_colors,
    glow_colors,
)

_NICE_STEPS_M = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)
_EMPTY_SEGMENT = np.zeros((1, 2, 3), dtype=np.float32)
_GHOST_RGB = (70, 82, 120)
_HOTSPOT_RGB = (255, 255, 255)
_SELECTION_RGB = (120, 255, 255)


@dataclass(frozen=True)
class SceneStyle:
    """Look of the scene. Sizes in metres (world units) unless named ``_px``."""

    drone_size_m: float
    #: The glow rings, inner first: (diameter as a multiple of the core's, strength in [0, 1],
    #: the weight of the LED colour over the sky).
    glow: tuple[tuple[float, float], ...] = ((1.6, 0.5), (2.5, 0.18))
    proximity_line_px: float = 3.0
    trail_px: float = 1.5
    crash_mark_px: float = 2.5
    #: Width of a crashed drone's ✕ as a multiple of ``drone_size_m`` (viser draws points about
    #: three times their nominal size, so this makes the ✕ about as wide as a lit drone's glow).
    crash_mark_scale: float = 6.0

    @classmethod
    def for_bounds(cls, bounds: ShowBounds) -> SceneStyle:
        """Drones big enough to see from where the camera presets stand."""
        return cls(drone_size_m=float(np.clip(0.01 * bounds.extent_m + 0.2, 0.25, 2.0)))


def grid_cell_m(extent_m: float) -> float:
    """A round grid cell size giving roughly 10 to 25 cells across the show."""
    for step in _NICE_STEPS_M:
        if extent_m / step <= 25.0:
            return step
    return _NICE_STEPS_M[-1]


def box_edges(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 12 edges (12, 2, 3) float32 of the axis-aligned box [lo, hi]."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])], dtype=np.float32)
    idx = [(a, b) for a in range(8) for b in range(a + 1, 8)
           if bin(a ^ b).count("1") == 1]  # corners differing in exactly one axis
    return corners[np.array(idx)]


def sky_image(height_px: int = 64) -> np.ndarray:
    """A vertical night-sky gradient (H, 2, 3) uint8, darker at the zenith."""
    w = np.linspace(0.0, 1.0, height_px, dtype=np.float32)[:, None]
    top, horizon = SKY_RGB.astype(np.float32) * 0.5, SKY_RGB.astype(np.float32) * 2.2
    rows = (top * (1.0 - w) + horizon * w).clip(0, 255).astype(np.uint8)
    return np.repeat(rows[:, None, :], 2, axis=1)


class TimedLayer(Protocol):
    """Scene nodes that follow the show's time (the obstacles, the learning lab's overlay)."""

    def show_at(self, t_s: float) -> None:
        """Show the layer as it is at show time ``t_s`` seconds."""


class ShowScene:
    """The scene nodes of one show on a viser server; see the module docstring."""

    def __init__(self, server: viser.ViserServer, n_drones: int, bounds: ShowBounds,
                 geofence: Geofence, targets: np.ndarray | None = None,
                 style: SceneStyle | None = None) -> None:
        if n_drones < 1:
            raise ValueError(f"a show needs at least one drone, got {n_drones}")
        self.server = server
        self.n_drones = n_drones
        self.bounds = bounds
        self.style = style or SceneStyle.for_bounds(bounds)
        scene = server.scene
        scene.set_background_image(sky_image(), format="png")
        scene.world_axes.visible = False
        self._add_ground(bounds)
        lo, hi = np.array(geofence.min_xyz), np.array(geofence.max_xyz)
        self.geofence = scene.add_line_segments(
            "/geofence", box_edges(lo, hi), np.array([70, 110, 160], dtype=np.uint8),
            thickness=1.0, thickness_units="screen")
        self.targets = None
        if targets is not None:
            self.targets = scene.add_point_cloud(
                "/targets", np.asarray(targets, dtype=np.float32),
                np.array(_GHOST_RGB, dtype=np.uint8), point_size=self.style.drone_size_m,
                point_shape="circle", point_shading="flat", precision="float32")
        zeros = np.zeros((n_drones, 3), dtype=np.float32)
        dark = np.zeros((n_drones, 3), dtype=np.uint8)
        size = self.style.drone_size_m
        # Added outermost first: at the same depth, a node added later covers an earlier one.
        sky = np.broadcast_to(SKY_RGB, (n_drones, 3)).copy()
        outer_first = [scene.add_point_cloud(
            f"/drones/glow{k}", zeros, sky, point_size=size * scale, point_shape="circle",
            point_shading="flat", precision="float32")
            for k, (scale, _) in reversed(list(enumerate(self.style.glow)))]
        self.halos = tuple(reversed(outer_first))  # inner first, as in ``style.glow``
        self.core = scene.add_point_cloud(
            "/drones/core", zeros, dark, point_size=size, point_shape="circle",
            point_shading="flat", precision="float32")
        self.crash_marks = scene.add_line_segments(
            "/drones/crashed", _EMPTY_SEGMENT, np.array(CRASH_MARK_RGB, np.uint8),
            thickness=self.style.crash_mark_px, thickness_units="screen", visible=False)
        self.trails = scene.add_line_segments(
            "/trails", _EMPTY_SEGMENT, np.zeros((1, 2, 3), np.uint8),
            thickness=self.style.trail_px, thickness_units="screen", visible=False)
        self.proximity = scene.add_line_segments(
            "/proximity", _EMPTY_SEGMENT, np.zeros((1, 2, 3), np.uint8),
            thickness=self.style.proximity_line_px, thickness_units="screen", visible=False)
        self.hotspot_markers = None
        self.hotspot_label = scene.add_label("/hotspot_label", "", visible=False,
                                             anchor="bottom-center")
        self.selection = scene.add_line_segments(
            "/selection", _EMPTY_SEGMENT, np.array(_SELECTION_RGB, np.uint8), thickness=1.5,
            thickness_units="screen", visible=False)
        self.selection_label = scene.add_label("/selection_label", "", visible=False,
                                               anchor="bottom-left")
        self.obstacles = ObstacleLayer(server)
        #: Layers moved to each frame's time by :meth:`show_frame`, the obstacles first.
        self.layers: list[TimedLayer] = [self.obstacles]
        self.trails_enabled = False
        self.proximity_enabled = True

    def _add_ground(self, bounds: ShowBounds) -> None:
        cell = grid_cell_m(bounds.extent_m)
        span = float(np.ceil(2.0 * bounds.extent_m / (5 * cell)) * 5 * cell)
        centre = np.round(bounds.centre[:2] / cell) * cell
        self.grid_cell_m = cell
        self.server.scene.add_grid(
            "/ground", width=span, height=span, plane="xy", cell_size=cell,
            section_size=5 * cell, cell_color=(38, 44, 66), section_color=(70, 80, 115),
            cell_thickness=1.0, section_thickness=1.5, shadow_opacity=0.0,
            fade_distance=4.0 * span, position=(float(centre[0]), float(centre[1]), 0.0))
        corner = (float(centre[0] - span / 2), float(centre[1] - span / 2), 0.0)
        self.server.scene.add_label(
            "/ground/scale", f"grid {cell:g} m, sections {5 * cell:g} m",
            position=corner, anchor="bottom-left")

    # ------------------------------------------------------------------ frames
    def show_frame(self, pos: np.ndarray, led: np.ndarray, state: np.ndarray,
                   lines: ProximityLines, trail: np.ndarray | None = None,
                   t_s: float | None = None) -> int:
        """Show one instant: positions (N,3) m, LED colours (N,3) u8, states (N,) u8, proximity
        lines, optionally the trail history (K,N,3) m oldest first, and with its time ``t_s``
        every timed layer (moving obstacles ...) as it is then. Returns the bytes queued
        (drones)."""
        pos32 = np.asarray(pos, dtype=np.float32)
        colors = display_colors(led, state)
        sent = 0
        with self.server.atomic():
            if not np.array_equal(self.core.points, pos32):
                self.core.points = pos32
                for halo in self.halos:
                    halo.points = pos32
                sent += (1 + len(self.halos)) * pos32.nbytes
            if not np.array_equal(self.core.colors, colors):
                self.core.colors = colors
                sent += colors.nbytes
            alert = alert_levels(self.n_drones, lines)
            glowing = state != DroneState.CRASHED
            for halo, (_, strength) in zip(self.halos, self.style.glow, strict=True):
                halo_rgb = glow_colors(colors, alert, strength, min(1.0, 1.8 * strength),
                                       glowing)
                if not np.array_equal(halo.colors, halo_rgb):
                    halo.colors = halo_rgb
                    sent += halo_rgb.nbytes
            marks = crash_marks(pos32, state, self.style.crash_mark_scale * self.style.drone_size_m)
            if marks.shape[0] or self.crash_marks.visible:
                sent += self._set_segments(self.crash_marks, marks,
                                           np.broadcast_to(CRASH_MARK_RGB, marks.shape))
            if self.proximity_enabled:
                sent += self._set_segments(self.proximity, lines.segments(pos32),
                                           lines.colors())
            if self.trails_enabled and trail is not None and trail.shape[0] >= 2:
                sent += self._set_segments(self.trails, *trail_segments(trail, colors))
            if t_s is not None:
                for layer in self.layers:
                    layer.show_at(t_s)
        return sent

    def add_layer(self, layer: TimedLayer) -> None:
        """Move ``layer`` to each frame's time from now on (after the ones added before)."""
        self.layers.append(layer)

    @staticmethod
    def _set_segments(node: viser.LineSegmentsHandle, points: np.ndarray,
                      colors: np.ndarray) -> int:
        """Show ``points`` (M,2,3) in ``colors`` (M,2,3); hide the node when there are none.
        Returns the bytes queued."""
        if points.shape[0] == 0:
            if node.visible:
                node.visible = False
            return 0
        sent = 0
        if not np.array_equal(node.points, points):
            node.points = points
            sent += points.nbytes
        if not np.array_equal(node.colors, colors):
            node.colors = colors
            sent += colors.nbytes
        node.visible = True
        return sent

    def set_trails(self, enabled: bool) -> None:
        self.trails_enabled = enabled
        if not enabled:
            self.trails.visible = False

    # ---------------------------------------------------------------- markers
    def show_hotspots(self, hotspots: tuple[Hotspot, ...]) -> None:
        """Markers at the report's hotspots (one point cloud)."""
        if not hotspots:
            return
        places = np.array([h.place_m for h in hotspots], dtype=np.float32)
        self.hotspot_markers = self.server.scene.add_point_cloud(
            "/hotspots", places, np.array(_HOTSPOT_RGB, np.uint8),
            point_size=self.style.drone_size_m * 1.6, point_shape="diamond",
            point_shading="flat", precision="float32")

    def set_obstacles(self, obstacles: tuple[Cylinder | Sphere, ...],
                      hotspots: tuple[ObstacleHotspotModel, ...] = ()) -> None:
        """Draw the show's obstacles and the report's clearance hotspots (replacing any)."""
        self.obstacles.set(obstacles)
        self.obstacles.mark(hotspots, 1.6 * self.style.drone_size_m)

    def label_hotspot(self, number: int, hotspot: Hotspot | None) -> None:
        """Label the selected hotspot (``number`` counts from 1) or hide the label."""
        if hotspot is None:
            self.hotspot_label.visible = False
            return
        self.hotspot_label.text = f"hotspot {number}: {hotspot.describe()}"
        self.hotspot_label.position = tuple(np.add(hotspot.place_m, (0.0, 0.0, 2.0 * self._pin_m)))
        self.hotspot_label.visible = True

    @property
    def _pin_m(self) -> float:
        """Height of the pins that lift labels clear of the drones' glow."""
        return 4.0 * self.style.drone_size_m

    def mark_selected(self, position: np.ndarray | None, text: str = "") -> None:
        """A pin (line up from the drone) with a label above the picked drone, or hide them."""
        if position is None:
            self.selection.visible = False
            self.selection_label.visible = False
            return
        p = np.asarray(position, dtype=np.float32)
        top = p + np.array([0.0, 0.0, self._pin_m], dtype=np.float32)
        self.selection.points = np.stack([p, top])[None]
        self.selection.visible = True
        self.selection_label.text = text
        self.selection_label.position = tuple(float(v) for v in top)
        self.selection_label.visible = True


def trail_segments(history: np.ndarray, colors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trail lines from a position history (K,N,3), oldest first: (K-1)*N segments, fading.

    Returns endpoints (M,2,3) float32 and colours (M,2,3) uint8 (older segments darker).
    """
    h = np.asarray(history, dtype=np.float32)
    k, n = h.shape[0], h.shape[1]
    seg = np.stack([h[:-1], h[1:]], axis=2).reshape((k - 1) * n, 2, 3)
    fade = np.linspace(0.15, 0.7, k - 1, dtype=np.float32)[:, None, None]
    col = (fade * colors.astype(np.float32)[None]).astype(np.uint8)  # (K-1, N, 3)
    col = np.repeat(col.reshape((k - 1) * n, 1, 3), 2, axis=1)
    return seg, col
