"""What the scene shows at an instant: frame lookup, colours, proximity lines, picking."""

from __future__ import annotations

import numpy as np
import pytest

from planner.limits import ScoringParams
from planner.recording import DroneState
from server.viewer.scene_state import (
    CRASHED_RGB,
    CROSS_SEGMENTS,
    LED_OFF_RGB,
    SEVERITY_RGB,
    SKY_RGB,
    Severity,
    alert_levels,
    crash_marks,
    display_colors,
    frame_index,
    glow_colors,
    min_separation_m,
    pairs_within,
    pick_drone,
    proximity_lines,
)

PARAMS = ScoringParams()  # warning 2.0 m, d_safe 1.0 m, contact 0.3 m
FLY = DroneState.FLYING


def test_frame_index_is_the_sample_at_or_before_the_time_clipped():
    t = np.array([0.0, 0.04, 0.08, 0.12])
    assert frame_index(t, 0.0) == 0
    assert frame_index(t, 0.039) == 0
    assert frame_index(t, 0.04) == 1
    assert frame_index(t, 0.1) == 2
    assert frame_index(t, 99.0) == 3
    assert frame_index(t, -5.0) == 0


def test_crashed_drones_are_grey_and_dark_leds_stay_visible():
    led = np.array([[255, 0, 0], [0, 0, 0], [0, 255, 0]], np.uint8)
    state = np.array([FLY, FLY, DroneState.CRASHED], np.uint8)
    out = display_colors(led, state)
    assert out[0].tolist() == [255, 0, 0]
    assert out[1].tolist() == LED_OFF_RGB.tolist()
    assert out[2].tolist() == CRASHED_RGB.tolist()
    assert led[1].tolist() == [0, 0, 0]  # input untouched


def test_crash_marks_are_a_cross_standing_on_each_crashed_drone():
    pos = np.array([[0.0, 0.0, 5.0], [3.0, 4.0, 0.0], [9.0, 9.0, 0.0]])
    state = np.array([FLY, DroneState.CRASHED, DroneState.CRASHED], np.uint8)
    marks = crash_marks(pos, state, 1.0)
    assert marks.dtype == np.float32 and marks.shape == (2 * CROSS_SEGMENTS, 2, 3)
    first = marks[:CROSS_SEGMENTS]
    np.testing.assert_allclose(first.mean(axis=(0, 1))[:2], [3.0, 4.0], atol=1e-6)
    assert first[..., 2].min() == pytest.approx(0.0, abs=1e-6)  # stands on the ground
    lengths = np.linalg.norm(first[:, 1] - first[:, 0], axis=1)
    np.testing.assert_allclose(lengths, 1.0, rtol=1e-6)
    planes = {tuple(np.abs(np.sign(d)).astype(int)) for d in first[:, 1] - first[:, 0]}
    assert planes == {(1, 0, 1), (0, 1, 1), (1, 1, 0)}  # a cross seen from every side
    assert crash_marks(pos, np.full(3, FLY, np.uint8), 1.0).shape == (0, 2, 3)


def test_crashed_drones_do_not_glow_and_white_ones_do():
    core = display_colors(np.full((2, 3), 255, np.uint8),
                          np.array([FLY, DroneState.CRASHED], np.uint8))
    glow = glow_colors(core, np.full(2, -1, np.int8), 0.5,
                       glowing=np.array([True, False]))
    assert glow[1].tolist() == SKY_RGB.tolist()
    assert np.all(glow[0] > 120)  # white glows bright, not as dim as a crashed body
    assert np.all(core[1] < 100)


def _line_of(distances: list[float]) -> np.ndarray:
    """Drones on the x axis with the given gaps between neighbours."""
    x = np.concatenate([[0.0], np.cumsum(distances)])
    return np.stack([x, np.zeros_like(x), np.full_like(x, 10.0)], axis=1)


