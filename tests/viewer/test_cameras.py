"""Camera presets frame the show from where a viewer expects."""

from __future__ import annotations

import numpy as np
import pytest

from server.viewer import cameras
from server.viewer.cameras import EYE_HEIGHT_M, ShowBounds

BOUNDS = ShowBounds.of(np.array([[-20.0, -10.0, 5.0], [20.0, 10.0, 40.0]]))


def test_bounds_ignore_nan_and_have_a_minimum_size():
    b = ShowBounds.of(np.array([[1.0, 1.0, 1.0], [np.nan, 0.0, 0.0]]))
    assert np.all(b.hi - b.lo >= 2.0)
    with pytest.raises(ValueError, match="no finite positions"):
        ShowBounds.of(np.full((2, 3), np.nan))


def test_overhead_looks_down_audience_stands_south_at_eye_height():
    top = cameras.overhead(BOUNDS)
    assert top.position[2] > BOUNDS.hi[2] and np.allclose(top.look_at, BOUNDS.centre)
    view = np.subtract(top.look_at, top.position)
    assert view[2] / np.linalg.norm(view) < -0.99
    aud = cameras.audience(BOUNDS)
    assert aud.position[2] == EYE_HEIGHT_M and aud.position[1] < BOUNDS.lo[1]


def test_orbit_circles_the_centre_and_follow_looks_at_the_drone():
    a, b = cameras.orbit(BOUNDS, 0.0), cameras.orbit(BOUNDS, np.pi / 2)
    ra = np.linalg.norm(np.subtract(a.position, BOUNDS.centre))
    rb = np.linalg.norm(np.subtract(b.position, BOUNDS.centre))
    assert ra == pytest.approx(rb) and a.position != b.position
    f = cameras.follow(np.array([3.0, 4.0, 5.0]))
    assert f.look_at == (3.0, 4.0, 5.0) and f.position[2] > 5.0


def test_frame_pair_sees_both_drones_up_close():
    pose = cameras.frame_pair(np.array([0.0, 0.0, 10.0]), np.array([0.5, 0.0, 10.0]))
    assert pose.look_at == pytest.approx((0.25, 0.0, 10.0))
    assert 5.0 < np.linalg.norm(np.subtract(pose.position, pose.look_at)) < 10.0


def _picture(pose: cameras.CameraPose, points: np.ndarray, fov_rad: float = cameras.CLIENT_FOV_RAD,
             height_px: float = 700.0) -> np.ndarray:
    """Pixel offsets (M, 2) from the picture's centre of ``points`` seen from ``pose`` (a
    pinhole camera looking at ``pose.look_at`` with +z up), x right, y up."""
    eye, target = np.array(pose.position), np.array(pose.look_at)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = np.asarray(points, np.float64) - eye
    depth = rel @ forward
    assert np.all(depth > 0), "a point is behind the camera"
    f = (height_px / 2.0) / np.tan(fov_rad / 2.0)
    return f * np.stack([rel @ right / depth, rel @ up / depth], axis=1)


def _ring(radius_m: float, altitude_m: float, n: int = 16) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.stack([radius_m * np.cos(a), radius_m * np.sin(a), np.full(n, altitude_m)], axis=1)


def test_the_default_view_frames_the_drones_and_shows_a_horizontal_ring_as_a_ring():
    # The demo: 16 drones from a 4 x 4 ground grid to a 6 m ring at 6 m.
    grid = np.stack(np.meshgrid(np.arange(4) * 2.0 - 3.0, np.arange(4) * 2.0 - 3.0),
                    axis=-1).reshape(-1, 2)
    home = np.concatenate([grid, np.zeros((16, 1))], axis=1)
    ring = _ring(6.0, 6.0)
    bounds = ShowBounds.of(np.concatenate([home, ring]))
    pose = cameras.show_view(bounds)
    assert pose.position[1] < bounds.lo[1] and pose.position[2] > bounds.hi[2]  # south, above
    uv = _picture(pose, np.concatenate([home, ring]))
    assert np.all(np.abs(uv[:, 1]) < 350)  # everything in the picture's height ...
    assert np.ptp(uv[:, 1]) > 0.3 * 700  # ... and the show fills a good part of it
    ring_uv = _picture(pose, ring)
    assert np.ptp(ring_uv[:, 1]) > 0.3 * np.ptp(ring_uv[:, 0])  # a ring, not a line


def test_the_default_view_scales_with_the_show():
    small = cameras.show_view(ShowBounds.of(_ring(5.0, 10.0)))
    large = cameras.show_view(ShowBounds.of(_ring(50.0, 60.0)))
    d_small = np.linalg.norm(np.subtract(small.position, small.look_at))
    d_large = np.linalg.norm(np.subtract(large.position, large.look_at))
    assert d_large / d_small == pytest.approx(10.0, rel=0.05)
