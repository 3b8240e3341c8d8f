"""Setpoint segments: straight, trapezoidal, within the drone's limits."""

from __future__ import annotations

import numpy as np
import pytest

from planner.limits import DroneLimits
from planner.profiles import Trapezoid, axis_limited_speed
from server.sim.setpoints import SetpointTracks


def test_segment_runs_from_start_to_goal_in_the_returned_time():
    tracks = SetpointTracks(3)
    start = np.array([[0.0, 0, 1], [5, 5, 1], [1, 1, 1]])
    goal = np.array([[20.0, 0, 1], [5, 5, 1], [1, 1, 7]])
    duration = tracks.begin([0, 1, 2], start, goal, 5.0, t0_s=10.0)
    # 20 m at 5 m/s with 4 m/s^2 ramps; a zero-length segment; 6 m up capped at 3 m/s
    np.testing.assert_allclose(duration, [20 / 5 + 5 / 4, 0.0, 6 / 3 + 3 / 4])
    np.testing.assert_allclose(tracks.duration_s, duration)
    pos, vel, acc = tracks.sample(10.0)
    np.testing.assert_allclose(pos, start)
    np.testing.assert_allclose(vel, 0.0)
    assert tracks.finished(10.0).tolist() == [False, True, False]
    pos, vel, _ = tracks.sample(10.0 + duration.max() + 1.0)
    np.testing.assert_allclose(pos, goal, atol=1e-12)
    np.testing.assert_allclose(vel, 0.0, atol=1e-12)
    assert tracks.finished(10.0 + duration.max()).all()
    # halfway along the first segment (by time) it is at the midpoint, cruising at 5 m/s
    pos, vel, acc = tracks.sample(10.0 + duration[0] / 2)
    np.testing.assert_allclose(pos[0], [10.0, 0, 1])
    np.testing.assert_allclose(vel[0], [5.0, 0, 0])
    np.testing.assert_allclose(acc[0], 0.0)


def test_speed_and_acceleration_limits_hold_on_every_axis():
    limits = DroneLimits()
    rng = np.random.default_rng(11)
    n = 200
    tracks = SetpointTracks(n, limits)
    start = rng.uniform(-30, 30, (n, 3))
    goal = rng.uniform(-30, 30, (n, 3))
    duration = tracks.begin(np.arange(n), start, goal, rng.uniform(0.5, 12.0, n), 0.0)
    dt = 0.01
    times = np.arange(0.0, duration.max() + dt, dt)
    samples = [tracks.sample(t) for t in times]
    pos = np.array([s[0] for s in samples])
    vel = np.array([s[1] for s in samples])
    acc = np.array([s[2] for s in samples])
    assert np.hypot(vel[..., 0], vel[..., 1]).max() <= limits.max_speed_horizontal_mps + 1e-9
    assert vel[..., 2].max() <= limits.max_speed_up_mps + 1e-9
    assert vel[..., 2].min() >= -limits.max_speed_down_mps - 1e-9
    assert np.linalg.norm(acc, axis=2).max() <= limits.max_accel_mps2 + 1e-9
    # the velocity is the derivative of the position (trapezoid rule over each interval)
    np.testing.assert_allclose(np.diff(pos, axis=0), 0.5 * dt * (vel[1:] + vel[:-1]),
                               atol=0.5 * limits.max_accel_mps2 * dt * dt)
    # every point lies on the straight line from start to goal
    seg = goal - start
    offset = pos - start
    cross = np.cross(offset, seg)
    assert np.abs(cross).max() < 1e-9 * np.abs(seg).max() ** 2