def test_proximity_lines_pick_pairs_below_warning_with_severity_colours():
    # gaps: 0.2 (collision), 5 (far), 0.8 (danger), 5, 1.5 (warning), 5, 2.5 (safe)
    pos = _line_of([0.2, 5.0, 0.8, 5.0, 1.5, 5.0, 2.5])
    state = np.full(8, FLY, np.uint8)
    lines = proximity_lines(pos, state, PARAMS)
    got = {tuple(p): int(s) for p, s in zip(lines.pairs.tolist(), lines.severity, strict=True)}
    assert got == {(0, 1): Severity.COLLISION, (2, 3): Severity.DANGER, (4, 5): Severity.WARNING}
    colors = lines.colors()
    assert colors.shape == (3, 2, 3) and colors.dtype == np.uint8
    for k, sev in enumerate(lines.severity):
        assert (colors[k] == SEVERITY_RGB[sev]).all()
    seg = lines.segments(pos)
    assert seg.dtype == np.float32 and seg.shape == (3, 2, 3)
    np.testing.assert_allclose(seg[:, 0], pos[lines.pairs[:, 0]], atol=1e-6)


def test_candidates_give_the_same_lines_as_the_kd_tree():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 12, size=(200, 3))
    state = np.full(200, FLY, np.uint8)
    every = proximity_lines(pos, state, PARAMS)
    cands = np.concatenate([every.pairs, pairs_within(pos, 6.0)])  # supersets are fine
    via = proximity_lines(pos, state, PARAMS, np.unique(cands, axis=0))
    assert sorted(map(tuple, via.pairs.tolist())) == sorted(map(tuple, every.pairs.tolist()))
    np.testing.assert_array_equal(np.sort(via.distance_m), np.sort(every.distance_m))


def test_grounded_and_crashed_drones_draw_no_lines():
    pos = _line_of([0.5, 0.5])
    state = np.array([DroneState.LANDED, DroneState.CRASHED, FLY], np.uint8)
    assert proximity_lines(pos, state, PARAMS).count == 0
    state[0] = FLY  # only 0 and 2 are up: they are 1.0 m apart, not below d_safe
    lines = proximity_lines(pos, state, PARAMS)
    assert lines.pairs.tolist() == [[0, 2]] and lines.severity.tolist() == [Severity.WARNING]
    state[1] = FLY
    assert proximity_lines(pos, state, PARAMS).count == 3


def test_alert_levels_take_each_drones_worst_pair_and_tint_its_glow():
    pos = _line_of([0.8, 1.5, 9.0])  # 0-1 danger, 1-2 warning, 0-2 (2.3 m) none, 3 alone
    lines = proximity_lines(pos, np.full(4, FLY, np.uint8), PARAMS)
    level = alert_levels(4, lines)
    assert level.tolist() == [Severity.DANGER, Severity.DANGER, Severity.WARNING, -1]
    core = np.full((4, 3), 200, np.uint8)
    glow = glow_colors(core, level)
    assert glow[3].tolist() != glow[0].tolist()
    assert glow[0][0] > glow[0][1]  # red dominates the danger glow
    assert np.all(glow[3] > SKY_RGB) and np.all(glow[3] < 200)  # plain glow: between sky and LED


def test_min_separation_is_the_closest_line_or_none_beyond_warning():
    pos = _line_of([0.7, 3.0, 0.1])
    state = np.array([FLY, FLY, FLY, DroneState.CRASHED], np.uint8)
    assert min_separation_m(proximity_lines(pos, state, PARAMS)) == pytest.approx(0.7)
    assert min_separation_m(proximity_lines(_line_of([2.5]), state[:2], PARAMS)) is None


def test_pick_drone_finds_the_drone_on_the_ray_nearest_the_camera():
    pos = np.array([[0.0, 10.0, 0.0], [0.0, 20.0, 0.0], [5.0, 10.0, 0.0]])
    origin = np.zeros(3)
    assert pick_drone(origin, np.array([0.0, 1.0, 0.0]), pos) == 0
    assert pick_drone(origin, np.array([0.5, 1.0, 0.0]), pos) == 2
    assert pick_drone(origin, np.array([0.0, -1.0, 0.0]), pos) is None  # behind the camera
    assert pick_drone(origin, np.array([0.0, 1.0, 1.0]), pos) is None
