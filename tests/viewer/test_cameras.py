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
