"""Obstacles in the viewer: their meshes, moving ones following the playback time, and the
report's clearance hotspots drawn from the drone to the obstacle's surface."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from planner.limits import ScoringParams
from planner.obstacles import Cylinder, ObstacleSet, Sphere, Waypoint, obstacles_to_json
from server.viewer.obstacles import (
    CONTACT_RGB,
    NEAR_RGB,
    clearance_segments,
    cylinder_mesh,
    sphere_mesh,
)
from server.viewer.playback import open_playback
from tests.viewer.shows import ring_show

TOWER = Cylinder(name="tower", centre_m=(0.0, 0.0), radius_m=1.5, height_m=14.0)
BALLOON = Sphere(name="balloon", centre_m=(-6.0, 0.0, 16.0), radius_m=1.5,
                 path=(Waypoint(t_s=0.0, offset_m=(0.0, 0.0, 0.0)),
                       Waypoint(t_s=3.96, offset_m=(12.0, 0.0, 0.0))))


def obstacle_show():
    """The ring show (12 drones, 8 m around the origin at 10 m) round a tower, drone 0 pulled
    in to 0.5 m of its surface at the middle sample, and a balloon crossing above."""
    rec = ring_show(n=12, samples=100)
    pull = 1.0 - np.abs(np.arange(100) - 50) / 50.0
    radial = rec.pos[:, 0, :2] / np.linalg.norm(rec.pos[:, 0, :2], axis=1, keepdims=True)
    rec.pos[:, 0, :2] -= radial * (pull * (8.0 - 2.0 - 0.15))[:, None]
    rec.meta["obstacles"] = obstacles_to_json([TOWER, BALLOON])
    return rec


def _volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Signed volume of a closed mesh (positive: faces wound outward)."""
    a, b, c = (vertices[faces[:, k]].astype(np.float64) for k in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_meshes_are_closed_outward_and_the_right_size():
    v, f = cylinder_mesh(2.0, 5.0, segments=64)
    assert _volume(v, f) == pytest.approx(np.pi * 4.0 * 5.0, rel=2e-3)
    assert v[:, 2].min() == 0.0 and v[:, 2].max() == 5.0
    v, f = sphere_mesh(1.5, rings=48, segments=96)
    assert _volume(v, f) == pytest.approx(4.0 / 3.0 * np.pi * 1.5 ** 3, rel=5e-3)
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2), "every edge is shared by two faces: no hole"


def test_clearance_segments_run_from_the_drone_to_the_surface():
    from planner.report import build_report

    rec = obstacle_show()
    report = build_report(rec, ScoringParams())
    assert [h.drone for h in report.obstacle_hotspots] == [0]
    segments, colors = clearance_segments(ObstacleSet([TOWER, BALLOON]),
                                          report.obstacle_hotspots)
    h = report.obstacle_hotspots[0]
    assert segments[0, 0] == pytest.approx(h.place_m, abs=1e-5)
    assert np.hypot(*segments[0, 1, :2]) == pytest.approx(1.5, abs=1e-5)  # on the tower
    length = float(np.linalg.norm(segments[0, 1] - segments[0, 0]))
    assert length == pytest.approx(h.clearance_m + 0.15, abs=1e-5)
    assert colors[0, 0].tolist() == list(NEAR_RGB) != list(CONTACT_RGB)


def test_the_session_draws_the_obstacles_and_moves_the_balloon_with_playback():
    rec = obstacle_show()
    session = open_playback(rec, ScoringParams(), port=0)
    try:
        layer = session.scene.obstacles
        assert [n.name for n in layer.nodes] == ["/obstacles/0", "/obstacles/1"]
        assert layer.clearance is not None and layer.clearance.points.shape == (1, 2, 3)
        session.seek(rec.t[0])
        session.render_now()
        assert layer.nodes[1].position == pytest.approx((-6.0, 0.0, 16.0))
        session.seek(rec.t[50])  # 2 s: half way along the balloon's path
        session.render_now()
        assert layer.nodes[1].position == pytest.approx((-6.0 + 12.0 * 2.0 / 3.96, 0.0, 16.0))
        assert layer.nodes[0].position == pytest.approx((0.0, 0.0, 0.0))  # the tower stays
    finally:
        session.close()


def _brown(img: np.ndarray) -> np.ndarray:
    """Pixels of the static obstacles' colour, lit or shaded (red over blue, not bright)."""
    r, g, b = (img[..., c].astype(int) for c in range(3))
    return (r > 45) & (r - b > 18) & (r >= g) & (g - b > 5) & (r < 235)


def _magenta(img: np.ndarray) -> np.ndarray:
    """Pixels of a moving obstacle's colour: red and blue well over green."""
    r, g, b = (img[..., c].astype(int) for c in range(3))
    return (r > 60) & (b > 60) & (np.minimum(r, b) - g > 30)


def _amber(img: np.ndarray) -> np.ndarray:
    """Pixels of a clearance hotspot's segment (NEAR_RGB)."""
    r, g, b = (img[..., c].astype(int) for c in range(3))
    return (r > 200) & (g > 140) & (g < 220) & (b < 110)


@pytest.mark.browser
@pytest.mark.slow
def test_obstacles_and_their_clearance_appear_in_the_browser(browser_page, tmp_path):
    from server.viewer import cameras
    from tests.docs_images import images_folder
    from tests.viewer.browser_helpers import in_region, lit, near, project, screenshot, wait_for
    from tests.viewer.test_browser import (
        open_in_browser,
        picture_from,
    )

    rec = obstacle_show()
    session = open_playback(rec, ScoringParams(), port=0)
    page = browser_page
    try:
        session.seek(rec.t[50])
        client = open_in_browser(page, session, "?logCamera")
        wait_for(lambda: int(in_region(lit(screenshot(page))).sum()) > 100, timeout_s=60.0,
                 page=page, what="the show to be drawn")
        img = picture_from(page, session, cameras.CameraPose((5.0, -21.0, 15.0), (0.0, 0.0, 9.0)),
                           "side")
        out = images_folder() / "obstacles.png"
        Image.fromarray(img).save(out)
        tower_axis = project(client.camera, np.array([[0.0, -1.5, z] for z in (2.0, 7.0, 12.0)]))
        assert near(in_region(_brown(img)), tower_axis, radius_px=6).all(), f"no tower: {out}"
        balloon_now = session.scene.obstacles.nodes[1].position
        uv_now, uv_start = project(client.camera, np.array([balloon_now, (-6.0, 0.0, 16.0)]))
        assert near(in_region(_magenta(img)), uv_now[None], radius_px=6).all(), \
            f"no balloon where it is at 2 s: {out}"
        assert not near(in_region(_magenta(img)), uv_start[None], radius_px=6).any(), \
            f"a balloon where it was at 0 s: {out}"
        segment = session.scene.obstacles.clearance.points[0].mean(axis=0)
        assert near(in_region(_amber(img)), project(client.camera, segment[None]),
                    radius_px=8).all(), f"no clearance mark: {out}"
    finally:
        session.close()
