"""Trapezoidal time scaling of straight segments and the per-axis speed caps."""

from __future__ import annotations

import numpy as np
import pytest

from planner.limits import DroneLimits
from planner.profiles import (
    axis_limited_speed,
    exceeds_speed_limit,
    max_speed_along,
    sample,
    segment_duration,
)


def test_duration_of_trapezoid_triangle_and_zero_length():
    # 20 m at 5 m/s, 4 m/s^2: 1.25 s ramps covering 3.125 m each, then 13.75 m cruise at 5 m/s.
    assert segment_duration(20.0, 5.0, 4.0) == pytest.approx(1.25 * 2 + 13.75 / 5.0)
    # 1 m never reaches 5 m/s: accelerate for 0.5 s to 2 m/s then brake for 0.5 s.
    assert segment_duration(1.0, 5.0, 4.0) == pytest.approx(1.0)
    assert segment_duration(0.0, 5.0, 4.0) == 0.0
    s, s_dot, s_ddot = sample(0.0, 5.0, 4.0, 3.0)
    assert (s, s_dot, s_ddot) == (0.0, 0.0, 0.0)


def test_sample_broadcasts_and_respects_its_limits():
    rng = np.random.default_rng(3)
    length = rng.uniform(0.0, 40.0, 50)
    speed = rng.uniform(0.5, 8.0, 50)
    duration = segment_duration(length, speed, 4.0)
    taus = np.linspace(-1.0, duration.max() + 1.0, 4001)[:, None]
    s, s_dot, s_ddot = sample(length, speed, 4.0, taus)
    assert s.shape == (4001, 50)
    assert np.all(np.diff(s, axis=0) >= -1e-12)  # never goes backwards
    assert np.all((s >= 0) & (s <= length))
    assert np.all(s_dot <= speed + 1e-12) and np.all(s_dot >= 0)
    assert np.all(np.abs(s_ddot) <= 4.0)
    np.testing.assert_allclose(s[0], 0.0)  # clipped before the start
    np.testing.assert_allclose(s[-1], length, rtol=1e-12)  # and after the end
    np.testing.assert_allclose(s_dot[-1], 0.0, atol=1e-12)
    # s_dot is the derivative of s (central differences, away from the ramp corners)
    dt = taus[1, 0] - taus[0, 0]
    numeric = (s[2:] - s[:-2]) / (2 * dt)
    np.testing.assert_allclose(numeric, s_dot[1:-1], atol=4.0 * dt)


def test_bad_segments_are_refused_with_a_reason():
    with pytest.raises(ValueError, match="length"):
        segment_duration(-1.0, 2.0, 4.0)
    with pytest.raises(ValueError, match="speed"):
        segment_duration(1.0, 0.0, 4.0)
    with pytest.raises(ValueError, match="acceleration"):
        sample(1.0, 2.0, -4.0, 0.5)


def test_axis_limits_cap_the_path_speed():
    limits = DroneLimits()
    dirs = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, 0, -1.0], [0.6, 0, 0.8], [0, 0, 0]])
    cap = max_speed_along(dirs, limits)
    # horizontal 8; up 3; down 2; diagonal up: min(8/0.6, 3/0.8) = 3.75; no motion: no cap
    np.testing.assert_allclose(cap, [8.0, 3.0, 2.0, 3.75, np.inf])
    np.testing.assert_allclose(axis_limited_speed(dirs, np.full(5, 5.0), limits),
                               [5.0, 3.0, 2.0, 3.75, 5.0])
    assert exceeds_speed_limit(dirs, np.array([8.0, 3.1, 1.9, 3.75, 100.0]),
                               limits).tolist() == [False, True, False, False, False]