def test_hold_keeps_a_drone_still_and_bad_input_is_refused():
    tracks = SetpointTracks(2)
    tracks.hold([1], [[3.0, 4.0, 5.0]], t0_s=2.0)
    pos, vel, acc = tracks.sample(7.0)
    assert pos.shape == vel.shape == acc.shape == (2, 3)
    np.testing.assert_allclose(pos[1], [3.0, 4.0, 5.0])
    np.testing.assert_allclose(vel, 0.0)
    with pytest.raises(ValueError, match="2 ids need 2 starts"):
        tracks.begin([0, 1], np.zeros((1, 3)), np.zeros((2, 3)), 1.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        tracks.begin([0], [[0.0, 0.0, 0.0]], [[np.nan, 0.0, 0.0]], 1.0, 0.0)


def test_compiled_segments_equal_the_planners_profile_bit_for_bit():
    """The simulator's kernels give the bits of planner.profiles (max_speed_along,
    Trapezoid.of, Trapezoid.sample), so a planned show and a flown one share their timing."""
    rng = np.random.default_rng(5)
    n = 500
    limits = DroneLimits()
    tracks = SetpointTracks(n, limits)
    start = rng.uniform(-40, 40, (n, 3))
    goal = start + rng.uniform(-25, 25, (n, 3))
    goal[::7] = start[::7]  # some holds (zero-length segments)
    goal[1::7, :2] = start[1::7, :2]  # some straight up or down
    speed = rng.uniform(0.3, 9.0, n)
    duration = tracks.begin(np.arange(n), start, goal, speed, 0.0)
    delta = goal - start
    length = np.sqrt((delta * delta).sum(axis=1))
    direction = np.divide(delta, length[:, None], out=np.zeros_like(delta),
                          where=length[:, None] > 0)
    profile = Trapezoid.of(length, axis_limited_speed(direction, speed, limits),
                           limits.max_accel_mps2)
    np.testing.assert_array_equal(duration, profile.duration_s)
    for mine, theirs in zip(tracks._profile, profile, strict=True):
        np.testing.assert_array_equal(mine, theirs)
    tracks.t0_s[:] = rng.uniform(0.0, 6.0, n)
    out = tuple(np.empty((3, n)) for _ in range(3))
    for t in (0.0, 0.7, 3.1, 6.0, 9.5, 30.0):
        s, s_dot, s_ddot = profile.sample(t - tracks.t0_s)
        pos, vel, acc = tracks.sample(t, out)
        np.testing.assert_array_equal(pos, direction * s[:, None] + start)
        np.testing.assert_array_equal(vel, direction * s_dot[:, None])
        np.testing.assert_array_equal(acc, direction * s_ddot[:, None])
        assert pos.base is out[0]  # written into the caller's buffers


def test_begin_refuses_bad_ids_and_coordinates_and_changes_nothing():
    tracks = SetpointTracks(3)
    tracks.begin([0, 1, 2], np.zeros((3, 3)), np.ones((3, 3)), 1.0, 0.0)
    before = [a.copy() for a in (tracks.start, tracks.goal, tracks.duration_s)]
    with pytest.raises(ValueError, match=r"ids must be in 0\.\.2"):
        tracks.begin([1, 3], np.zeros((2, 3)), np.ones((2, 3)), 1.0, 5.0)
    with pytest.raises(ValueError, match="finite"):
        tracks.begin([0, 1], np.zeros((2, 3)), [[1.0, 1, 1], [np.nan, 0, 0]], 1.0, 5.0)
    with pytest.raises(ValueError, match="speed"):
        tracks.begin([0], np.zeros((1, 3)), np.ones((1, 3)), 0.0, 5.0)
    after = (tracks.start, tracks.goal, tracks.duration_s)
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))


def test_reused_buffers_give_what_fresh_sampling_gives():
    """Drones whose segment has ended are not rewritten into the caller's buffers; a new
    segment, other buffers or an earlier time write them again."""
    rng = np.random.default_rng(8)
    n = 50
    tracks = SetpointTracks(n)
    start = rng.uniform(-10, 10, (n, 3))
    tracks.begin(np.arange(n), start, start + rng.uniform(-8, 8, (n, 3)), 3.0, 0.0)
    out = tuple(np.empty((3, n)) for _ in range(3))
    times = [0.5, 2.0, 4.0, 6.0, 9.0, 9.5, 3.0, 12.0, 20.0]
    for k, t in enumerate(times):
        if k == 5:  # some drones that have settled get a new segment
            ids = np.arange(0, n, 3)
            tracks.begin(ids, tracks.goal[ids], tracks.goal[ids] + [1.0, 2.0, 0.5], 2.0, t)
        reused = tracks.sample(t, out)
        fresh = tracks.sample(t)
        for a, b in zip(reused, fresh, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"t={t}")
    other = tuple(np.zeros((3, n)) for _ in range(3))
    for a, b in zip(tracks.sample(20.0, other), tracks.sample(20.0), strict=True):
        np.testing.assert_array_equal(a, b)


def test_two_alternating_buffer_sets_each_give_what_fresh_sampling_gives():
    """The engine's kinematic step samples a step's end into one set and starts the next step
    from it: a set sampled again at its own time is rewritten only for the segments begun in
    between; a third set replaces the least recent."""
    rng = np.random.default_rng(9)
    n, dt = 40, 0.04
    tracks = SetpointTracks(n)
    start = rng.uniform(-10, 10, (n, 3))
    tracks.begin(np.arange(n), start, start + rng.uniform(-5, 5, (n, 3)), 3.0, 0.0)
    now, later = (tuple(np.empty((3, n)) for _ in range(3)) for _ in range(2))
    tracks.sample(0.0, now)
    for k in range(200):
        t = k * dt
        if k in (30, 31, 120):  # new segments at a step's start, from where each setpoint is
            ids = rng.choice(n, 7, replace=False)
            tracks.begin(ids, tracks.goal[ids], rng.uniform(-10, 10, (7, 3)), 2.0, t)
        if k in (31, 150):  # and holds, ended as they begin
            ids = rng.choice(n, 5, replace=False)
            tracks.hold(ids, rng.uniform(-10, 10, (5, 3)), t)
        if k == 60:  # more segments begun than there are drones: every drone is rewritten
            for _ in range(n + 1):
                tracks.begin([0], tracks.goal[[0]], rng.uniform(-10, 10, (1, 3)), 3.0, t)
            tracks.begin([1], tracks.goal[[1]], [[5.0, 5.0, 5.0]], 3.0, t)
        for out, at in ((now, t), (later, t + dt)):
            for a, b in zip(tracks.sample(at, out), tracks.sample(at), strict=True):
                np.testing.assert_array_equal(a, b, err_msg=f"k={k}")
        np.testing.assert_array_equal(tracks.settled(now), tracks.finished(t))
        now, later = later, now
    third = tuple(np.zeros((3, n)) for _ in range(3))
    for a, b in zip(tracks.sample(9.0, third), tracks.sample(9.0), strict=True):
        np.testing.assert_array_equal(a, b)
    assert not tracks.settled(later).any()  # the least recent set, forgotten
    np.testing.assert_array_equal(tracks.settled(now), tracks.finished(t + dt))
